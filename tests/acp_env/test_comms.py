"""The simulated network: reachability (range, walls), loss, latency, counters, reproducibility."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from acp_env.comms import Network, steps_of
from acp_env.config import CommsConfig, MapConfig
from acp_env.maps import FloorPlan

# conftest's small map: "west" x 0..6, y 0..3 and "east" x 6.3..9.3, y 0..2, a door at y 1.1..1.9
WEST_A, WEST_B = (1.0, 1.0), (5.0, 2.5)
EAST = (7.5, 1.0)


def network(floorplan: FloorPlan, n: int = 3, dt: float = 0.2, **comms: object) -> Network:
    return Network(CommsConfig(**comms), floorplan, n, dt)  # type: ignore[arg-type]


def test_steps_of_rounds_up_with_tolerance() -> None:
    assert steps_of(0.0, 0.2) == 0
    assert steps_of(0.6, 0.2) == 3  # 0.6 / 0.2 = 2.9999999999999996
    assert steps_of(0.5, 0.2) == 3


def test_range_limits_links_symmetrically(small_floorplan: FloorPlan) -> None:
    net = network(small_floorplan, range=4.5)
    links = net.reachable(np.array([WEST_A, WEST_B, EAST]))
    d = [math.dist(WEST_A, WEST_B), math.dist(WEST_A, EAST), math.dist(WEST_B, EAST)]
    assert d[0] < 4.5 < d[1] and d[2] < 4.5
    expected = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=bool)
    np.testing.assert_array_equal(links, expected)


def test_walls_block_links_with_line_of_sight(small_floorplan: FloorPlan) -> None:
    through_wall = np.array([(5.5, 0.3), (7.0, 1.9), (1.0, 1.0)])  # crosses x = 6 at y = 0.8
    assert network(small_floorplan).reachable(through_wall)[0, 1]
    links = network(small_floorplan, line_of_sight=True).reachable(through_wall)
    assert not links[0, 1] and not links[1, 0]
    assert links[0, 2] and links[2, 0]  # both in "west": free line
    door = np.array([(5.0, 1.5), (7.0, 1.5), (1.0, 1.0)])  # straight through the door
    assert network(small_floorplan, line_of_sight=True).reachable(door)[0, 1]


def test_latency_delivers_after_whole_steps_in_fifo_order(small_floorplan: FloorPlan) -> None:
    net = network(small_floorplan, latency=0.5)  # 3 steps of 0.2 s
    pos = np.array([WEST_A, WEST_B, EAST])
    alive = np.ones(3, dtype=bool)
    rng = np.random.default_rng(0)
    net.send(0, pos, alive, {(0, 1): "a"}, rng)
    net.send(1, pos, alive, {(0, 1): "b"}, rng)
    assert net.deliver(2, alive) == []
    first = net.deliver(3, alive)
    assert [m.payload for m in first] == ["a"] and first[0].sent_step == 0
    assert [m.payload for m in net.deliver(10, alive)] == ["b"]
    assert net.totals == {"sent": 2, "delivered": 2, "dropped": 0, "late": 0, "relayed": 0}


def test_failed_receivers_and_senders(small_floorplan: FloorPlan) -> None:
    net = network(small_floorplan)
    pos = np.array([WEST_A, WEST_B, EAST])
    senders = np.array([True, False, True])
    net.send(0, pos, senders, {(0, 1): 1, (1, 0): 2, (2, 0): 3}, np.random.default_rng(0))
    assert net.totals["sent"] == 2  # robot 1 has failed: it sends nothing
    got = net.deliver(0, np.array([True, False, True]))
    assert [(m.sender, m.receiver) for m in got] == [(2, 0)]  # nothing read by a failed robot
    assert net.totals == {"sent": 2, "delivered": 1, "dropped": 1, "late": 0, "relayed": 0}


@settings(max_examples=30, deadline=None)
@given(drop=st.floats(0.0, 1.0), seed=st.integers(0, 2**32 - 1))
def test_losses_are_counted_and_reproducible(drop: float, seed: int) -> None:
    fp = _small_floorplan()
    pos = np.array([WEST_A, WEST_B, EAST])
    alive = np.ones(3, dtype=bool)
    payloads = {(i, j): (i, j) for i in range(3) for j in range(3) if i != j}
    runs = []
    for _ in range(2):
        net = network(fp, drop=drop)
        rng = np.random.default_rng(seed)
        for step in range(20):
            net.send(step, pos, alive, payloads, rng)
        delivered = [(m.sender, m.receiver) for m in net.deliver(99, alive)]
        runs.append((net.totals.copy(), delivered))
    (totals, delivered), (totals2, delivered2) = runs
    assert totals == totals2 and delivered == delivered2
    assert totals["sent"] == 120 == totals["delivered"] + totals["dropped"]
    if drop == 0.0:
        assert totals["dropped"] == 0
    if drop == 1.0:
        assert totals["delivered"] == 0


@functools.cache
def _small_floorplan() -> FloorPlan:
    """conftest's small map (hypothesis tests cannot take function-scoped fixtures)."""
    from tests.conftest import SMALL_MAP

    return FloorPlan(MapConfig.model_validate(SMALL_MAP))


def test_the_draw_does_not_depend_on_geometry(small_floorplan: FloorPlan) -> None:
    """One (m, m) draw per broadcast, in or out of range: the episode stream stays aligned."""
    near, far = np.array([WEST_A, WEST_B, EAST]), np.array([WEST_A, (5.9, 2.9), (9.0, 0.2)])
    states = []
    for pos in (near, far):
        rng = np.random.default_rng(3)
        network(small_floorplan, range=2.0, drop=0.5).send(
            0, pos, np.ones(3, dtype=bool), {(0, 1): 0, (1, 2): 0}, rng
        )
        states.append(rng.random())
    assert states[0] == states[1]


def test_broadcast_period(small_floorplan: FloorPlan) -> None:
    net = network(small_floorplan, period=0.6)
    assert [s for s in range(10) if net.is_broadcast_step(s)] == [0, 3, 6, 9]


@pytest.mark.parametrize("n", [1, 2])
def test_a_lone_robot_has_no_links(small_floorplan: FloorPlan, n: int) -> None:
    links = network(small_floorplan, n=n).reachable(np.array([WEST_A, EAST][:n]))
    assert links.shape == (n, n) and links.sum() == (0 if n == 1 else 2)
