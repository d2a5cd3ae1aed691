"""Particle allocation among robots: the paper's DWAA (Algorithms 1 and 2), a consistent variant
and the fixed-area allocation it is compared with.

Contract. Every function is pure: arrays in, arrays out, no RNG, no state. Shapes and units:

- ``positions``: (N, 2) float64 [m], particle positions in the world frame;
- ``weights``: (N,) float64, non-negative, need not sum to 1 (allocation is scale-free);
- ``p_ini``, ``p_end``: (2,) float64 [m], the coordination reference positions (distinct);
- ``n_robots`` (m >= 1) and ``robot_index`` (0-based, 0 <= i < m);
- an allocation of one robot is a sorted (K,) int64 array of particle indices; an allocation of
  the team is an owners array (N,) int64, ``owners[j]`` = the robot owning particle j, or -1.

Robot 0 is the "leftmost" robot, grouped towards ``p_ini``; robot m-1 towards ``p_end``.

Variants of :func:`allocate`:

- ``"paper"``: Algorithm 1 of the paper with Algorithm 2 (:func:`divide`) as printed. Each robot
  runs it on its own; the result is not guaranteed to be a partition (see
  :func:`allocation_overlap`, which measures how far from one it is).
- ``"consistent"``: the project's improvement, a weighted-quantile cut along the
  ``p_ini -> p_end`` axis that is a partition for every input (see :func:`consistent_owners`).
- ``"authors"``: Algorithm 1 as the authors coded it (``divide_points`` and ``divide_1to1`` of
  ``motion_planner_coop.py``, commit 610bc33 of jmisrbackup/monarch_active_perception), whose
  divide differs from the printed Algorithm 2: a subset may exceed its desired weight by 0.1 of
  the belief's mass before anything is evicted (see :func:`divide_authors`).

The fixed-area allocation of the paper's section V-B is :func:`fixed_area_bounds` (cut the
accessible region once into m equal-area slabs across the axis) and :func:`fixed_area_owners`.
"""

from __future__ import annotations

import heapq
from typing import Literal

import numpy as np
import numpy.typing as npt

from baselines._kernels import allocation_kernels

__all__ = [
    "Variant",
    "allocate",
    "allocate_all",
    "allocation_overlap",
    "consistent_owners",
    "divide",
    "divide_authors",
    "fixed_area_bounds",
    "fixed_area_owners",
]

Variant = Literal["paper", "consistent", "authors"]
_VARIANTS: tuple[str, ...] = ("paper", "consistent", "authors")
_PRINTED_ORDER: tuple[str, ...] = ("paper", "authors")  # each robot runs divide() on its own

AUTHORS_SLACK = 0.1
"""``divide_1to1`` evicts only while a subset's weight exceeds its desired weight by more than
0.1, in the unit of the belief's weights, which sum to 1 in the authors' particle messages."""
AUTHORS_TIE_M = 0.01
"""``divide_1to1`` puts a particle with it nearer p2 by less than 1 cm on the p1 side [m]."""

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

# Round-off guard of divide(): "w_c^k > w^k" is evaluated as w_c^k > w^k + tol with
# tol = _ROUNDOFF_ULPS * eps * N * sum(w'). A running sum of at most 3N/2 additions and
# subtractions of non-negative terms is off by at most ~(3N/2) * eps * sum(w'), so the guard makes
# the comparison give its exact-arithmetic answer (e.g. 250 particles of weight 1/1000 do fit into
# a desired weight of 0.25) while being far below any particle weight that matters.
_ROUNDOFF_ULPS = 4.0


# --------------------------------------------------------------------------------------------
# Input checks (exceptions that say what was wrong and what was expected).


def _as_points(name: str, value: npt.ArrayLike) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) [m], got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {int(np.sum(~np.isfinite(array)))} NaN/inf")
    return array


def _as_weights(value: npt.ArrayLike, n: int) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (n,):
        raise ValueError(f"weights must have shape ({n},) to match positions, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"weights must be finite, got {int(np.sum(~np.isfinite(array)))} NaN/inf")
    if np.any(array < 0.0):
        raise ValueError(f"weights must be >= 0, got minimum {float(array.min())!r}")
    return array


def _as_point(name: str, value: npt.ArrayLike) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (2,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite (2,) position [m], got {array.tolist()!r}")
    return array


def _as_axis(p_ini: npt.ArrayLike, p_end: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    start = _as_point("p_ini", p_ini)
    end = _as_point("p_end", p_end)
    if np.array_equal(start, end):
        raise ValueError(f"p_ini and p_end must differ (both are {start.tolist()})")
    return start, end


def _check_n_robots(n_robots: int) -> int:
    if isinstance(n_robots, bool) or not isinstance(n_robots, int | np.integer):
        raise ValueError(f"n_robots must be an integer >= 1, got {n_robots!r}")
    if n_robots < 1:
        raise ValueError(f"n_robots must be >= 1, got {n_robots}")
    return int(n_robots)


def _check_robot_index(robot_index: int, n_robots: int) -> int:
    if isinstance(robot_index, bool) or not isinstance(robot_index, int | np.integer):
        raise ValueError(
            f"robot_index must be an integer in [0, {n_robots - 1}], got {robot_index!r}"
        )
    if not 0 <= robot_index < n_robots:
        raise ValueError(
            f"robot_index must be in [0, {n_robots - 1}] (0-based, n_robots={n_robots}), "
            f"got {robot_index}"
        )
    return int(robot_index)


def _check_variant(variant: str) -> None:
    if variant not in _VARIANTS:
        raise ValueError(f"variant must be one of {_VARIANTS}, got {variant!r}")


def _check_desired(name: str, value: float) -> float:
    result = float(value)
    if not np.isfinite(result) or result < 0.0:
        raise ValueError(f"{name} must be a finite desired weight >= 0, got {value!r}")
    return result


# --------------------------------------------------------------------------------------------
# The paper: Algorithm 2 (divide) and Algorithm 1 (allocate, variant "paper").


def divide(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    w1: float,
    w2: float,
    p1: npt.ArrayLike,
    p2: npt.ArrayLike,
) -> BoolArray:
    """Split a particle set into two weighted subsets: the paper's Algorithm 2, as printed.

    Particles are taken in array order. Each is put into the subset B_k whose reference p_k is
    nearer (Euclidean; a tie goes to B1), and B_k's accumulated weight w_c^k is updated. If then
    w_c^k > w^k, the member of B_k farthest from p_k (a tie goes to the lower array index; it may
    be the particle just added) is moved to the other subset B_l, and both accumulated weights are
    updated. Exactly one move per assignment, even if B_l then exceeds w^l; B_l is only checked
    when a particle is next assigned to it. The comparison has a round-off guard of
    4·N·ε·Σw' (far below any particle weight), so it gives its exact-arithmetic answer.

    The farthest member is found with one max-heap per subset over precomputed ranks (lazy
    deletion), so the whole call is O(N log N) instead of the O(N²) of a scan per eviction.

    Args:
        positions: (N, 2) float64 [m], the particles of B'.
        weights: (N,) float64 >= 0, their weights (need not sum to 1).
        w1, w2: desired accumulated weights of B1 and B2 (same unit as ``weights``).
        p1, p2: (2,) float64 [m], the positions B1 and B2 are grouped around.

    Returns:
        (N,) bool mask of B1 (B2 is its complement).

    Example (paper, section III-D): three particles of weight 1/3, all nearer p1, w1 = w2 = 0.5.
    part2 joins B1 (w_c^1 = 0.66 > 0.5), so part1, the farthest from p1, moves to B2; the same
    happens with part3; B1 = {part2}, B2 = {part1, part3}.
    """
    points = _as_points("positions", positions)
    masses = _as_weights(weights, points.shape[0])
    return _divide(
        points,
        masses,
        _check_desired("w1", w1),
        _check_desired("w2", w2),
        _as_point("p1", p1),
        _as_point("p2", p2),
    )


def _farthest_first_ranks(sq_dist: FloatArray) -> IntArray:
    """(N,) rank of each particle in the order farthest-first, ties to the lower index."""
    order = np.argsort(-sq_dist, kind="stable")
    ranks = np.empty_like(order)
    ranks[order] = np.arange(order.size)
    return ranks.astype(np.int64, copy=False)


def _divide(
    points: FloatArray,
    masses: FloatArray,
    w1: float,
    w2: float,
    p1: FloatArray,
    p2: FloatArray,
) -> BoolArray:
    """:func:`divide` on validated inputs."""
    n = points.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.bool_)
    tol = _ROUNDOFF_ULPS * float(np.finfo(np.float64).eps) * n * float(np.sum(masses))
    kernels = allocation_kernels()
    if kernels is not None:  # the same loop, compiled
        keys = kernels.neg_sq_distances(points, p1, p2)
        order_1, order_2 = np.argsort(keys[0]), np.argsort(keys[1])  # made stable by the kernel
        result: BoolArray = kernels.divide(keys, order_1, order_2, masses, w1 + tol, w2 + tol)
        return result
    # Squared distances order like Euclidean distances (sqrt is monotone) and avoid a rounding.
    sq1 = np.sum((points - p1) ** 2, axis=1)
    sq2 = np.sum((points - p2) ** 2, axis=1)
    nearer_1: list[bool] = (sq1 <= sq2).tolist()
    ranks_1 = _farthest_first_ranks(sq1)
    ranks_2 = _farthest_first_ranks(sq2)
    # particle_at_rank_k[r] = the particle whose rank for subset k is r.
    particle_at_rank_1: list[int] = np.argsort(ranks_1).tolist()
    particle_at_rank_2: list[int] = np.argsort(ranks_2).tolist()
    rank_1: list[int] = ranks_1.tolist()
    rank_2: list[int] = ranks_2.tolist()
    mass: list[float] = masses.tolist()
    limit_1 = w1 + tol
    limit_2 = w2 + tol

    # in_1[j]: is particle j in B1 now (only meaningful once assigned). Heaps hold ranks
    # (min-heap on rank = farthest first); an entry is stale when its particle has left the subset.
    in_1 = [False] * n
    heap_1: list[int] = []
    heap_2: list[int] = []
    wc_1 = 0.0
    wc_2 = 0.0
    push = heapq.heappush
    pop = heapq.heappop
    for j in range(n):
        w_j = mass[j]
        if nearer_1[j]:
            in_1[j] = True
            push(heap_1, rank_1[j])
            wc_1 += w_j
            if wc_1 > limit_1:
                q = particle_at_rank_1[pop(heap_1)]
                while not in_1[q]:
                    q = particle_at_rank_1[pop(heap_1)]
                in_1[q] = False
                push(heap_2, rank_2[q])
                wc_1 -= mass[q]
                wc_2 += mass[q]
        else:
            push(heap_2, rank_2[j])
            wc_2 += w_j
            if wc_2 > limit_2:
                q = particle_at_rank_2[pop(heap_2)]
                while in_1[q]:
                    q = particle_at_rank_2[pop(heap_2)]
                in_1[q] = True
                push(heap_1, rank_1[q])
                wc_2 -= mass[q]
                wc_1 += mass[q]
    return np.array(in_1, dtype=np.bool_)


def _allocate_paper(
    points: FloatArray,
    masses: FloatArray,
    n_robots: int,
    robot_index: int,
    p_ini: FloatArray,
    p_end: FloatArray,
) -> IntArray:
    """Algorithm 1 (0-based robot index, the authors' second split) on validated inputs."""
    n = points.shape[0]
    if n_robots == 1:
        return np.arange(n, dtype=np.int64)
    m_left = robot_index
    m_right = n_robots - robot_index - 1
    total = float(np.sum(masses))
    w1 = total * (m_left + 1) / n_robots
    w2 = total * m_right / n_robots
    aux = np.flatnonzero(_divide(points, masses, w1, w2, p_ini, p_end))
    aux_masses = masses[aux]
    aux_total = float(np.sum(aux_masses))
    w_left = aux_total * m_left / (m_left + 1)
    w_self = aux_total / (m_left + 1)
    own = _divide(points[aux], aux_masses, w_self, w_left, p_end, p_ini)
    return aux[own].astype(np.int64, copy=False)


# --------------------------------------------------------------------------------------------
# The authors' code: divide_1to1 and divide_points of motion_planner_coop.py (variant "authors").


def divide_authors(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    w1: float,
    w2: float,
    p1: npt.ArrayLike,
    p2: npt.ArrayLike,
    slack: float,
) -> BoolArray:
    """Split a particle set into two weighted subsets as the authors' ``divide_1to1`` does.

    Particles are taken in array order; particle j belongs to side 1 when
    d1_j − d2_j < 1 cm (Euclidean distances to p1 and p2), else to side 2. Say it belongs to side
    k (the other is l). Then:

    1. if B_k's weight is still below w^k, it joins B_k;
    2. else, if w^k > 0 and it is nearer p_k than B_k's farthest member (or B_k is empty), it
       joins B_k and, while B_k's weight exceeds w^k by more than ``slack``, B_k's farthest
       member from p_k (the earliest to have joined among equals) moves to B_l;
    3. else it joins B_l, whatever B_l's weight.

    Unlike the printed Algorithm 2 (:func:`divide`), a subset keeps up to ``slack`` more than its
    desired weight, several members may move at once, and a move never checks the receiving
    side. The authors' weights sum to 1 and their slack is 0.1 (:data:`AUTHORS_SLACK`), so at
    m = 4 a robot's quarter (0.25) may be 0.35.

    Args:
        positions: (N, 2) float64 [m]; weights: (N,) float64 >= 0.
        w1, w2: desired weights of B1 and B2; p1, p2: (2,) float64 [m].
        slack: the excess over the desired weight tolerated before an eviction (weight units).

    Returns:
        (N,) bool mask of B1 (B2 is its complement).
    """
    points = _as_points("positions", positions)
    masses = _as_weights(weights, points.shape[0])
    tolerated = float(slack)
    if not np.isfinite(tolerated) or tolerated < 0.0:
        raise ValueError(f"slack must be a finite weight >= 0, got {slack!r}")
    return _divide_authors(
        points,
        masses,
        (_check_desired("w1", w1), _check_desired("w2", w2)),
        (_as_point("p1", p1), _as_point("p2", p2)),
        tolerated,
    )


def _divide_authors(
    points: FloatArray,
    masses: FloatArray,
    desired: tuple[float, float],
    refs: tuple[FloatArray, FloatArray],
    slack: float,
) -> BoolArray:
    """:func:`divide_authors` on validated inputs. One max-heap per side over (distance to the
    side's reference, order of joining) with lazy deletion: O(N log N)."""
    n = points.shape[0]
    dist = [np.hypot(*(points - ref).T).tolist() for ref in refs]
    first: list[bool] = ((np.asarray(dist[0]) - np.asarray(dist[1])) < AUTHORS_TIE_M).tolist()
    mass: list[float] = masses.tolist()
    side = [-1] * n  # the side each particle is in now
    joined = [0] * n  # the join counter when it entered that side (stale heap entries differ)
    heaps: tuple[list[tuple[float, int, int]], list[tuple[float, int, int]]] = ([], [])
    total = [0.0, 0.0]
    counter = 0

    def join(j: int, k: int) -> None:
        nonlocal counter
        side[j], joined[j] = k, counter
        heapq.heappush(heaps[k], (-dist[k][j], counter, j))
        total[k] += mass[j]
        counter += 1

    def farthest(k: int) -> int | None:
        """The member of side k farthest from its reference (dropping stale entries)."""
        heap = heaps[k]
        while heap:
            _, when, j = heap[0]
            if side[j] == k and joined[j] == when:
                return j
            heapq.heappop(heap)
        return None

    for j in range(n):
        k = 0 if first[j] else 1
        far = farthest(k)
        if total[k] < desired[k]:
            join(j, k)
        elif desired[k] > 0.0 and (far is None or dist[k][j] < dist[k][far]):
            join(j, k)
            while total[k] - desired[k] > slack:
                q = farthest(k)
                if q is None:
                    break
                heapq.heappop(heaps[k])
                total[k] -= mass[q]
                join(q, 1 - k)
        else:
            join(j, 1 - k)
    return np.array([s == 0 for s in side], dtype=np.bool_)


def _allocate_authors(
    points: FloatArray,
    masses: FloatArray,
    n_robots: int,
    robot_index: int,
    p_ini: FloatArray,
    p_end: FloatArray,
) -> IntArray:
    """The authors' ``divide_points`` (left_agents = i, own_agents = 1, right_agents = m-i-1),
    their slack scaled by the belief's total weight (theirs sums to 1)."""
    n = points.shape[0]
    if n_robots == 1:
        return np.arange(n, dtype=np.int64)
    m_left = robot_index
    m_right = n_robots - robot_index - 1
    total = float(np.sum(masses))
    slack = AUTHORS_SLACK * total
    refs = (p_ini, p_end)
    if m_left > 0 and m_right > 0:
        left = _divide_authors(
            points,
            masses,
            (total * (m_left + 1) / n_robots, total * m_right / n_robots),
            refs,
            slack,
        )
        aux = np.flatnonzero(left)
        aux_total = float(np.sum(masses[aux]))
        share = (aux_total * m_left / (m_left + 1), aux_total / (m_left + 1))
        own = ~_divide_authors(points[aux], masses[aux], share, refs, slack)
        return aux[own].astype(np.int64, copy=False)
    if m_left > 0:  # the rightmost robot: the right side of one split
        share = (total * m_left / (m_left + 1), total / (m_left + 1))
        return np.flatnonzero(~_divide_authors(points, masses, share, refs, slack)).astype(np.int64)
    share = (total / (m_right + 1), total * m_right / (m_right + 1))  # the leftmost robot
    return np.flatnonzero(_divide_authors(points, masses, share, refs, slack)).astype(np.int64)


# --------------------------------------------------------------------------------------------
# The consistent variant: one total order, m weighted-quantile blocks.


def _axis_order(points: FloatArray, p_ini: FloatArray, p_end: FloatArray) -> IntArray:
    """(N,) particle indices sorted by (projection on p_ini -> p_end, perpendicular, index)."""
    direction = p_end - p_ini
    offsets = points - p_ini
    along = offsets[:, 0] * direction[0] + offsets[:, 1] * direction[1]
    across = offsets[:, 1] * direction[0] - offsets[:, 0] * direction[1]
    # np.lexsort is stable and sorts by the last key first, so the index is the final tie-break.
    return np.lexsort((across, along)).astype(np.int64, copy=False)


def _consistent_owners(
    points: FloatArray, masses: FloatArray, n_robots: int, p_ini: FloatArray, p_end: FloatArray
) -> IntArray:
    """:func:`consistent_owners` on validated inputs."""
    kernels = allocation_kernels()
    if kernels is not None:  # the same arithmetic, compiled
        keys = kernels.axis_keys(points, p_ini, p_end)
        compiled: IntArray = kernels.consistent_owners(keys, np.argsort(keys[0]), masses, n_robots)
        return compiled
    n = points.shape[0]
    owners = np.empty(n, dtype=np.int64)
    if n == 0:
        return owners
    order = _axis_order(points, p_ini, p_end)
    sorted_masses = masses[order]
    after = np.cumsum(sorted_masses)
    total = float(after[-1])
    if total > 0.0:
        midpoints = (after - sorted_masses) + 0.5 * sorted_masses
    else:  # every weight is zero: balance the counts instead
        midpoints = np.arange(n, dtype=np.float64) + 0.5
        total = float(n)
    blocks = np.floor(midpoints * (n_robots / total)).astype(np.int64)
    owners[order] = np.clip(blocks, 0, n_robots - 1)
    return owners


def consistent_owners(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    n_robots: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
) -> IntArray:
    """The owner of every particle under the ``"consistent"`` allocation.

    Rule. Sort the particles into one total order: by their projection on the axis
    ``p_ini -> p_end``, then by their perpendicular coordinate, then by index (``np.lexsort``).
    Lay their weights end to end along [0, W], W = Σw, in that order, so particle j occupies
    [c_j - w_j, c_j] (c = cumulative sum). Particle j goes to robot
    ``k = clip(floor(m · (c_j - w_j/2) / W), 0, m-1)``: the block holding the *midpoint* of its
    weight interval. Robot 0 gets the block nearest ``p_ini``. If every weight is 0 the counts
    are balanced instead (each particle weighs 1).

    Why it is a partition. Each robot computes the same owners array from the same coordination
    variables (particles, m, p_ini, p_end) with the same deterministic arithmetic, and keeps
    ``owners == robot_index``. Every particle has exactly one owner in [0, m-1], so the robots'
    sets are disjoint and complete for every input (duplicates, ties, zero weights), whatever the
    round-off: round-off can move a cut by one particle, never make two robots disagree.

    Balance. The midpoint rule places cut k at the particle boundary nearest k·W/m, so each cut is
    off by at most half the weight of the particle it falls in, and each robot's weight differs
    from W/m by at most the largest particle weight (less round-off). Midpoints are non-decreasing
    along the order (also in floating point), so each robot's particles are one contiguous run of
    it: a slab across the axis. Cost O(N log N) (the sort).

    This replaces the paper's Algorithm 1, whose two ``divide`` calls per robot see different
    particle sets on different robots and so can overlap or leave particles out.

    Args:
        positions: (N, 2) float64 [m]; weights: (N,) float64 >= 0; n_robots: m >= 1;
        p_ini, p_end: (2,) float64 [m], distinct.

    Returns:
        (N,) int64 owners in [0, m-1].
    """
    points = _as_points("positions", positions)
    masses = _as_weights(weights, points.shape[0])
    m = _check_n_robots(n_robots)
    start, end = _as_axis(p_ini, p_end)
    return _consistent_owners(points, masses, m, start, end)


# --------------------------------------------------------------------------------------------
# Public allocation API.


def allocate(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    n_robots: int,
    robot_index: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
    variant: Variant = "paper",
) -> IntArray:
    """The particles one robot allocates to itself: the paper's Algorithm 1, 0-based index.

    ``variant="paper"``, with i = ``robot_index``, m = ``n_robots``, W = Σw:

    1. m_left = i, m_right = m - i - 1;
    2. B_aux = divide(B, (m_left+1)/m · W, m_right/m · W, p_ini, p_end): the particles of this
       robot and the robots on its left, grouped around p_ini;
    3. B_i = divide(B_aux, w_self, w_left, p_end, p_ini) with w_self = Σw_aux/(m_left+1) and
       w_left = m_left/(m_left+1) · Σw_aux: this robot's share grouped around p_end.

    Deviation from the printed algorithm: step 3 as printed (w¹ ← m_left/m · Σw_aux,
    w² ← 1/m · Σw_aux) sizes the two parts of B_aux as fractions of the *whole* set, which do not
    add up to Σw_aux, so neighbouring robots' subsets could not be disjoint even in principle; the
    authors' own code splits B_aux in the ratio 1 : m_left, as here. The desired weights are
    scaled by W, so weights need not sum to 1. With m = 1 the robot owns every particle. Even so
    the robots' subsets can overlap or miss a few particles (each robot's B_aux is its own);
    :func:`allocation_overlap` measures it.

    ``variant="consistent"``: the robot's block of :func:`consistent_owners`, a partition.

    ``variant="authors"``: the same two splits with the authors' divide
    (:func:`divide_authors`, slack 0.1 · W); the leftmost and rightmost robots split once, as in
    their ``divide_points``.

    Args:
        positions: (N, 2) float64 [m]; weights: (N,) float64 >= 0 (need not sum to 1);
        n_robots: m >= 1; robot_index: 0 <= i < m; p_ini, p_end: (2,) float64 [m], distinct;
        variant: ``"paper"``, ``"consistent"`` or ``"authors"``.

    Returns:
        Sorted (K,) int64 indices of the particles robot ``robot_index`` owns.

    Raises:
        ValueError: naming the bad argument and the expected shape or range.
    """
    points = _as_points("positions", positions)
    masses = _as_weights(weights, points.shape[0])
    m = _check_n_robots(n_robots)
    i = _check_robot_index(robot_index, m)
    start, end = _as_axis(p_ini, p_end)
    _check_variant(variant)
    if variant == "paper":
        return _allocate_paper(points, masses, m, i, start, end)
    if variant == "authors":
        return _allocate_authors(points, masses, m, i, start, end)
    owners = _consistent_owners(points, masses, m, start, end)
    return np.flatnonzero(owners == i).astype(np.int64, copy=False)


def _claims(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    n_robots: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
    variant: str,
) -> BoolArray:
    """(m, N) bool: claims[k, j] = robot k, running :func:`allocate` alone, takes particle j."""
    points = _as_points("positions", positions)
    masses = _as_weights(weights, points.shape[0])
    m = _check_n_robots(n_robots)
    start, end = _as_axis(p_ini, p_end)
    _check_variant(variant)
    n = points.shape[0]
    claims = np.zeros((m, n), dtype=np.bool_)
    if variant in _PRINTED_ORDER:
        one_robot = _allocate_paper if variant == "paper" else _allocate_authors
        for k in range(m):
            claims[k, one_robot(points, masses, m, k, start, end)] = True
    else:
        owners = _consistent_owners(points, masses, m, start, end)
        claims[owners, np.arange(n)] = True
    return claims


def allocate_all(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    n_robots: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
    variant: Variant = "paper",
) -> IntArray:
    """Every robot's allocation, each computed independently as by :func:`allocate`.

    Args: as :func:`allocate`, without ``robot_index``.

    Returns:
        (N,) int64 owners: ``owners[j]`` is the robot owning particle j, the lowest such robot
        index if several claim it (possible with ``"paper"`` and ``"authors"``), or -1 if none does.
    """
    claims = _claims(positions, weights, n_robots, p_ini, p_end, variant)
    owners: IntArray = np.argmax(claims, axis=0).astype(np.int64)
    owners[~np.any(claims, axis=0)] = -1
    return owners


def allocation_overlap(
    positions: npt.ArrayLike,
    weights: npt.ArrayLike,
    n_robots: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
    variant: Variant = "paper",
) -> tuple[int, int]:
    """How far the robots' independent allocations are from a partition.

    Args: as :func:`allocate_all`.

    Returns:
        ``(overlap_particles, unassigned_particles)``: the number of particles claimed by more than
        one robot, and the number claimed by none, when every robot runs :func:`allocate` on its
        own. Both are 0 for ``"consistent"``; the episode metrics ``max_overlap_particles`` and
        ``unassigned_particles`` are built from these.
    """
    counts = np.sum(_claims(positions, weights, n_robots, p_ini, p_end, variant), axis=0)
    return int(np.sum(counts > 1)), int(np.sum(counts == 0))


# --------------------------------------------------------------------------------------------
# Fixed-area allocation (paper V-B's comparison): the map cut once into m equal-area slabs.


def _projections(points: FloatArray, p_ini: FloatArray, p_end: FloatArray) -> FloatArray:
    """(N,) float64 [m]: signed distance from p_ini along the unit axis p_ini -> p_end."""
    direction = p_end - p_ini
    unit = direction / np.hypot(direction[0], direction[1])
    offsets = points - p_ini
    return np.asarray(offsets[:, 0] * unit[0] + offsets[:, 1] * unit[1], dtype=np.float64)


def fixed_area_bounds(
    accessible_points: npt.ArrayLike,
    n_robots: int,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
) -> FloatArray:
    """Cut the accessible region once into ``n_robots`` slabs of equal area across the axis.

    Args:
        accessible_points: (K, 2) float64 [m], K >= 1 samples of the accessible region, each
            standing for the same area (e.g. the centres of the accessible raster cells).
        n_robots: m >= 1.
        p_ini, p_end: (2,) float64 [m], distinct; the axis the region is cut across.

    Returns:
        (m+1,) float64 [m], non-decreasing thresholds on the projection along the unit axis
        ``p_ini -> p_end`` (distance from p_ini): the k/m quantiles of the samples' projections,
        from the smallest projection (k = 0) to the largest (k = m). Region k is
        [bounds[k], bounds[k+1]); see :func:`fixed_area_owners`.

    Quantiles use the Hazen rule (``np.quantile(..., method="hazen")``): each sample stands for
    an equal slice of the area centred on it, so a cut that leaves j of the K samples below it
    lies halfway between the j-th and (j+1)-th projections, e.g. on a cell boundary of a raster.
    """
    points = _as_points("accessible_points", accessible_points)
    if points.shape[0] == 0:
        raise ValueError("accessible_points must hold at least one point, got shape (0, 2)")
    m = _check_n_robots(n_robots)
    start, end = _as_axis(p_ini, p_end)
    levels = np.arange(m + 1, dtype=np.float64) / m
    bounds = np.quantile(_projections(points, start, end), levels, method="hazen")
    return np.maximum.accumulate(np.asarray(bounds, dtype=np.float64))


def fixed_area_owners(
    positions: npt.ArrayLike,
    bounds: npt.ArrayLike,
    p_ini: npt.ArrayLike,
    p_end: npt.ArrayLike,
) -> IntArray:
    """The fixed region each particle lies in: robot k owns region k.

    Args:
        positions: (N, 2) float64 [m].
        bounds: (m+1,) float64 [m], non-decreasing, from :func:`fixed_area_bounds`.
        p_ini, p_end: (2,) float64 [m], the same axis the bounds were made with.

    Returns:
        (N,) int64 owners in [0, m-1]: k such that bounds[k] <= projection < bounds[k+1]; a
        particle before bounds[0] goes to region 0, one at or beyond bounds[m] to region m-1.
    """
    points = _as_points("positions", positions)
    cuts = np.asarray(bounds, dtype=np.float64)
    if cuts.ndim != 1 or cuts.size < 2:
        raise ValueError(
            f"bounds must have shape (n_robots + 1,) with n_robots >= 1, got {cuts.shape}"
        )
    if not np.all(np.isfinite(cuts)) or np.any(np.diff(cuts) < 0.0):
        raise ValueError(f"bounds must be finite and non-decreasing, got {cuts.tolist()!r}")
    start, end = _as_axis(p_ini, p_end)
    inner = cuts[1:-1]
    owners = np.searchsorted(inner, _projections(points, start, end), side="right")
    return owners.astype(np.int64, copy=False)
