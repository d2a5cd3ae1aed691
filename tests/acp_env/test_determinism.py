"""Seeded episodes are reproducible bit for bit: in one process, across processes, via pickle."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import textwrap
from typing import Any

import cloudpickle
import numpy as np
import pytest

import acp_env
from acp_env.env import ACPParallelEnv

Step = tuple[dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, Any]]


def run(env: ACPParallelEnv, n_steps: int, action_seed: int) -> list[Step]:
    """``n_steps`` of seeded random actions (or until the episode ends)."""
    rng = np.random.default_rng(action_seed)
    out = []
    for _ in range(n_steps):
        if not env.agents:
            break
        out.append(env.step({a: rng.uniform(-1.2, 1.2, 2) for a in env.agents}))
    return out


def assert_same(a: list[Step], b: list[Step]) -> None:
    assert len(a) == len(b)
    for (obs1, rew1, term1, trunc1, info1), (obs2, rew2, term2, trunc2, info2) in zip(
        a, b, strict=True
    ):
        assert obs1.keys() == obs2.keys()
        for agent in obs1:
            for key in ("belief", "state"):
                assert np.array_equal(obs1[agent][key], obs2[agent][key])
        assert rew1 == rew2 and term1 == term2 and trunc1 == trunc2
        assert repr(info1) == repr(info2)  # repr: NaN metrics compare equal, floats bit for bit


def test_same_seed_same_episode_in_one_process() -> None:
    env1 = acp_env.parallel_env("two_rooms")
    env2 = acp_env.parallel_env("two_rooms")
    obs1, info1 = env1.reset(seed=7)
    obs2, info2 = env2.reset(seed=7)
    assert all(np.array_equal(obs1[a]["belief"], obs2[a]["belief"]) for a in obs1)
    assert repr(info1) == repr(info2)
    assert_same(run(env1, 200, 1), run(env2, 200, 1))
    assert np.array_equal(env1.belief.positions, env2.belief.positions)
    assert np.array_equal(env1.target_position, env2.target_position)


def test_reset_with_the_same_seed_replays_the_episode() -> None:
    env = acp_env.parallel_env("two_rooms", **{"episode.max_time": 4.0})
    env.reset(seed=3)
    first = run(env, 100, 2)
    assert env.agents == [] and env.steps == 20  # ran to the end
    env.reset(seed=3)
    assert_same(first, run(env, 100, 2))


def test_different_seeds_and_unseeded_resets_differ() -> None:
    env = acp_env.parallel_env("two_rooms")
    env.reset(seed=0)
    positions0, target0 = env.belief.positions.copy(), env.target_position
    env.reset(seed=1)
    assert not np.array_equal(env.belief.positions, positions0)
    assert not np.array_equal(env.target_position, target0)
    env.reset()  # continues the generator of seed 1: a new episode, not a replay
    assert not np.array_equal(env.belief.positions, positions0)
    a = acp_env.parallel_env("two_rooms")
    a.reset(seed=1)
    a.reset()
    assert np.array_equal(a.belief.positions, env.belief.positions)


SCRIPT = textwrap.dedent(
    """
    import hashlib, sys
    import numpy as np
    import acp_env

    def episode_hash(name, seed, n_steps):
        env = acp_env.parallel_env(name, **{"episode.max_time": 16.0})  # ends after 80 steps
        obs, infos = env.reset(seed=seed)
        rng = np.random.default_rng(seed + 1)
        h = hashlib.sha256()
        for _ in range(n_steps):
            for a in sorted(obs):
                h.update(obs[a]["belief"].tobytes())
                h.update(obs[a]["state"].tobytes())
            h.update(repr(infos).encode())
            if not env.agents:
                break
            obs, rewards, terms, truncs, infos = env.step(
                {a: rng.uniform(-1, 1, 2) for a in env.agents})
            h.update(repr((rewards, terms, truncs)).encode())
        return h.hexdigest()

    if __name__ == "__main__":
        print(episode_hash(sys.argv[1], int(sys.argv[2]), int(sys.argv[3])))
    """
)


def test_same_seed_same_episode_across_processes(tmp_path: Any) -> None:
    script = tmp_path / "episode_hash.py"
    script.write_text(SCRIPT)
    args = ["two_rooms", "11", "100"]
    procs = []
    for hash_seed in ("0", "4242"):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        procs.append(
            subprocess.Popen(
                [sys.executable, str(script), *args],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
        )
    namespace: dict[str, Any] = {}
    exec(compile(SCRIPT, str(script), "exec"), namespace)  # our own script
    here = namespace["episode_hash"]("two_rooms", 11, 100)
    outs = [p.communicate(timeout=120) for p in procs]
    for proc, (_, err) in zip(procs, outs, strict=True):
        assert proc.returncode == 0, err
    assert [out.strip() for out, _ in outs] == [here, here]
    assert here != namespace["episode_hash"]("two_rooms", 12, 100)  # the hash sees the seed


@pytest.mark.parametrize(
    "dumps_loads",
    [(pickle.dumps, pickle.loads), (cloudpickle.dumps, cloudpickle.loads)],
    ids=["pickle", "cloudpickle"],
)
def test_pickled_env_continues_identically(dumps_loads: tuple[Any, Any]) -> None:
    dumps, loads = dumps_loads
    env = acp_env.parallel_env("two_rooms", **{"robots.starts.1": [-17.0, -3.0]})
    env.reset(seed=5)
    run(env, 30, 0)
    clone = loads(dumps(env))
    assert clone is not env and clone.world.space is not env.world.space
    assert clone.sim_time == env.sim_time and clone.agents == env.agents
    after_env, after_clone = run(env, 60, 9), run(clone, 60, 9)
    assert_same(after_env, after_clone)
    assert repr(env.episode_metrics()) == repr(clone.episode_metrics())
    assert np.array_equal(env.robot_positions, clone.robot_positions)
    # the contact callbacks survived: both count the same wall contacts
    walls = []
    for e in (env, clone):
        before = e.episode_metrics()["collisions_robot_wall"]
        for _ in range(25):
            e.step({a: np.array([-1.0, 0.0]) for a in e.agents})
        walls.append(e.episode_metrics()["collisions_robot_wall"] - before)
    assert walls[0] == walls[1] >= 1
    # the clone is independent: stepping it does not move the original
    before = env.robot_positions.copy()
    run(clone, 5, 3)
    assert np.array_equal(env.robot_positions, before)
