"""Remedies for a team split by short radio range, and the geometric fusion (issue 15).

Multi-hop relaying (``comms.hops``): routes over working teammates, latency per link, every
retransmission counted. Range-aware liveness (``comms.liveness: in_range``): a teammate out of
reach is not taken for failed. The ``geometric`` fusion: the weighted geometric mean of the
robots' belief histograms.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import parallel_api_test, parallel_seed_test

import acp_env
from acp_env.comms import Network, hop_counts
from acp_env.config import CommsConfig
from acp_env.fusion import BeliefGrid, GeometricFusion
from acp_env.maps import FloorPlan

# conftest's small map: "west" x 0..6, y 0..3 and "east" x 6.3..9.3, y 0..2
WEST_A, WEST_B, EAST = (1.0, 1.0), (5.0, 2.5), (7.5, 1.0)  # A–B and B–EAST within 4.5 m
DEC = {"belief.mode": "decentralised"}


def network(floorplan: FloorPlan, n: int = 3, **comms: object) -> Network:
    return Network(CommsConfig(**comms), floorplan, n, 0.2)  # type: ignore[arg-type]


def bfs_hops(up: np.ndarray, relays: np.ndarray, max_hops: int) -> np.ndarray:
    """Reference: breadth-first search from every robot, forwarding only through relays."""
    m = len(up)
    out = np.zeros((m, m), dtype=np.int64)
    for i in range(m):
        dist = {i: 0}
        queue = deque([i])
        while queue:
            k = queue.popleft()
            if dist[k] == max_hops or (k != i and not relays[k]):
                continue
            for j in np.flatnonzero(up[k]):
                if int(j) not in dist:
                    dist[int(j)] = dist[k] + 1
                    queue.append(int(j))
        for j, d in dist.items():
            if j != i:
                out[i, j] = d
    return out


@settings(max_examples=60, deadline=None)
@given(
    m=st.integers(1, 7),
    max_hops=st.integers(1, 6),
    data=st.data(),
)
def test_hop_counts_are_shortest_routes_through_working_relays(m, max_hops, data) -> None:
    up = np.array(data.draw(st.lists(st.booleans(), min_size=m * m, max_size=m * m))).reshape(m, m)
    np.fill_diagonal(up, False)
    relays = np.array(data.draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    np.testing.assert_array_equal(hop_counts(up, relays, max_hops), bfs_hops(up, relays, max_hops))


def test_a_relay_carries_a_message_out_of_direct_range(small_floorplan: FloorPlan) -> None:
    pos = np.array([WEST_A, WEST_B, EAST])
    alive = np.ones(3, dtype=bool)
    assert math.dist(WEST_A, EAST) > 4.5
    direct = network(small_floorplan, range=4.5, latency=0.4)
    direct.send(0, pos, alive, {(0, 2): "x"}, np.random.default_rng(0))
    assert direct.totals["dropped"] == 1

    relayed = network(small_floorplan, range=4.5, latency=0.4, hops=2)
    relayed.send(0, pos, alive, {(0, 2): "x", (0, 1): "y"}, np.random.default_rng(0))
    assert [m.payload for m in relayed.deliver(2, alive)] == ["y"]  # one link: 2 steps
    (msg,) = relayed.deliver(4, alive)  # two links: twice the latency
    assert (msg.payload, msg.hops, msg.sender, msg.receiver) == ("x", 2, 0, 2)
    assert msg.sender_xy == WEST_A
    assert relayed.totals == {"sent": 2, "delivered": 2, "dropped": 0, "late": 0, "relayed": 1}


def test_a_failed_robot_relays_nothing(small_floorplan: FloorPlan) -> None:
    pos = np.array([WEST_A, WEST_B, EAST])
    alive = np.array([True, False, True])
    net = network(small_floorplan, range=4.5, hops=3)
    net.send(0, pos, alive, {(0, 2): "x"}, np.random.default_rng(0))
    assert net.deliver(0, alive) == [] and net.totals["dropped"] == 1


def test_a_relayed_copy_does_not_hold_back_a_later_direct_one(small_floorplan: FloorPlan) -> None:
    net = network(small_floorplan, range=4.5, latency=0.4, hops=2)  # 2 steps per link
    alive = np.ones(3, dtype=bool)
    far = np.array([WEST_A, WEST_B, EAST])  # 0 → 2 needs the relay: sent at 0, due at 4
    near = np.array([WEST_A, WEST_B, (3.0, 1.0)])  # then robot 2 comes close: sent 1, due 3
    net.send(0, far, alive, {(0, 2): "relayed"}, np.random.default_rng(0))
    net.send(1, near, alive, {(0, 2): "direct"}, np.random.default_rng(0))
    assert [m.payload for m in net.deliver(3, alive)] == ["direct"]
    assert [m.payload for m in net.deliver(4, alive)] == ["relayed"]


def run_pair(overrides: list[dict], n: int = 25, seed: int = 4) -> list:
    envs = [acp_env.parallel_env("two_rooms", **DEC, **ov) for ov in overrides]
    for env in envs:
        env.reset(seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(n):
        actions = {a: rng.uniform(-1, 1, 2) for a in envs[0].agents}
        for env in envs:
            env.step(actions)
    return [env.unwrapped for env in envs]


def test_relaying_changes_nothing_when_every_link_is_up() -> None:
    """Range inf and no loss: no route needs a relay, so the episode is the same bit for bit."""
    a, b = run_pair([{"comms.hops": 1}, {"comms.hops": 4}])
    for pa, pb in zip(a.beliefs, b.beliefs, strict=True):
        np.testing.assert_array_equal(pa.positions, pb.positions)
    assert b.episode_metrics()["msgs_relayed"] == 0


def test_relaying_routes_around_lost_links() -> None:
    """A link's loss draw decides it for this broadcast; other robots relay around it."""
    a, b = run_pair([{"comms.drop": 0.3, "comms.hops": h} for h in (1, 2)])
    ma, mb = a.episode_metrics(), b.episode_metrics()
    assert ma["msgs_sent"] == mb["msgs_sent"]
    assert mb["msgs_delivered"] > ma["msgs_delivered"] and mb["msgs_relayed"] > 0
    # every copy lost on its direct link but relayed counts one retransmission
    assert mb["msgs_delivered"] - ma["msgs_delivered"] == mb["msgs_relayed"]


def test_relaying_joins_a_chain_of_robots() -> None:
    """Robots 3 m apart in a row with a 4 m range: only neighbours hear each other directly;
    with 3 hops every robot hears every other, and the relays are counted."""
    starts = [[-9.0, -2.0], [-6.0, -2.0], [-3.0, -2.0], [0.0, -2.0]]
    counts = {}
    for hops in (1, 3):
        env = acp_env.parallel_env(
            "two_rooms", **DEC, **{"robots.starts": starts, "comms.range": 4.0, "comms.hops": hops}
        )
        env.reset(seed=0)
        *_, infos = env.step({a: np.zeros(2) for a in env.agents})
        counts[hops] = env.unwrapped.episode_metrics()
    assert infos["robot_0"]["msgs_relayed"] == counts[3]["msgs_relayed"]  # one step: the same
    assert counts[1]["msgs_delivered"] == 6  # 3 neighbouring pairs, both ways
    assert counts[3]["msgs_delivered"] == 12
    assert counts[3]["msgs_relayed"] == 2 * (2 * 1 + 1 * 2)  # 0↔2, 1↔3 one relay; 0↔3 two


def test_in_range_liveness_keeps_out_of_range_teammates_alive() -> None:
    """Robots far apart with a short range hear nobody: ``heard`` takes every teammate for
    failed after the timeout, ``in_range`` does not (their last known places are out of reach)."""
    believed = {}
    for liveness in ("heard", "in_range"):
        env = acp_env.parallel_env(
            "two_rooms",
            **DEC,
            **{"comms.range": 1.0, "comms.timeout": 1.0, "comms.liveness": liveness},
        )
        env.reset(seed=0)
        for _ in range(10):
            env.step({a: np.zeros(2) for a in env.agents})
        believed[liveness] = [env.unwrapped.believed_alive(i).sum() for i in range(4)]
    assert believed == {"heard": [1, 1, 1, 1], "in_range": [4, 4, 4, 4]}


def test_in_range_liveness_detects_a_failure_within_reach() -> None:
    """Range inf: every last known place is in reach, so a failed robot is found out after the
    timeout, as with ``heard``; before its failure it is believed alive."""
    env = acp_env.parallel_env(
        "two_rooms",
        **DEC,
        **{
            "comms.liveness": "in_range",
            "comms.timeout": 1.0,
            "robots.failures": [{"robot": 1, "at_s": 1.0}],
        },
    )
    env.reset(seed=0)
    alive_seen = []
    for _ in range(20):
        env.step({a: np.zeros(2) for a in env.agents})
        alive_seen.append(bool(env.unwrapped.believed_alive(0)[1]))
    assert alive_seen[:10] == [True] * 10  # failed at 1 s, still believed for the 1 s timeout
    assert not any(alive_seen[12:])


# ---------------------------------------------------------------------- geometric fusion


def test_belief_grid_messages_keep_the_mass(small_floorplan: FloorPlan) -> None:
    grid = BeliefGrid(small_floorplan, 1.0)
    rng = np.random.default_rng(0)
    points = small_floorplan.sample_free(500, rng)
    hist = grid.masses(grid.index(points), np.full(500, 1 / 500))
    assert grid.valid[hist > 0].all() and abs(hist.sum() - 1) < 1e-12
    cells, masses = grid.sparse(hist, 5)
    assert len(cells) == 5 and np.all(np.diff(masses) <= 0) and masses[0] == hist.max()
    dense = grid.dense(cells, masses)
    assert abs(dense.sum() - 1) < 1e-12 and not dense[~grid.valid].any()
    np.testing.assert_array_equal(dense[cells], masses)
    full = grid.dense(*grid.sparse(hist, grid.n_valid))
    np.testing.assert_allclose(full, hist)


def geometric_env(**overrides: object):
    env = acp_env.parallel_env("two_rooms", **DEC, **{"comms.fusion": "geometric", **overrides})
    env.reset(seed=0)
    fusion = env.unwrapped._beliefs.fusion
    assert isinstance(fusion, GeometricFusion)
    return env, fusion


def test_geometric_fusion_of_identical_beliefs_changes_nothing() -> None:
    env, fusion = geometric_env()
    pf = env.unwrapped.beliefs[0]
    before = pf.positions.copy()
    own = fusion.grid.masses(fusion.grid.index(pf.positions), pf.weights)
    fusion._fuse(0, [own, own])
    np.testing.assert_array_equal(np.sort(pf.positions, axis=0), np.sort(before, axis=0))


def test_geometric_fusion_keeps_a_teammates_cleared_region_cleared() -> None:
    """A teammate whose belief holds nothing west of x = 0 pulls the robot's mass there down
    (a mixture would have kept half of it), and never below what its own belief says is
    possible elsewhere."""
    env, fusion = geometric_env()
    pf = env.unwrapped.beliefs[0]
    grid = fusion.grid
    west = pf.positions[:, 0] < 0
    share_before = pf.weights[west].sum()
    own = grid.masses(grid.index(pf.positions), pf.weights)
    centres = grid.origin + grid.cell * (
        np.stack(np.unravel_index(np.arange(own.size), (grid.n_rows, grid.n_cols))[::-1], axis=1)
        + 0.5
    )
    cleared = np.where(centres[:, 0] < 0, 0.0, own)
    fusion._fuse(0, [cleared / cleared.sum()])
    share_after = (pf.positions[:, 0] < 0).mean()
    assert share_after < 0.5 * share_before


def test_geometric_fusion_runs_the_episode_and_is_counted() -> None:
    env, _ = geometric_env(**{"comms.period": 1.0, "comms.bandwidth": 40})
    u = env.unwrapped
    rng = np.random.default_rng(0)
    for _ in range(11):
        env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        for pf in u.beliefs:
            assert np.all(np.isfinite(pf.weights)) and u.floorplan.is_valid(pf.positions).all()
    assert u.episode_metrics()["geometric_fusions"] == 3 * 4  # steps 0, 5, 10; 4 receivers


@pytest.mark.parametrize(
    "overrides",
    [
        {"comms.fusion": "geometric", "comms.drop": 0.3, "comms.period": 0.4},
        {"comms.hops": 3, "comms.range": 6.0, "comms.liveness": "in_range", "comms.drop": 0.3},
    ],
    ids=["geometric", "relay_in_range"],
)
def test_pettingzoo_parallel_tests(overrides: dict) -> None:
    parallel_api_test(acp_env.parallel_env("two_rooms", **DEC, **overrides), num_cycles=30)
    parallel_seed_test(lambda: acp_env.parallel_env("two_rooms", **DEC, **overrides), num_cycles=15)
