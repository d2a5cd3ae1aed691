"""Tests of baselines.allocation: the paper's divide/allocate, the consistent variant, fixed areas.

Measured behaviour of ``variant="paper"`` (recorded here, asserted only where it is a fact; the
figures come from ``allocation_overlap`` over seeds 0..49 of the two_rooms-like setting: N = 1000
particles uniform in x∈[-20, 20], y∈[-4, 4], p_ini = (-25, 0), p_end = (25, 0)):

- equal weights: a partition for m = 2, 4, 5, 8 (m divides N) in every seed; m = 3: 22 % of
  seeds overlap by 1 particle; m = 6: every seed, overlap ≤ 4 and unassigned ≤ 3; m = 7: 50 %,
  ≤ 3 and ≤ 3. Without the round-off guard in ``divide`` even m = 4 overlapped (mean 1.7).
- weights after a negative reading (4 discs of 2 m scaled by 0.05): m = 2 a partition; m = 4:
  80 % of seeds, overlap mean 8.4 (max 32), unassigned mean 0.14; m = 8: overlap mean 24.5
  (max 64), unassigned mean 3.0 (max 14).
- exponential weights: m = 4 overlap mean 6.5 (max 26); m = 8 overlap mean 28.5 (max 60),
  unassigned mean 9.2 (max 24).
- m = 2 with positive weights and no particle equidistant from p_ini and p_end is always a
  partition (the two robots run mirrored divisions); a property test below checks it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from baselines.allocation import (
    allocate,
    allocate_all,
    allocation_overlap,
    consistent_owners,
    divide,
    divide_authors,
    fixed_area_bounds,
    fixed_area_owners,
)

P_INI = np.array([-25.0, 0.0])
P_END = np.array([25.0, 0.0])
EPS = float(np.finfo(np.float64).eps)


def two_rooms_particles(seed: int, n: int = 1000) -> npt.NDArray[np.float64]:
    """(n, 2) [m] uniform particles in the large room of the paper's two_rooms scenario."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-20.0, 20.0, n), rng.uniform(-4.0, 4.0, n)])


def divide_reference(
    positions: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    w1: float,
    w2: float,
    p1: npt.NDArray[np.float64],
    p2: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """Algorithm 2 written naively (an O(N) scan per eviction), to check the heap version."""
    n = len(weights)
    sq = [np.sum((positions - p1) ** 2, axis=1), np.sum((positions - p2) ** 2, axis=1)]
    desired = [w1, w2]
    tol = 4.0 * EPS * n * float(np.sum(weights))  # the module's documented round-off guard
    members: list[list[int]] = [[], []]
    accumulated = [0.0, 0.0]
    for j in range(n):
        k = 0 if sq[0][j] <= sq[1][j] else 1
        members[k].append(j)
        accumulated[k] += float(weights[j])
        if accumulated[k] > desired[k] + tol:
            farthest = max(members[k], key=lambda i: (sq[k][i], -i))
            members[k].remove(farthest)
            members[1 - k].append(farthest)
            accumulated[k] -= float(weights[farthest])
            accumulated[1 - k] += float(weights[farthest])
    mask = np.zeros(n, dtype=np.bool_)
    mask[members[0]] = True
    return mask


# --------------------------------------------------------------------------------------------
# Strategies: N 0..300, duplicates, zero and very unequal weights, arbitrary distinct axes.

coordinates = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)
weight_values = st.one_of(
    st.just(0.0),
    st.floats(1e-9, 1e-6),
    st.floats(1e-3, 1.0),
    st.floats(1.0, 1e6),
)


@st.composite
def particle_sets(
    draw: st.DrawFn, max_n: int = 300, weights: st.SearchStrategy[float] = weight_values
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    n = draw(st.integers(0, max_n))
    n_distinct = draw(st.integers(1, max(n, 1)))
    pool = draw(hnp.arrays(np.float64, (n_distinct, 2), elements=coordinates))
    picks = draw(hnp.arrays(np.int64, (n,), elements=st.integers(0, n_distinct - 1)))
    masses = draw(hnp.arrays(np.float64, (n,), elements=weights))
    return pool[picks], masses


@st.composite
def axes(draw: st.DrawFn) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    start = np.array([draw(coordinates), draw(coordinates)])
    end = np.array([draw(coordinates), draw(coordinates)])
    assume(not np.array_equal(start, end))
    return start, end


# --------------------------------------------------------------------------------------------
# divide (Algorithm 2)


def test_divide_reproduces_the_papers_worked_example() -> None:
    # Section III-D: three particles of weight 1/3, all nearer p1, w1 = w2 = 0.5. part1 is the
    # farthest from p1, part3 farther than part2. part2 joins B1 (0.66 > 0.5) -> part1 leaves;
    # part3 joins B1 (0.66 > 0.5) -> part3, now the farthest, leaves. B1 = {part2}.
    p1, p2 = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    positions = np.array([[3.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    weights = np.full(3, 1.0 / 3.0)
    b1 = divide(positions, weights, 0.5, 0.5, p1, p2)
    np.testing.assert_array_equal(b1, [False, True, False])
    # "From the other robot point of view": opposite inputs give the complement.
    b1_other = divide(positions, weights, 0.5, 0.5, p2, p1)
    np.testing.assert_array_equal(b1_other, [True, False, True])


def test_divide_is_scale_free_in_the_weights() -> None:
    positions = np.array([[3.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    b1 = divide(positions, np.ones(3), 1.5, 1.5, [0.0, 0.0], [10.0, 0.0])
    np.testing.assert_array_equal(b1, [False, True, False])


def test_divide_moves_exactly_one_particle_per_assignment() -> None:
    # Desired weights far below one particle: each assignment to B1 evicts once to B2, which is
    # then over its own desired weight but is not rebalanced (nothing is assigned to it).
    positions = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    b1 = divide(positions, np.full(3, 1.0 / 3.0), 0.1, 0.1, [0.0, 0.0], [10.0, 0.0])
    np.testing.assert_array_equal(b1, [False, False, False])


def test_divide_breaks_ties_towards_b1_and_the_lower_index() -> None:
    # Particle 0 is equidistant from p1 and p2 -> B1. Particles 1 and 2 coincide; when B1
    # overflows, the farthest are 1 and 2 (tie) -> the lower index, 1, leaves.
    p1, p2 = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    positions = np.array([[2.0, 1.0], [-1.0, 3.0], [-1.0, 3.0]])
    b1 = divide(positions, np.ones(3), 2.0, 1.0, p1, p2)
    np.testing.assert_array_equal(b1, [True, False, True])


def test_divide_round_off_guard_gives_the_exact_arithmetic_answer() -> None:
    # 1000 particles of weight 1/1000, all nearer p1, w1 = 0.25: exactly 250 fit in B1, whatever
    # the round-off of the running sum.
    rng = np.random.default_rng(3)
    positions = np.column_stack([rng.uniform(-1, 1, 1000), rng.uniform(-1, 1, 1000)])
    b1 = divide(positions, np.full(1000, 1e-3), 0.25, 0.75, [0.0, 0.0], [50.0, 0.0])
    assert int(b1.sum()) == 250


def test_divide_of_no_particles_is_empty() -> None:
    b1 = divide(np.zeros((0, 2)), np.zeros(0), 0.5, 0.5, [0.0, 0.0], [1.0, 0.0])
    assert b1.shape == (0,)
    assert b1.dtype == np.bool_


@settings(max_examples=200, deadline=None)
@given(particle_sets(max_n=120), axes(), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_divide_matches_the_naive_reference(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    share_1: float,
    share_2: float,
) -> None:
    positions, weights = particles
    total = float(np.sum(weights))
    w1, w2 = share_1 * total, share_2 * total
    np.testing.assert_array_equal(
        divide(positions, weights, w1, w2, *axis),
        divide_reference(positions, weights, w1, w2, *axis),
    )


# --------------------------------------------------------------------------------------------
# allocate, variant "paper" (Algorithm 1)


def test_paper_single_robot_owns_everything() -> None:
    positions = two_rooms_particles(0, 50)
    weights = np.zeros(50)  # even zero-weight particles
    np.testing.assert_array_equal(allocate(positions, weights, 1, 0, P_INI, P_END), np.arange(50))


def test_paper_equal_weights_on_two_rooms() -> None:
    positions = two_rooms_particles(0)
    weights = np.full(1000, 1e-3)
    for m in (2, 4, 5, 8):  # m divides N: every robot gets N/m, a partition (for this seed)
        sizes = [len(allocate(positions, weights, m, k, P_INI, P_END)) for k in range(m)]
        assert sizes == [1000 // m] * m
        assert allocation_overlap(positions, weights, m, P_INI, P_END, "paper") == (0, 0)
    # m = 3, 7: sizes 333/333/334 and 142/143x6 (a partition for this seed). m = 6: 166/167x5,
    # 1001 claims in all: one particle is claimed twice.
    sizes_6 = [len(allocate(positions, weights, 6, k, P_INI, P_END)) for k in range(6)]
    assert sizes_6 == [166, 167, 167, 167, 167, 167]
    assert allocation_overlap(positions, weights, 6, P_INI, P_END, "paper") == (1, 0)


def test_paper_variant_can_leave_a_particle_unassigned() -> None:
    # Equal weights, no ties, m = 3, two particles (0 at (0.5, 0.25), 1 at (-0.5, 4.25)):
    # robot 0's B_aux (desired 2/3) evicts particle 1 -> empty. Robot 1's B_aux (desired 4/3) is
    # {0}, and its second split (desired 1/2 each) evicts 0 to the left. Robot 2 keeps only 1.
    positions = np.array([[0.5, 0.25], [-0.5, 4.25]])
    weights = np.ones(2)
    allocations = [allocate(positions, weights, 3, k, [-5.0, 0.0], [5.0, 0.0]) for k in range(3)]
    assert [a.tolist() for a in allocations] == [[], [], [1]]
    assert allocation_overlap(positions, weights, 3, [-5.0, 0.0], [5.0, 0.0]) == (0, 1)
    np.testing.assert_array_equal(allocate_all(positions, weights, 3, [-5, 0], [5, 0]), [-1, 2])


def test_paper_variant_can_assign_a_particle_twice() -> None:
    positions = np.array([[-0.5, -2.75], [0.5, 4.25]])
    weights = np.ones(2)
    allocations = [allocate(positions, weights, 3, k, [-5.0, 0.0], [5.0, 0.0]) for k in range(3)]
    assert [a.tolist() for a in allocations] == [[1], [1], []]
    assert allocation_overlap(positions, weights, 3, [-5.0, 0.0], [5.0, 0.0]) == (1, 1)
    # Overlap: the owner is the lowest claiming robot.
    np.testing.assert_array_equal(allocate_all(positions, weights, 3, [-5, 0], [5, 0]), [-1, 0])


@settings(max_examples=100, deadline=None)
@given(particle_sets(max_n=200), axes(), st.integers(1, 8))
def test_paper_overlap_counts_agree_with_the_robots_allocations(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    n_robots: int,
) -> None:
    positions, weights = particles
    n = len(weights)
    claims = np.zeros(n, dtype=np.int64)
    lowest = np.full(n, -1, dtype=np.int64)
    for k in range(n_robots):
        own = allocate(positions, weights, n_robots, k, *axis, variant="paper")
        assert np.all(np.diff(own) > 0)  # sorted, no repeats
        claims[own] += 1
        lowest[own[lowest[own] < 0]] = k
    overlap, unassigned = allocation_overlap(positions, weights, n_robots, *axis, "paper")
    assert overlap == int(np.sum(claims > 1))
    assert unassigned == int(np.sum(claims == 0))
    np.testing.assert_array_equal(allocate_all(positions, weights, n_robots, *axis), lowest)


@settings(max_examples=100, deadline=None)
@given(particle_sets(weights=st.floats(0.1, 10.0)), axes())
def test_paper_two_robots_partition_when_nothing_is_equidistant(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
) -> None:
    positions, weights = particles
    start, end = axis
    assume(
        not np.any(
            np.sum((positions - start) ** 2, axis=1) == np.sum((positions - end) ** 2, axis=1)
        )
    )
    assert allocation_overlap(positions, weights, 2, start, end, "paper") == (0, 0)


def test_paper_overlap_on_two_rooms_is_recorded() -> None:
    """Prints the figures quoted in the module docstring's first bullets (seed 0..9 only)."""
    for m in (3, 4, 6, 8):
        figures = [
            allocation_overlap(two_rooms_particles(s), np.full(1000, 1e-3), m, P_INI, P_END)
            for s in range(10)
        ]
        print(f"paper, equal weights, m={m}: (overlap, unassigned) per seed {figures}")
        assert all(o >= 0 and u >= 0 for o, u in figures)


# --------------------------------------------------------------------------------------------
# allocate, variant "consistent"


@pytest.mark.parametrize("n_robots", range(1, 9))
@pytest.mark.parametrize("n", [0, 1, 7, 1000, 1001])
def test_consistent_equal_weights_give_n_over_m_particles(n: int, n_robots: int) -> None:
    positions = two_rooms_particles(1, n)
    weights = np.full(n, 1.0 / max(n, 1))
    sizes = [
        len(allocate(positions, weights, n_robots, k, P_INI, P_END, "consistent"))
        for k in range(n_robots)
    ]
    assert sum(sizes) == n
    assert all(abs(size - n / n_robots) < 1.0 for size in sizes)


def test_consistent_of_no_particles_is_empty() -> None:
    empty = allocate(np.zeros((0, 2)), np.zeros(0), 3, 1, P_INI, P_END, "consistent")
    assert empty.shape == (0,)
    assert empty.dtype == np.int64
    assert allocation_overlap(np.zeros((0, 2)), np.zeros(0), 3, P_INI, P_END, "consistent") == (
        0,
        0,
    )


@settings(max_examples=300, deadline=None)
@given(particle_sets(), axes(), st.integers(1, 8))
def test_consistent_is_a_balanced_partition_whoever_computes_it(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    n_robots: int,
) -> None:
    positions, weights = particles
    n = len(weights)
    owners = consistent_owners(positions, weights, n_robots, *axis)
    # Each robot, on its own (and on its own copy of the coordination variables), gets exactly
    # its block of the shared owners array: disjoint and complete.
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n_robots):
        own = allocate(positions.copy(), weights.copy(), n_robots, k, *axis, variant="consistent")
        np.testing.assert_array_equal(own, np.flatnonzero(owners == k))
        counts[own] += 1
    np.testing.assert_array_equal(counts, np.ones(n, dtype=np.int64))
    assert allocation_overlap(positions, weights, n_robots, *axis, "consistent") == (0, 0)
    np.testing.assert_array_equal(
        allocate_all(positions, weights, n_robots, *axis, "consistent"), owners
    )
    # Balanced: each robot's weight is within the largest particle weight of total / m.
    total = float(np.sum(weights))
    robot_weights = np.bincount(owners, weights=weights, minlength=n_robots)
    if total > 0.0:
        slack = float(np.max(weights)) + 1e-9 * total
        assert np.all(np.abs(robot_weights - total / n_robots) <= slack)
    else:  # all weights zero: the counts are balanced instead
        sizes = np.bincount(owners, minlength=n_robots)
        assert np.all(np.abs(sizes - n / n_robots) < 1.0)
    # Contiguous slabs: owners never decrease along the axis order. The projection is computed
    # term by term as the allocation does (a matmul may round differently in the last bit, and
    # then two particles a few 1e-15 m apart could swap places in the order).
    direction = axis[1] - axis[0]
    offsets = positions - axis[0]
    along = offsets[:, 0] * direction[0] + offsets[:, 1] * direction[1]
    across = offsets[:, 1] * direction[0] - offsets[:, 0] * direction[1]
    order = np.lexsort((np.arange(n), across, along))
    assert np.all(np.diff(owners[order]) >= 0)


@settings(max_examples=100, deadline=None)
@given(particle_sets(), axes(), st.integers(1, 8))
def test_consistent_is_scale_free_in_the_weights(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    n_robots: int,
) -> None:
    positions, weights = particles
    np.testing.assert_array_equal(
        consistent_owners(positions, weights * 4.0, n_robots, *axis),
        consistent_owners(positions, weights, n_robots, *axis),
    )


def test_consistent_follows_a_diagonal_axis_not_the_world_axes() -> None:
    # Axis (2, -1) -> (5, 3): unit direction (0.6, 0.8). Nine particles at distances 1..9 along
    # it (shuffled), with large perpendicular offsets, so sorting by x or by y alone would differ.
    start, end = np.array([2.0, -1.0]), np.array([5.0, 3.0])
    unit, normal = np.array([0.6, 0.8]), np.array([-0.8, 0.6])
    along = np.array([7.0, 2.0, 9.0, 1.0, 5.0, 3.0, 8.0, 4.0, 6.0])
    across = np.array([-9.0, 8.0, -7.0, 6.0, 0.0, -6.0, 7.0, -8.0, 9.0])
    positions = start + along[:, None] * unit + across[:, None] * normal
    owners = consistent_owners(positions, np.ones(9), 3, start, end)
    np.testing.assert_array_equal(owners, (along.astype(np.int64) - 1) // 3)
    assert not np.array_equal(np.argsort(positions[:, 0]), np.argsort(along))
    assert not np.array_equal(np.argsort(positions[:, 1]), np.argsort(along))
    # Reversing the axis reverses the robots.
    np.testing.assert_array_equal(
        consistent_owners(positions, np.ones(9), 3, end, start), 2 - owners
    )


def test_consistent_unequal_weights_on_a_line() -> None:
    # Weights 3, 1, 1, 1 along the axis, m = 2: total 6, cut at 3: the heavy particle alone.
    positions = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    owners = consistent_owners(positions, [3.0, 1.0, 1.0, 1.0], 2, [-1.0, 0.0], [4.0, 0.0])
    np.testing.assert_array_equal(owners, [0, 1, 1, 1])


# --------------------------------------------------------------------------------------------
# Fixed-area allocation


def raster_centres(
    x_range: tuple[float, float], y_range: tuple[float, float], cell: float
) -> npt.NDArray[np.float64]:
    xs = np.arange(x_range[0] + cell / 2, x_range[1], cell)
    ys = np.arange(y_range[0] + cell / 2, y_range[1], cell)
    grid_x, grid_y = np.meshgrid(xs, ys, indexing="xy")
    return np.column_stack([grid_x.ravel(), grid_y.ravel()])


def test_fixed_area_bounds_cut_the_room_into_equal_slabs() -> None:
    cells = raster_centres((-20.0, 20.0), (-4.0, 4.0), 0.5)  # 80 x 16 cells
    bounds = fixed_area_bounds(cells, 4, P_INI, P_END)
    # Distances from p_ini = (-25, 0) along +x: the room spans 5..45 m, cut at 15, 25, 35.
    np.testing.assert_allclose(bounds, [5.25, 15.0, 25.0, 35.0, 44.75])
    np.testing.assert_array_equal(
        np.bincount(fixed_area_owners(cells, bounds, P_INI, P_END)), [320] * 4
    )


def test_fixed_area_bounds_along_the_short_side_of_a_non_square_room() -> None:
    # Axis along y: the slabs are cut across the 8 m side, not the 40 m one.
    cells = raster_centres((-20.0, 20.0), (-4.0, 4.0), 0.5)
    start, end = np.array([0.0, -10.0]), np.array([0.0, 10.0])
    bounds = fixed_area_bounds(cells, 2, start, end)
    np.testing.assert_allclose(bounds, [6.25, 10.0, 13.75])
    owners = fixed_area_owners(cells, bounds, start, end)
    np.testing.assert_array_equal(owners, (cells[:, 1] > 0.0).astype(np.int64))


def test_fixed_area_on_a_diagonal_axis_balances_the_samples() -> None:
    rng = np.random.default_rng(7)
    samples = np.column_stack([rng.uniform(-20, 20, 1200), rng.uniform(-4, 4, 1200)])
    start, end = np.array([1.0, -2.0]), np.array([4.0, 2.0])
    for m in (1, 2, 3, 4, 6):
        bounds = fixed_area_bounds(samples, m, start, end)
        assert bounds.shape == (m + 1,)
        assert np.all(np.diff(bounds) >= 0.0)
        sizes = np.bincount(fixed_area_owners(samples, bounds, start, end), minlength=m)
        np.testing.assert_array_equal(sizes, [1200 // m] * m)


def test_fixed_area_owners_send_outliers_to_the_end_regions() -> None:
    bounds = np.array([0.0, 10.0, 20.0, 30.0])
    positions = np.array([[-100.0, 0.0], [5.0, 3.0], [10.0, 0.0], [29.9, 0.0], [100.0, 0.0]])
    owners = fixed_area_owners(positions, bounds, [0.0, 0.0], [1.0, 0.0])
    np.testing.assert_array_equal(owners, [0, 0, 1, 2, 2])


# --------------------------------------------------------------------------------------------
# Input validation


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"positions": np.zeros((3, 3))}, r"positions must have shape \(N, 2\)"),
        ({"positions": np.zeros(6)}, r"positions must have shape \(N, 2\)"),
        ({"positions": np.array([[0.0, np.nan]] * 3)}, "positions must be finite"),
        ({"weights": np.ones(4)}, r"weights must have shape \(3,\)"),
        ({"weights": np.array([1.0, np.nan, 1.0])}, "weights must be finite"),
        ({"weights": np.array([1.0, -0.5, 1.0])}, "weights must be >= 0"),
        ({"n_robots": 0}, "n_robots must be >= 1"),
        ({"n_robots": 2.5}, "n_robots must be an integer"),
        ({"n_robots": True}, "n_robots must be an integer"),
        ({"robot_index": 3}, r"robot_index must be in \[0, 2\]"),
        ({"robot_index": -1}, r"robot_index must be in \[0, 2\]"),
        ({"robot_index": 1.0}, r"robot_index must be an integer in \[0, 2\]"),
        ({"p_ini": [0.0, 0.0, 0.0]}, r"p_ini must be a finite \(2,\) position"),
        ({"p_end": [np.inf, 0.0]}, r"p_end must be a finite \(2,\) position"),
        ({"p_end": [-25.0, 0.0]}, "p_ini and p_end must differ"),
        ({"variant": "greedy"}, "variant must be one of"),
    ],
)
def test_allocate_rejects_bad_input_with_a_clear_message(
    kwargs: dict[str, object], message: str
) -> None:
    arguments: dict[str, object] = {
        "positions": np.zeros((3, 2)),
        "weights": np.ones(3),
        "n_robots": 3,
        "robot_index": 0,
        "p_ini": [-25.0, 0.0],
        "p_end": [25.0, 0.0],
        "variant": "paper",
    }
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        allocate(**arguments)  # type: ignore[arg-type]


def test_other_functions_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="w1 must be a finite desired weight >= 0"):
        divide(np.zeros((2, 2)), np.ones(2), -1.0, 1.0, [0, 0], [1, 0])
    with pytest.raises(ValueError, match="w2 must be a finite desired weight >= 0"):
        divide(np.zeros((2, 2)), np.ones(2), 1.0, np.nan, [0, 0], [1, 0])
    with pytest.raises(ValueError, match="n_robots must be >= 1"):
        allocate_all(np.zeros((2, 2)), np.ones(2), 0, [0, 0], [1, 0])
    with pytest.raises(ValueError, match="variant must be one of"):
        allocation_overlap(np.zeros((2, 2)), np.ones(2), 2, [0, 0], [1, 0], "fixed")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="accessible_points must hold at least one point"):
        fixed_area_bounds(np.zeros((0, 2)), 2, [0, 0], [1, 0])
    with pytest.raises(ValueError, match=r"accessible_points must have shape \(N, 2\)"):
        fixed_area_bounds(np.zeros((4, 3)), 2, [0, 0], [1, 0])
    with pytest.raises(ValueError, match="bounds must be finite and non-decreasing"):
        fixed_area_owners(np.zeros((2, 2)), [0.0, 2.0, 1.0], [0, 0], [1, 0])
    with pytest.raises(ValueError, match=r"bounds must have shape \(n_robots \+ 1,\)"):
        fixed_area_owners(np.zeros((2, 2)), [0.0], [0, 0], [1, 0])
    with pytest.raises(ValueError, match="p_ini and p_end must differ"):
        fixed_area_owners(np.zeros((2, 2)), [0.0, 1.0], [1, 0], [1, 0])


def test_consistent_slabs_with_particles_a_rounding_error_apart() -> None:
    """Hypothesis's counterexample: two zero-weight particles 6e-15 m apart on a long axis."""
    positions = np.array([[0.0, 6.09e-15], [6.09e-15, 6.09e-15]])
    weights = np.zeros(2)
    axis = (np.array([54.42, 1.0]), np.array([1.0, 12.0]))
    owners = consistent_owners(positions, weights, 2, *axis)
    direction = axis[1] - axis[0]
    offsets = positions - axis[0]
    along = offsets[:, 0] * direction[0] + offsets[:, 1] * direction[1]
    across = offsets[:, 1] * direction[0] - offsets[:, 0] * direction[1]
    order = np.lexsort((np.arange(2), across, along))
    assert np.all(np.diff(owners[order]) >= 0)
    assert sorted(owners.tolist()) == [0, 1]


# --------------------------------------------------------------------------------------------
# The authors' code (variant "authors"): divide_1to1 of motion_planner_coop.py


def divide_1to1_transcribed(
    positions: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    lw: float,
    rw: float,
    izq: npt.NDArray[np.float64],
    dcha: npt.NDArray[np.float64],
    slack: float,
) -> npt.NDArray[np.bool_]:
    """The authors' divide_1to1 transcribed line by line (lists, index(max()), pop), to check
    the heap version: the mask of the left (izq) side.

    (*) ``and left`` / ``and right``: the authors' loop has no such test, and raises
    ``ValueError`` (``max()`` of an empty list) when rounding leaves the emptied side's weight
    above its desired weight plus the slack (e.g. w^k ~ 1e-227 and a residue of the subtracted
    weights); :func:`divide_authors` stops evicting there (its ``if q is None: break``)."""
    left: list[int] = []
    right: list[int] = []
    ml_dl: list[float] = []
    mr_dr: list[float] = []
    wl = wr = 0.0
    for j in range(len(weights)):
        dl = float(np.hypot(*(positions[j] - izq)))
        dr = float(np.hypot(*(positions[j] - dcha)))
        w = float(weights[j])
        if abs(dl - min(dl, dr)) < 0.01:
            if wl < lw:
                wl += w
                left.append(j)
                ml_dl.append(dl)
            elif lw > 0 and (not left or dl < max(ml_dl)):
                wl += w
                left.append(j)
                ml_dl.append(dl)
                while wl - lw > slack and left:  # (*)
                    ind = ml_dl.index(max(ml_dl))
                    q = left.pop(ind)
                    ml_dl.pop(ind)
                    right.append(q)
                    mr_dr.append(float(np.hypot(*(positions[q] - dcha))))
                    wr += float(weights[q])
                    wl -= float(weights[q])
            else:
                wr += w
                right.append(j)
                mr_dr.append(dr)
        else:
            if wr < rw:
                wr += w
                right.append(j)
                mr_dr.append(dr)
            elif rw > 0 and (not right or dr < max(mr_dr)):
                wr += w
                right.append(j)
                mr_dr.append(dr)
                while wr - rw > slack and right:  # (*)
                    ind = mr_dr.index(max(mr_dr))
                    q = right.pop(ind)
                    mr_dr.pop(ind)
                    left.append(q)
                    ml_dl.append(float(np.hypot(*(positions[q] - izq))))
                    wl += float(weights[q])
                    wr -= float(weights[q])
            else:
                wl += w
                left.append(j)
                ml_dl.append(dl)
    mask = np.zeros(len(weights), dtype=np.bool_)
    mask[left] = True
    return mask


def test_authors_divide_keeps_up_to_the_slack_above_the_desired_weight() -> None:
    # 16 particles of 1/16 on a line, all nearer p1, arriving farthest first: each newcomer is
    # nearer p1 than every member. The printed algorithm keeps exactly w1 = 0.5 (8 particles);
    # the authors' code evicts only past 0.5 + 0.1, so B1 keeps 9 (0.5625), the 9 nearest.
    xs = np.linspace(-5.0, -20.0, 16)
    positions = np.column_stack([xs, np.zeros(16)])
    weights = np.full(16, 1.0 / 16.0)
    printed = divide(positions, weights, 0.5, 0.5, P_INI, P_END)
    authors = divide_authors(positions, weights, 0.5, 0.5, P_INI, P_END, slack=0.1)
    assert printed.sum() == 8
    assert authors.sum() == 9
    assert set(np.flatnonzero(authors)) == set(range(7, 16))  # the 9 nearest p_ini
    assert divide_authors(positions, weights, 0.5, 0.5, P_INI, P_END, slack=0.0).sum() == 8


def test_authors_divide_sends_a_far_particle_across_without_checking_the_other_side() -> None:
    # B1 is full (w1 = 0.25 reached by the first particle); the next ones are nearer p1 but
    # farther from it than B1's member, so they go to B2 although w2 = 0.
    positions = np.array([[-24.0, 0.0], [-10.0, 0.0], [-8.0, 0.0], [-6.0, 0.0]])
    weights = np.full(4, 0.25)
    mask = divide_authors(positions, weights, 0.25, 0.0, P_INI, P_END, slack=0.1)
    assert mask.tolist() == [True, False, False, False]


def test_authors_divide_gives_a_near_tie_to_p1() -> None:
    # 0.5 cm nearer p2 still counts as p1's side (the authors' 1 cm test); 2 cm does not.
    positions = np.array([[0.0025, 0.0], [0.01, 0.0]])
    mask = divide_authors(positions, np.ones(2), 5.0, 5.0, P_INI, P_END, slack=0.1)
    assert mask.tolist() == [True, False]


@settings(max_examples=150, deadline=None)
@given(particle_sets(max_n=150), axes(), st.floats(0.0, 1.0), st.floats(0.0, 0.3))
@example(  # an emptied side whose weight stays above the slack by rounding (see (*) above)
    particles=(np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([9.40184827e-07, 4.58087829e-07])),
    axis=(np.array([0.0, 0.0]), np.array([0.0, 1.0])),
    share=3.829430882993401e-221,
    slack=0.0,
)
def test_authors_divide_matches_the_transcribed_code(
    particles: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    axis: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
    share: float,
    slack: float,
) -> None:
    positions, weights = particles
    total = float(np.sum(weights))
    w1, w2 = share * total, (1.0 - share) * total
    expected = divide_1to1_transcribed(positions, weights, w1, w2, *axis, slack * total)
    got = divide_authors(positions, weights, w1, w2, *axis, slack=slack * total)
    assert got.tolist() == expected.tolist()


def test_authors_allocation_on_two_rooms_overfills_within_the_slack() -> None:
    # Equal weights (the authors' resampled cloud), m = 4: each robot's weight lies between its
    # quarter and the quarter + 0.1, the slack; the printed algorithm gives exactly a quarter.
    positions = two_rooms_particles(0)
    weights = np.full(1000, 1e-3)
    shares = [
        float(weights[allocate(positions, weights, 4, i, P_INI, P_END, "authors")].sum())
        for i in range(4)
    ]
    printed = [
        float(weights[allocate(positions, weights, 4, i, P_INI, P_END, "paper")].sum())
        for i in range(4)
    ]
    assert printed == pytest.approx([0.25] * 4)
    # measured: [0.349, 0.137, 0.178, 0.349]: the end robots split once and keep the slack,
    # the middle ones are left with less than a quarter
    assert all(0.25 - 1e-9 <= s <= 0.35 + 1e-9 for s in shares[:1] + shares[-1:])
    assert max(shares[1:3]) < 0.25
    assert sum(shares) == pytest.approx(1.0, abs=0.02)  # nearly every particle once
    assert allocate(positions, weights, 1, 0, P_INI, P_END, "authors").size == 1000
    overlap, unassigned = allocation_overlap(positions, weights, 4, P_INI, P_END, "authors")
    assert overlap + unassigned > 0  # not a partition: each robot's splits see its own sets


def test_pf_dwaa_with_the_authors_variant_plans_on_the_authors_allocation() -> None:
    import acp_env
    from acp_env.policies import make_policy

    env = acp_env.parallel_env("two_rooms")
    policy = make_policy("pf_dwaa", env, variant="authors")
    env.reset(seed=3)
    policy.reset(3)
    base = env.unwrapped
    policy._allocate(list(range(base.n_robots)))
    pf = base.belief
    for i in range(base.n_robots):
        expected = allocate(
            pf.positions, pf.weights, base.n_robots, i, P_INI, P_END, variant="authors"
        )
        assert policy._subsets[i].tolist() == expected.tolist()
    env.close()
