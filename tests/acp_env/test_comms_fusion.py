"""Decentralised beliefs: each robot's filter over the simulated network.

The correctness test of the ``readings`` fusion: with a perfect network every robot's filter is
the shared one bit for bit; with latency, or broadcasts every k steps, the replay of late readings
brings each filter back to the shared one as soon as it knows every reading.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import acp_env
from acp_env.belief import ParticleFilter
from acp_env.belief_sources import DecentralisedBeliefs
from acp_env.config import ScenarioConfig, load_scenario
from acp_env.env import PF_COLLAPSE, ACPParallelEnv
from acp_env.fusion import ReadingsFusion

DEC = {"belief.mode": "decentralised"}


def same(a: ParticleFilter, b: ParticleFilter) -> bool:
    return np.array_equal(a.positions, b.positions) and np.array_equal(a.log_weights, b.log_weights)


def random_steps(env: ACPParallelEnv, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        if not env.agents:
            return
        yield env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})


def make(scenario: Any = "two_rooms", **overrides: Any) -> ACPParallelEnv:
    return acp_env.parallel_env(scenario, **{**DEC, **overrides})


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [("two_rooms", {}), ("hospital", {"robots.count": 3, "filter.n_particles": 400})],
)
def test_perfect_network_gives_the_shared_filter_bit_for_bit(scenario, overrides) -> None:
    env = make(scenario, **overrides)
    env.reset(seed=7)
    u = env.unwrapped
    assert all(pf is not u.belief for pf in u.beliefs)
    assert len({id(pf) for pf in u.beliefs}) == u.n_robots
    for _ in random_steps(env, 60):
        assert all(same(pf, u.belief) for pf in u.beliefs)
    metrics = u.episode_metrics()
    assert metrics["msgs_dropped"] == metrics["msgs_late"] == metrics["oosm_replays"] == 0
    assert metrics["msgs_delivered"] == metrics["msgs_sent"] == 60 * u.n_robots * (u.n_robots - 1)


def test_the_oracle_equals_the_shared_mode_initial_particles() -> None:
    shared, dec = acp_env.parallel_env("two_rooms"), make()
    shared.reset(seed=3)
    dec.reset(seed=3)
    assert same(shared.unwrapped.belief, dec.unwrapped.belief)


@pytest.mark.parametrize("period_steps", [2, 3])
def test_periodic_broadcasts_catch_up_exactly(period_steps: int) -> None:
    """Broadcasting every k steps, each filter replays the missed readings at every broadcast
    and is then the shared filter bit for bit; in between it knows only its own readings."""
    env = make(**{"comms.period": 0.2 * period_steps})
    env.reset(seed=1)
    u = env.unwrapped
    for k, _ in enumerate(random_steps(env, 30)):
        equal = [same(pf, u.belief) for pf in u.beliefs]
        if k % period_steps == 0:
            assert all(equal), k
    assert u.episode_metrics()["oosm_replays"] > 0


def test_latency_replay_recovers_the_shared_history() -> None:
    """With latency L steps (and nothing lost), once the readings of step s have arrived every
    robot's saved state after step s equals the shared filter's after step s, bit for bit."""
    latency_steps = 3
    env = make(**{"comms.latency": 0.2 * latency_steps})
    env.reset(seed=2)
    u = env.unwrapped
    history = []
    for k, _ in enumerate(random_steps(env, 25)):
        history.append((u.belief.positions.copy(), u.belief.log_weights.copy()))
        fusion = u._beliefs.fusion
        assert isinstance(fusion, ReadingsFusion)
        s = k - latency_steps  # the step whose readings arrived now
        if s >= 0:
            for j in range(u.n_robots):
                saved = fusion._saved[j][s + 1].pf_state
                np.testing.assert_array_equal(saved["positions"], history[s][0])
                np.testing.assert_array_equal(saved["_log_weights"], history[s][1])
        if k >= latency_steps:
            assert not any(same(pf, u.belief) for pf in u.beliefs)  # it still lacks L steps


def test_lossy_limited_network_counts_everything() -> None:
    env = make(
        **{
            "comms.drop": 0.3,
            "comms.range": 4.0,
            "comms.latency": 0.4,
            "comms.line_of_sight": True,
            "comms.window": 0.4,
        }
    )
    env.reset(seed=0)
    infos_seen = []
    for *_, infos in random_steps(env, 80):
        infos_seen.append(infos)
    m = env.unwrapped.episode_metrics()
    assert m["msgs_sent"] == 80 * 12
    assert m["msgs_sent"] == m["msgs_delivered"] + m["msgs_dropped"] + sum(
        len(q) for row in env.unwrapped._beliefs.network.queues for q in row
    )
    assert m["msgs_dropped"] > 0.3 * m["msgs_sent"] * 0.5
    assert m["msgs_late"] > 0  # a 0.4 s window cannot absorb drops with 0.4 s latency
    per_step = sum(i["robot_0"]["msgs_dropped"] for i in infos_seen)
    assert per_step == m["msgs_dropped"]
    for infos in infos_seen:
        for info in infos.values():
            assert all(isinstance(v, (bool, int, float)) or v is None for v in info.values())


def test_no_network_means_own_readings_only_and_teammates_look_failed() -> None:
    env = make(**{"comms.drop": 1.0, "comms.timeout": 1.0})
    env.reset(seed=0)
    u = env.unwrapped
    steps = list(random_steps(env, 10))
    assert u.episode_metrics()["msgs_delivered"] == 0
    *_, infos = steps[-1]
    assert infos["robot_0"]["teammates_believed_alive"] == 0
    np.testing.assert_array_equal(u.believed_alive(2), [False, False, True, False])
    assert not any(same(pf, u.belief) for pf in u.beliefs)


def test_bandwidth_caps_the_readings_per_message(small_scenario: ScenarioConfig) -> None:
    cfg = load_scenario(
        small_scenario,
        overrides={**DEC, "comms.bandwidth": 1, "comms.period": 0.6, "robots.count": 3},
    )
    env = ACPParallelEnv(cfg)
    env.reset(seed=0)
    network = env._beliefs.network
    sizes: list[int] = []
    original = network.send

    def spy(step, positions, senders, payloads, rng):
        sizes.extend(len(entries) for entries, _ in payloads.values())
        original(step, positions, senders, payloads, rng)

    network.send = spy  # type: ignore[method-assign]
    list(random_steps(env, 12))
    assert sizes and max(sizes) == 1


def test_particles_fusion_merges_and_stays_valid() -> None:
    env = make(**{"comms.fusion": "particles", "comms.period": 1.0, "comms.bandwidth": 50})
    env.reset(seed=0)
    u = env.unwrapped
    for _ in random_steps(env, 30):
        for pf in u.beliefs:
            assert np.isfinite(pf.log_weights).any() and np.all(np.isfinite(pf.weights))
            assert abs(pf.weights.sum() - 1.0) < 1e-9
            assert u.floorplan.is_valid(pf.positions).all()
    assert u.episode_metrics()["particle_merges"] == 6 * 4  # steps 0, 5, ..., 25; 4 receivers


def test_particles_fusion_pairs_every_reachable_neighbour() -> None:
    """Unlike the authors' fixed pairs, every robot hears every robot it reaches."""
    env = make(**{"comms.fusion": "particles"})
    env.reset(seed=0)
    list(random_steps(env, 1))
    assert env.unwrapped.episode_metrics()["msgs_delivered"] == 12


def test_a_collapsed_robot_filter_recovers_without_nan(small_scenario: ScenarioConfig) -> None:
    cfg = load_scenario(
        small_scenario, overrides={**DEC, "comms.drop": 1.0, "target.start_rooms": ["west"]}
    )
    env = ACPParallelEnv(cfg)
    env.reset(seed=0)
    pf = env.beliefs[0]
    far = np.tile([[8.5, 0.5]], (pf.n_particles, 1))  # every hypothesis in "east"
    pf.set_particles(far)
    env.target.position[:] = env.robot_positions[0] + [0.1, 0.0]  # right beside robot 0
    env.sensor.sample = lambda *a, **k: (True, True)  # type: ignore[method-assign]
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    assert infos["robot_0"]["pf_collapse"] == PF_COLLAPSE["reinit"]
    assert np.all(np.isfinite(pf.weights)) and np.isfinite(infos["robot_0"]["entropy"])
    assert env.episode_metrics()["robot0_pf_collapses"] == 1


def test_observations_rewards_and_infos_come_from_each_robots_filter() -> None:
    env = make(**{"comms.drop": 1.0})
    env.reset(seed=0)
    u = env.unwrapped
    *_, (obs, rewards, _, _, infos) = random_steps(env, 15)
    for i, agent in enumerate(env.agents):
        pf = u.beliefs[i]
        np.testing.assert_array_equal(
            obs[agent]["belief"][0], u._obs_builder.density(pf.positions, pf.weights)
        )
        assert infos[agent]["accessible_mass"] == pf.accessible_mass()
        assert infos[agent]["entropy"] == pf.spatial_entropy(u.config.reward.entropy_cell)
    assert len(set(rewards.values())) > 1  # own beliefs, own belief terms


def test_decentralised_source_draws_one_seed_at_reset() -> None:
    cfg = load_scenario("two_rooms", overrides=DEC)
    env = ACPParallelEnv(cfg)
    rng = np.random.default_rng(5)
    oracle = ParticleFilter(env.floorplan, 100, 0.15, rng)
    state = rng.bit_generator.state
    DecentralisedBeliefs(cfg, env.floorplan, env.sensor, oracle, rng)
    check = np.random.default_rng(0)
    check.bit_generator.state = state
    check.integers(2**63)
    assert rng.bit_generator.state == check.bit_generator.state


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    drop=st.sampled_from([0.0, 0.2, 0.5]),
    latency_steps=st.integers(0, 3),
    period_steps=st.integers(1, 3),
    seed=st.integers(0, 1000),
)
def test_a_filter_holding_every_reading_through_a_step_is_the_oracle_there(
    drop: float, latency_steps: int, period_steps: int, seed: int
) -> None:
    """Under loss, latency and sparse broadcasts: whenever robot j holds every reading through
    step c, its filter after step c is the oracle's after c, bit for bit. (A reading missing
    when its step leaves the replay window is lost for good: from then on j differs.)"""
    env = make(
        "two_rooms",
        **{
            "robots.count": 3,
            "filter.n_particles": 200,
            "comms.drop": drop,
            "comms.latency": 0.2 * latency_steps,
            "comms.period": 0.2 * period_steps,
            "comms.window": 2.0,
        },
    )
    env.reset(seed=seed)
    u = env.unwrapped
    fusion = u._beliefs.fusion
    assert isinstance(fusion, ReadingsFusion)
    history = []
    everyone = np.ones(u.n_robots, dtype=bool)
    checked = 0
    lost = np.zeros(u.n_robots, dtype=bool)
    for k, _ in enumerate(random_steps(env, 30, seed)):
        history.append((u.belief.positions.copy(), u.belief.log_weights.copy()))
        for j in range(u.n_robots):
            c = fusion.complete_through(j, everyone, k)
            lost[j] |= c < k - fusion.window  # a gap is leaving the window
            if not lost[j] and c >= 0:
                pf = fusion.state_after(j, c, k)
                np.testing.assert_array_equal(pf.positions, history[c][0])
                np.testing.assert_array_equal(pf.log_weights, history[c][1])
                checked += 1
    if drop == 0.0:
        assert checked > 0


def test_a_decentralised_env_pickles_mid_episode() -> None:
    import pickle

    env = make(**{"comms.drop": 0.3, "comms.latency": 0.4})
    env.reset(seed=4)
    list(random_steps(env, 5))
    copy_ = pickle.loads(pickle.dumps(env))
    a = list(random_steps(env, 10, seed=9))
    b = list(random_steps(copy_, 10, seed=9))
    for (obs1, rew1, *_), (obs2, rew2, *_) in zip(a, b, strict=True):
        assert rew1 == rew2
        for agent in obs1:
            np.testing.assert_array_equal(obs1[agent]["belief"], obs2[agent]["belief"])


def test_robots_in_sync_take_the_oracles_step_and_its_collapse_count(
    small_scenario: ScenarioConfig,
) -> None:
    """Perfect network: every robot's filter is the oracle's, so it copies the oracle's step
    (``in_sync``); a collapse of the oracle is counted in every robot's filter too."""
    cfg = load_scenario(small_scenario, overrides={**DEC, "target.start_rooms": ["west"]})
    env = ACPParallelEnv(cfg)
    env.reset(seed=0)
    far = np.tile([[8.5, 0.5]], (env.belief.n_particles, 1))  # every hypothesis in "east"
    for pf in [env.belief, *env.beliefs]:
        pf.set_particles(far)
    env.target.position[:] = env.robot_positions[0] + [0.1, 0.0]
    env.sensor.sample = lambda *a, **k: (True, True)  # type: ignore[method-assign]
    env.step({a: np.zeros(2) for a in env.agents})
    fusion = env._beliefs.fusion
    assert isinstance(fusion, ReadingsFusion) and fusion.in_sync.all()
    assert env.belief.n_collapses == 1
    assert all(same(pf, env.belief) and pf.n_collapses == 1 for pf in env.beliefs)
    assert env.episode_metrics()["robot1_pf_collapses"] == 1


def test_a_robot_filter_changed_from_outside_is_not_overwritten_by_the_oracle() -> None:
    """The shortcut checks the state before the step: a custom prior set on one robot's filter
    mid-episode is filtered from, not replaced by the oracle's step."""
    env = make()
    env.reset(seed=0)
    u = env.unwrapped
    list(random_steps(env, 3))
    pf = u.beliefs[1]
    custom = u.floorplan.sample_free(pf.n_particles, np.random.default_rng(9))
    pf.set_particles(custom)
    list(random_steps(env, 1, seed=1))
    assert not same(pf, u.belief)
    assert all(same(other, u.belief) for k, other in enumerate(u.beliefs) if k != 1)
    fusion = u._beliefs.fusion
    assert isinstance(fusion, ReadingsFusion)
    np.testing.assert_array_equal(fusion.in_sync, [True, False, True, True])
