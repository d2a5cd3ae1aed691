"""Tests of acp_env.target: the child stays in free space, changes room only through doors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import acp_env
from acp_env.config import TargetConfig
from acp_env.maps import FloorPlan
from acp_env.target import Target

DT = 0.2  # [s]


def walk(
    floorplan: FloorPlan, config: TargetConfig, n_steps: int, seed: int = 0
) -> tuple[Target, np.ndarray, np.ndarray]:
    """Run a target; returns it, its positions (n_steps + 1, 2) and ``room`` after each step."""
    rng = np.random.default_rng(seed)
    target = Target(floorplan, config, rng)
    positions, rooms = [target.position.copy()], [target.room]
    for _ in range(n_steps):
        target.step(DT, rng)
        positions.append(target.position.copy())
        rooms.append(target.room)
    return target, np.array(positions), np.array(rooms)


def test_starts_in_a_start_room_even_one_robots_cannot_enter(small_floorplan: FloorPlan) -> None:
    for seed in range(20):
        target = Target(
            small_floorplan,
            TargetConfig(start_rooms=["closet"], margin=0.2),
            np.random.default_rng(seed),
        )
        assert target.room == 2
        x, y = target.position
        assert 1.2 <= x <= 2.3 and 3.5 <= y <= 4.1  # the closet minus the margin
        assert small_floorplan.is_valid(target.position[None]).all()
        assert not small_floorplan.is_accessible(target.position[None]).any()
    rooms = {
        Target(
            small_floorplan, TargetConfig(start_rooms=["west", "east"]), np.random.default_rng(s)
        ).room
        for s in range(40)
    }
    assert rooms == {0, 1}


def test_without_room_changes_it_wanders_inside_its_room(small_floorplan: FloorPlan) -> None:
    cfg = TargetConfig(start_rooms=["east"], sigma=0.3, room_change_rate=0.0, margin=0.2)
    target, positions, rooms = walk(small_floorplan, cfg, 2000)
    assert (rooms == 1).all() and target.room_changes == 0
    assert (small_floorplan.room_of(positions) == 1).all()
    assert positions[:, 0].min() >= 6.5 - 1e-12 and positions[:, 0].max() <= 9.1 + 1e-12
    assert positions[:, 1].min() >= 0.2 - 1e-12 and positions[:, 1].max() <= 1.8 + 1e-12
    steps = np.diff(positions, axis=0)
    assert (np.abs(steps) > 0).any(axis=1).mean() > 0.5  # it does move
    # a random walk with sigma 0.3 per axis: moves look like N(0, 0.3^2) (rejections aside)
    accepted = steps[(steps != 0).any(axis=1)]
    assert 0.2 < accepted.std() < 0.35


def test_sigma_zero_and_no_room_changes_means_it_stands_still(small_floorplan: FloorPlan) -> None:
    cfg = TargetConfig(start_rooms=["west"], sigma=0.0, room_change_rate=0.0)
    _, positions, _ = walk(small_floorplan, cfg, 100)
    assert (positions == positions[0]).all()


def _check_room_changes(floorplan: FloorPlan, positions: np.ndarray) -> set[tuple[int, int]]:
    """Every position is valid, every step stays in free space, and the room sequence (doorways
    skipped) only moves between rooms a door joins. Returns the room transitions seen."""
    assert floorplan.is_valid(positions).all()
    assert floorplan.segments_free(positions[:-1], positions[1:], spacing=0.01).all()
    doors = {frozenset((d.a, d.b)) for d in floorplan.doors}
    rooms = floorplan.room_of(positions)
    seq = rooms[rooms >= 0]
    changes = set()
    for a, b in itertools.pairwise(seq):
        if a != b:
            assert frozenset((a, b)) in doors, (a, b)
            changes.add((int(a), int(b)))
    return changes


def test_changes_rooms_through_doors(small_floorplan: FloorPlan) -> None:
    cfg = TargetConfig(start_rooms=["closet"], sigma=0.1, speed=0.5, room_change_rate=0.5)
    target, positions, rooms = walk(small_floorplan, cfg, 4000, seed=1)
    changes = _check_room_changes(small_floorplan, positions)
    assert target.room_changes > 20
    assert {(2, 0), (0, 2), (0, 1), (1, 0)} <= changes  # both doors, both ways
    room_of = small_floorplan.room_of(positions)
    assert (room_of == -1).any()  # it was seen in doorways on its way
    # the room index changes when the child sets off, to a neighbour of the room it left
    doors = {frozenset((d.a, d.b)) for d in small_floorplan.doors}
    switches = np.flatnonzero(np.diff(rooms) != 0)
    assert len(switches) == target.room_changes
    for k in switches:
        assert frozenset((rooms[k], rooms[k + 1])) in doors
    # walking speed while changing room: no step longer than speed * dt
    steps = np.hypot(*np.diff(positions, axis=0).T)
    assert steps[switches].max() <= 0.5 * DT + 1e-9


def test_changes_rooms_on_the_hospital_floor() -> None:
    env = acp_env.parallel_env("hospital", **{"target.room_change_rate": 1.0})
    cfg, fp = env.config, env.floorplan
    target, positions, _ = walk(fp, cfg.target, 3000, seed=2)
    changes = _check_room_changes(fp, positions)
    assert target.room_changes > 10  # the wards are large: each walk takes up to ~30 s
    assert len({r for pair in changes for r in pair}) >= 4


@pytest.mark.parametrize("seed", range(3))
def test_the_env_target_stays_valid_with_frequent_room_changes(seed: int) -> None:
    env = acp_env.parallel_env(
        "corridor", **{"target.room_change_rate": 1.0, "filter.n_particles": 20}
    )
    env.reset(seed=seed)
    positions = [env.target_position]
    for _ in range(400):
        env.step({a: np.zeros(2) for a in env.agents})
        positions.append(env.target_position)
    positions_arr = np.array(positions)
    _check_room_changes(env.floorplan, positions_arr)
    rooms = set(env.floorplan.room_of(positions_arr).tolist())
    assert 0 in rooms and rooms & {1, 2}  # the corridor, and a room robots cannot enter
    assert env.target.room_changes >= 2
