"""Robots that fail mid-search, in both belief modes; PettingZoo's tests; reproducibility."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import textwrap
import warnings
from typing import Any

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import acp_env

FAIL_1 = {"robots.failures": [{"robot": 1, "at_s": 1.0}]}
LOSSY = {
    "belief.mode": "decentralised",
    "comms.drop": 0.3,
    "comms.latency": 0.4,
    "comms.range": 6.0,
    "comms.line_of_sight": True,
}
CASES = {
    "decentralised_lossy": LOSSY,
    "shared_failures": {"robots.failures": [{"robot": 1, "at_s": 0.6}, {"robot": 3, "at_s": 1.0}]},
    "decentralised_failures": {**LOSSY, **FAIL_1},
    "particles_failures": {
        "belief.mode": "decentralised",
        "comms.fusion": "particles",
        "comms.period": 0.4,
        **FAIL_1,
    },
    "failure_rate": {"robots.failure_rate": 0.5, "episode.max_time": 4.0},
}


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("case", sorted(CASES))
def test_pettingzoo_api_and_seed_tests(case: str) -> None:
    ov = CASES[case]
    parallel_api_test(acp_env.parallel_env("two_rooms", **ov), num_cycles=40)
    parallel_seed_test(lambda: acp_env.parallel_env("two_rooms", **ov), num_cycles=20)
    api_test(acp_env.env("two_rooms", **ov), num_cycles=20)


def still(env: Any) -> dict[str, np.ndarray]:
    return {a: np.zeros(2) for a in env.agents}


@pytest.mark.parametrize("mode", ["shared", "decentralised"])
def test_a_failed_robot_is_terminated_and_stays_as_an_obstacle(mode: str) -> None:
    env = acp_env.parallel_env("two_rooms", **{"belief.mode": mode, **FAIL_1})
    env.reset(seed=0)
    u = env.unwrapped
    go = {a: np.array([1.0, 0.3]) for a in env.agents}
    for _ in range(5):  # steps start at 0.0 ... 0.8 s
        *_, terms, _, _ = env.step(go)
        assert not any(terms.values())
    obs, _, terms, _, infos = env.step(go)  # starts at 1.0 s: robot 1 fails
    assert terms == {"robot_0": False, "robot_1": True, "robot_2": False, "robot_3": False}
    assert "robot_1" in obs and not infos["robot_1"]["reading"]
    assert env.agents == ["robot_0", "robot_2", "robot_3"]
    where = u.robot_positions[1].copy()
    with pytest.raises(ValueError, match="not live"):
        env.step({**still(env), "robot_1": np.zeros(2)})
    for _ in range(10):
        env.step({a: np.array([1.0, 0.3]) for a in env.agents})
    np.testing.assert_allclose(u.robot_positions[1], where, atol=0.05)  # brakes, not removed
    assert not u.alive[1] and u.alive[[0, 2, 3]].all()
    metrics = u.episode_metrics()
    assert metrics["robots_failed"] == 1 and metrics["first_failure_s"] == pytest.approx(1.0)
    if mode == "decentralised":  # every message is delivered, dropped or still in flight
        in_flight = sum(len(q) for row in u._beliefs.network.queues for q in row)
        assert (
            metrics["msgs_sent"] == metrics["msgs_delivered"] + metrics["msgs_dropped"] + in_flight
        )
        assert metrics["msgs_sent"] == 5 * 12 + 11 * 9  # robot 1 sends nothing from 1.0 s


def test_shared_mode_knows_at_once_decentralised_after_the_timeout() -> None:
    shared = acp_env.parallel_env("two_rooms", **FAIL_1)
    dec = acp_env.parallel_env(
        "two_rooms", **{"belief.mode": "decentralised", "comms.timeout": 1.0, **FAIL_1}
    )
    for env in (shared, dec):
        env.reset(seed=0)
        for _ in range(6):
            env.step(still(env))
    assert not shared.unwrapped.believed_alive(0)[1]
    assert dec.unwrapped.believed_alive(0)[1]  # heard from it 0.2 s ago
    believed = []
    for _ in range(8):
        *_, infos = dec.step(still(dec))
        believed.append(infos["robot_0"]["teammates_believed_alive"])
    # last heard at step 4 (0.8 s); the timeout of 5 steps expires after step 9 (1.8 s)
    assert believed == [3, 3, 3, 3, 2, 2, 2, 2]
    assert dec.unwrapped.believed_alive(1)[1] == False  # noqa: E712 - it knows it failed


def test_every_robot_failing_ends_the_episode_with_metrics() -> None:
    env = acp_env.parallel_env("two_rooms", **{"robots.failure_rate": 1.0})
    env.reset(seed=0)
    for _ in range(200):
        env.step(still(env))
        if not env.agents:
            break
    assert not env.agents
    episode = env.unwrapped.last_episode_metrics
    assert episode["robots_failed"] == 4 and episode["completion_after_failure_s"] is None


def test_failure_free_scenarios_keep_their_metrics_keys() -> None:
    env = acp_env.parallel_env("two_rooms", **{"episode.max_time": 0.4})
    env.reset(seed=0)
    env.step(still(env))
    env.step(still(env))
    assert not env.agents
    assert "robots_failed" not in env.unwrapped.last_episode_metrics
    assert "msgs_sent" not in env.unwrapped.last_episode_metrics


SCRIPT = textwrap.dedent(
    """
    import hashlib, numpy as np, acp_env
    ov = {ov!r}
    env = acp_env.parallel_env("two_rooms", **ov)
    h = hashlib.sha256()
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(40):
        if not env.agents:
            break
        obs, rew, term, trunc, infos = env.step({{a: rng.uniform(-1, 1, 2) for a in env.agents}})
        for a in sorted(obs):
            h.update(obs[a]["belief"].tobytes())
            h.update(repr((rew[a], term[a], sorted(infos[a].items()))).encode())
        for pf in env.unwrapped.beliefs:
            h.update(pf.positions.tobytes())
    print(h.hexdigest())
    """
)


def test_decentralised_episodes_reproduce_across_processes() -> None:
    ov = {**LOSSY, **FAIL_1, "robots.failure_rate": 0.05}
    code = SCRIPT.format(ov=ov)
    outs = [
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
        for _ in range(2)
    ]
    namespace: dict[str, Any] = {}
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(code, namespace)  # the same script in this process
    assert outs[0] == outs[1] == buf.getvalue().strip()
