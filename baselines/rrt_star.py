"""Entropy-based fixed-depth RRT* (paper III-B): where one robot should read next.

Contract. :func:`plan` grows a tree from the robot position through the accessible free space of
a :class:`~acp_env.maps.FloorPlan` (2-D, holonomic robot) and returns the path to the leaf that
minimises the predicted entropy accumulated along it. Shapes and units:

- ``start_xy``: (2,) float64 [m], the robot position; always the root, even inside an obstacle
  margin (then only the start of its first edge may stay in the margin, see :func:`edges_free`);
- ``particle_positions``: (N, 2) float64 [m] and ``particle_weights``: (N,) float64 >= 0, the
  robot's (allocated) particle subset; the weights need not sum to 1 (they are normalised);
- ``sigma`` [m]: the target's standard deviation of eq. 2; ``radius`` [m]: the robot radius;
- :class:`PlanResult`: ``path`` (k+1, 2) [m] from ``start_xy`` (k <= ``horizon``), and the tree:
  ``nodes`` (n, 2) [m], ``parents`` (n,) int64 (-1 for the root, node 0), ``costs`` (n,) [nats],
  ``accumulated`` (n,) [nats], ``depths`` (n,) int64 (edges from the root).

Cost rule. The particles do not move while planning (paper III-B) and every planned pose yields
a NEGATIVE reading. The cost of node k is eq. 2 (:func:`acp_env.belief.entropy_upper_bound`) of
the weights after a negative reading at every node on the path root → k, the root excluded (the
reading at the current pose is the particle filter's business): ``costs[0]`` is the entropy of
the input weights. ``accumulated[k]`` is the sum of ``costs`` over that path without the root
(the K future poses of eq. 1), so ``accumulated[0] = 0``. The likelihood of a negative reading is
floored at 1e-6 (a detection probability above 1 − 1e-6 counts as 1 − 1e-6) so that the weights
never collapse to zero; :func:`predicted_entropy` is the exact, dense reference.

Path rule: among the nodes at the greatest depth D reached (D = ``horizon`` unless the budget ran
out), the one of least ``accumulated``; exact ties (no candidate reaches a particle) go to the
node closest to the weighted particle mean, or, without particle mass, the farthest from the
start (an exploration path); then to the lowest index. Only equal-depth paths are compared
because accumulated costs of paths of different depth are not comparable: each node adds its
entropy, about log(n_particles) + log(2πeσ²), far more than the information one reading gains,
so a shorter path would always win (the root, with nothing learnt), and for small σ that term is
negative and the longest would always win. At equal depth D, Σ H_k = D·H_0 − Σ gain_k, so the
rule maximises the information gained along the path, early gains counting more (a reading at
step k lowers the cost of every later node).

Tree growth (RRT*, one function each): :func:`sample_points` → :func:`nearest` → :func:`steer` →
:func:`edges_free` → :func:`near` → :func:`choose_parent` → :func:`rewire`. Choose-parent and
rewire compare the accumulated SHANNON entropy of the weights (eq. 2 without its constant
log(2πeσ²) per node: the same ranking at equal depth, but never negative and independent of σ,
so the comparison of paths of different depth that RRT* needs does not flip with σ). No node is
deeper than ``horizon``; nodes at that depth are not expanded, and a rewire that would push any
node of the moved subtree beyond it is skipped. Costs depend on the whole path, so RRT*'s rewire
condition (the rewired node gets cheaper) says nothing about its descendants: their costs can go
either way, and are recomputed.

Deviation from the authors' code: a rewire recomputes the weights, costs, accumulated costs and
depths of the whole subtree it moves (level by level, vectorised); the authors' code left the
descendants' costs as they were.

Representation. Per node, only log-weight increments are stored, never particle positions: a row
of the cumulative negative-reading log-likelihood over the particles the tree can touch (those
with positive weight within ``horizon · near_radius + max_range`` of the start; the others are
constants of the normalisation), the node's own increment (the particles within ``max_range`` of
it, culled with a uniform grid, and their log-likelihood), the log of the unnormalised weight
mass ``s`` and the mean log-weight ``b``, so that the Shannon entropy is ``s − b``. A child's
entropy needs only the parent's row at the child's own particles: O(particles in range).

Complexity per iteration, n nodes: O(n) vectorised for nearest and near, O(n_near · n_range) for
choose-parent and the rewire screening, O(subtree size · n_range) per rewire, and one row copy
(n_reach floats) per new node; memory O(n · n_reach) floats. Same ``rng`` state → same tree, bit
for bit; samples are drawn in blocks of 64, so ``n_iterations = k`` builds exactly the tree of the
first k iterations of a longer run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import entropy_upper_bound
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = [
    "PlanResult",
    "RRTStarConfig",
    "choose_parent",
    "edges_free",
    "near",
    "nearest",
    "plan",
    "predicted_entropy",
    "rewire",
    "sample_points",
    "steer",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_MIN_NEGATIVE_LIKELIHOOD = 1e-6  # floor of P(z = False | x) / P(z = False | out of range)
_LOG_FLOOR = math.log(_MIN_NEGATIVE_LIKELIHOOD)
_SAMPLE_BLOCK = 64  # samples drawn per RNG call
_REL_TOL = 1e-12  # relative margin of "strictly cheaper" (rewire) and of ties (path choice)


@dataclass(frozen=True)
class RRTStarConfig:
    """Planner settings (frozen; make variants with ``dataclasses.replace``)."""

    horizon: int = 20
    """K, the paper's maximum path size [edges]: no node is deeper than K."""
    step: float = 1.0
    """Steering step [m]: about the distance a robot covers in a replanning period."""
    n_iterations: int = 300
    """Samples drawn; the tree has at most ``n_iterations + 1`` nodes."""
    near_radius: float | None = None
    """Radius of choose-parent and rewire [m], >= ``step``; None: ``1.5 * step``."""
    particle_bias: float = 0.2
    """Fraction of the samples drawn near particles (picked by weight) instead of uniformly."""
    particle_jitter: float = 0.5
    """Standard deviation [m] of the Gaussian offset of a particle-biased sample."""
    edge_check_spacing: float = 0.1
    """Spacing [m] of the clearance samples along an edge, capped at half a raster cell."""

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int | np.integer):
            raise ValueError(f"RRTStarConfig.horizon must be an int, got {self.horizon!r}")
        if self.horizon < 1:
            raise ValueError(
                f"RRTStarConfig.horizon must be >= 1 (the maximum path size K, in edges), "
                f"got {self.horizon}"
            )
        if not self.n_iterations >= 1:
            raise ValueError(f"RRTStarConfig.n_iterations must be >= 1, got {self.n_iterations}")
        if not (math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"RRTStarConfig.step must be a finite float > 0 [m], got {self.step}")
        if self.near_radius is not None and not (
            math.isfinite(self.near_radius) and self.near_radius >= self.step
        ):
            raise ValueError(
                f"RRTStarConfig.near_radius must be finite and >= step ({self.step} m), "
                f"got {self.near_radius}"
            )
        if not 0.0 <= self.particle_bias <= 1.0:
            raise ValueError(
                f"RRTStarConfig.particle_bias must be in [0, 1], got {self.particle_bias}"
            )
        if not (math.isfinite(self.particle_jitter) and self.particle_jitter >= 0):
            raise ValueError(
                f"RRTStarConfig.particle_jitter must be finite and >= 0 [m], "
                f"got {self.particle_jitter}"
            )
        if not (math.isfinite(self.edge_check_spacing) and self.edge_check_spacing > 0):
            raise ValueError(
                f"RRTStarConfig.edge_check_spacing must be finite and > 0 [m], "
                f"got {self.edge_check_spacing}"
            )

    @property
    def radius_near(self) -> float:
        """The choose-parent and rewire radius [m]."""
        return 1.5 * self.step if self.near_radius is None else float(self.near_radius)


class PlanResult(NamedTuple):
    """The planned path and the tree it came from (node 0 is the root, at the start)."""

    path: FloatArray  # (k+1, 2) [m], path[0] = start, k <= horizon
    path_indices: IntArray  # (k+1,) node indices of the path, 0 first
    nodes: FloatArray  # (n, 2) [m]
    parents: IntArray  # (n,) parent node index, -1 for the root
    costs: FloatArray  # (n,) eq. 2 entropy after negative readings along the path [nats]
    accumulated: FloatArray  # (n,) sum of costs over the path without the root [nats]
    depths: IntArray  # (n,) edges from the root
    n_rewires: int  # rewires performed while growing the tree


# ---------------------------------------------------------------------------- RRT* steps


def sample_points(
    floorplan: FloorPlan,
    n: int,
    rng: np.random.Generator,
    particle_positions: FloatArray,
    particle_probabilities: FloatArray,
    bias: float,
    jitter: float,
) -> FloatArray:
    """(n, 2) [m] samples: uniform in the accessible region, a fraction ``bias`` near particles.

    A biased sample is a particle picked with ``particle_probabilities`` (M,) (summing to 1)
    plus N(0, ``jitter``²) per axis; it may land in a wall: it only gives a direction to steer.
    """
    u = rng.random(n)
    points = floorplan.sample_free(n, rng, accessible_only=True)
    if len(particle_positions) and bias > 0:
        picks = rng.choice(len(particle_positions), size=n, p=particle_probabilities)
        offsets = rng.normal(0.0, jitter, size=(n, 2))
        biased = u < bias
        points[biased] = particle_positions[picks[biased]] + offsets[biased]
    return points


def nearest(nodes: FloatArray, point: FloatArray, expandable: BoolArray) -> int:
    """Index of the node of ``nodes`` (n, 2) nearest to ``point`` (2,) among ``expandable`` (n,).

    Ties go to the lowest index; -1 when no node is expandable.
    """
    dx = nodes[:, 0] - point[0]
    dy = nodes[:, 1] - point[1]
    d2 = dx * dx + dy * dy
    d2[~expandable] = np.inf
    best = int(np.argmin(d2))
    return best if math.isfinite(d2[best]) else -1


def steer(from_xy: FloatArray, to_xy: FloatArray, step: float) -> FloatArray:
    """(2,) the point ``step`` [m] from ``from_xy`` towards ``to_xy``, or ``to_xy`` if closer."""
    dx, dy = float(to_xy[0] - from_xy[0]), float(to_xy[1] - from_xy[1])
    dist = math.hypot(dx, dy)
    if dist <= step:
        return np.array([float(to_xy[0]), float(to_xy[1])])
    scale = step / dist
    return np.array([from_xy[0] + dx * scale, from_xy[1] + dy * scale])


def edges_free(
    floorplan: FloorPlan,
    starts: FloatArray,
    ends: FloatArray,
    radius: float,
    spacing: float,
    start_clearances: FloatArray,
) -> BoolArray:
    """(k,) True where the straight edge starts[i] → ends[i] keeps ``radius`` [m] of clearance.

    ``starts``, ``ends``: (k, 2) [m]; the clearance raster is sampled every <= ``spacing`` [m],
    both ends included. Escape rule for a start inside the margin (``start_clearances`` (k,)
    below ``radius``, only ever the root): samples closer than ``radius`` to the start need only
    the start's clearance, so a robot pushed into the margin can leave it but not go deeper.
    """
    delta = ends - starts
    lengths = np.hypot(delta[:, 0], delta[:, 1])
    n_samples = math.ceil(float(lengths.max(initial=0.0)) / spacing) + 1
    fractions = np.linspace(0.0, 1.0, max(n_samples, 2))
    points = starts[:, None, :] + fractions[None, :, None] * delta[:, None, :]
    clear = floorplan.clearance_at(points.reshape(-1, 2)).reshape(len(starts), -1)
    need = np.full(clear.shape, radius)
    low = start_clearances < radius
    if np.any(low):
        close = fractions[None, :] * lengths[:, None] < radius
        relax = low[:, None] & close
        need[relax] = np.broadcast_to(start_clearances[:, None], need.shape)[relax]
    return np.asarray(np.all(clear >= need, axis=1))


def near(nodes: FloatArray, point: FloatArray, radius: float) -> IntArray:
    """Sorted indices of the ``nodes`` (n, 2) within ``radius`` [m] of ``point`` (2,)."""
    dx = nodes[:, 0] - point[0]
    dy = nodes[:, 1] - point[1]
    return np.flatnonzero(dx * dx + dy * dy <= radius * radius).astype(np.int64)


# ---------------------------------------------------------------------------- entropy


def _child_stats(
    log_w: FloatArray,
    parent_rows: FloatArray,
    parent_s: FloatArray,
    parent_b: FloatArray,
    increments: FloatArray,
    segments: IntArray,
    n_children: int,
) -> tuple[FloatArray, FloatArray]:
    """``(s, b)`` (k,) of k children from their parents' ``parent_s``, ``parent_b`` (k,).

    Flat arrays over (child, touched particle) pairs, child ``segments``: the particles' base
    log-weights ``log_w``, the parents' cumulative increments ``parent_rows`` and the child's own
    negative-reading log-likelihood ``increments`` (<= 0). With q the parent's normalised weight,
    the child's mass ratio is r = 1 + Σ q·(e^v − 1) and its mean log-weight
    b' = (b + Σ q·((e^v − 1)·ℓ + e^v·v)) / r, ℓ the parent's log-weight; s' = s + log r.
    """
    lw = log_w + parent_rows
    q = np.exp(lw - parent_s[segments])
    em1 = np.expm1(increments)
    qe = q * em1
    ratio = 1.0 + np.bincount(segments, weights=qe, minlength=n_children)
    # the likelihood floor keeps ratio >= 1e-6 >> round-off; the guard only stops a NaN
    ratio = np.maximum(ratio, _MIN_NEGATIVE_LIKELIHOOD * 1e-3)
    terms = qe * lw + (q * (em1 + 1.0)) * increments
    b = (parent_b + np.bincount(segments, weights=terms, minlength=n_children)) / ratio
    return parent_s + np.log(ratio), b


class _Belief:
    """The particles the tree can touch, sorted by cell of a uniform grid for range culling."""

    def __init__(
        self, positions: FloatArray, log_w: FloatArray, sensor: RFIDSensor, start: FloatArray
    ) -> None:
        self.sensor = sensor
        self.cell = float(sensor.max_range)  # grid cell [m]: a reading touches 3×3 cells
        if len(positions):
            self.lo = positions.min(axis=0)
            ij = ((positions - self.lo) / self.cell).astype(np.int64)
            self.n_cols = int(ij[:, 0].max()) + 1
            self.n_rows = int(ij[:, 1].max()) + 1
            keys = ij[:, 1] * self.n_cols + ij[:, 0]
            order = np.argsort(keys, kind="stable")
            self.positions = positions[order]
            self.log_w = log_w[order]
            self.starts = np.searchsorted(keys[order], np.arange(self.n_rows * self.n_cols + 1))
        else:
            self.lo, self.n_cols, self.n_rows = np.asarray(start, dtype=np.float64), 0, 0
            self.positions, self.log_w = positions, log_w
            self.starts = np.zeros(1, dtype=np.int64)
        self.empty_cols = np.zeros(0, dtype=np.int64)
        self.empty_vals = np.zeros(0, dtype=np.float64)

    def reading_at(self, xy: FloatArray) -> tuple[IntArray, FloatArray]:
        """Particles within range of ``xy`` (sorted indices) and log P(negative reading)."""
        cx = math.floor(float(xy[0] - self.lo[0]) / self.cell)
        cy = math.floor(float(xy[1] - self.lo[1]) / self.cell)
        c0, c1 = max(cx - 1, 0), min(cx + 1, self.n_cols - 1)
        r0, r1 = max(cy - 1, 0), min(cy + 1, self.n_rows - 1)
        if c0 > c1 or r0 > r1:
            return self.empty_cols, self.empty_vals
        spans = [
            np.arange(self.starts[r * self.n_cols + c0], self.starts[r * self.n_cols + c1 + 1])
            for r in range(r0, r1 + 1)
        ]
        candidates = np.concatenate(spans)
        if not len(candidates):
            return self.empty_cols, self.empty_vals
        pts = self.positions[candidates]
        idx, dist = self.sensor.in_range(xy, pts)
        if not len(idx):
            return self.empty_cols, self.empty_vals
        values, rest = self.sensor.log_likelihood_at(dist, False, xy, pts[idx])
        return candidates[idx], np.maximum(values - rest, _LOG_FLOOR)


class _Tree:
    """Preallocated tree state; the maths lives in the functions around it."""

    def __init__(self, capacity: int, start: FloatArray, belief: _Belief, b0: float) -> None:
        self.belief = belief
        self.nodes = np.zeros((capacity, 2))
        self.parents = np.full(capacity, -1, dtype=np.int64)
        self.depths = np.zeros(capacity, dtype=np.int64)
        self.keys = np.zeros(capacity)  # accumulated Shannon entropy (growth criterion) [nats]
        self.s = np.zeros(capacity)  # log of the unnormalised weight mass
        self.b = np.zeros(capacity)  # mean unnormalised log-weight; Shannon entropy = s − b
        self.clearance = np.zeros(capacity)  # [m]
        self.rows = np.zeros((capacity, len(belief.log_w)))  # cumulative increments
        self.children: list[list[int]] = [[] for _ in range(capacity)]
        self.own_cols: list[IntArray] = [belief.empty_cols] * capacity
        self.own_vals: list[FloatArray] = [belief.empty_vals] * capacity
        self.nodes[0] = start
        self.b[0] = b0
        self.n = 1

    def add(
        self, xy: FloatArray, parent: int, cols: IntArray, vals: FloatArray, s: float, b: float,
        clearance: float,
    ) -> int:
        k = self.n
        self.nodes[k] = xy
        self.parents[k] = parent
        self.depths[k] = self.depths[parent] + 1
        self.s[k], self.b[k] = s, b
        self.keys[k] = self.keys[parent] + (s - b)
        self.clearance[k] = clearance
        self.rows[k] = self.rows[parent]
        self.rows[k, cols] += vals
        self.own_cols[k], self.own_vals[k] = cols, vals
        self.children[parent].append(k)
        self.n += 1
        return k

    def ancestors(self, k: int) -> list[int]:
        out = []
        while k >= 0:
            out.append(k)
            k = int(self.parents[k])
        return out

    def subtree_levels(self, top: int) -> list[list[int]]:
        levels = [[top]]
        while True:
            nxt = [c for p in levels[-1] for c in self.children[p]]
            if not nxt:
                return levels
            levels.append(nxt)

    def flat_own(self, ks: IntArray) -> tuple[IntArray, FloatArray, IntArray]:
        """Own increments of nodes ``ks`` flattened: columns, values, segment (position in ks)."""
        cols = [self.own_cols[k] for k in ks]
        lengths = np.fromiter((len(c) for c in cols), dtype=np.int64, count=len(ks))
        if not lengths.sum():
            return self.belief.empty_cols, self.belief.empty_vals, self.belief.empty_cols
        vals = [self.own_vals[k] for k in ks]
        segments = np.repeat(np.arange(len(ks), dtype=np.int64), lengths)
        return np.concatenate(cols), np.concatenate(vals), segments

    def recompute_levels(self, levels: list[list[int]]) -> None:
        """Depths, rows, entropies and keys of ``levels`` (top first) from their parents."""
        log_w = self.belief.log_w
        for level in levels:
            ks = np.asarray(level, dtype=np.int64)
            ps = self.parents[ks]
            cols, vals, seg = self.flat_own(ks)
            s, b = _child_stats(
                log_w[cols], self.rows[ps[seg], cols], self.s[ps], self.b[ps], vals, seg, len(ks)
            )
            self.rows[ks] = self.rows[ps]
            self.rows[ks[seg], cols] += vals
            self.depths[ks] = self.depths[ps] + 1
            self.s[ks], self.b[ks] = s, b
            self.keys[ks] = self.keys[ps] + (s - b)


def choose_parent(
    tree: _Tree,
    candidates: IntArray,
    xy: FloatArray,
    cols: IntArray,
    vals: FloatArray,
    floorplan: FloorPlan,
    radius: float,
    spacing: float,
    horizon: int,
) -> tuple[int, float, float]:
    """``(parent, s, b)``: the expandable candidate with a free edge to ``xy`` that gives the
    least accumulated Shannon entropy (ties: lowest index), -1 if none, and the child's stats.
    """
    cand = candidates[tree.depths[candidates] < horizon]
    if len(cand):
        starts = tree.nodes[cand]
        free = edges_free(floorplan, starts, np.broadcast_to(xy, starts.shape), radius, spacing,
                          tree.clearance[cand])
        cand = cand[free]
    if not len(cand):
        return -1, 0.0, 0.0
    k, m = len(cand), len(cols)
    seg = np.repeat(np.arange(k, dtype=np.int64), m)
    flat_cols = np.tile(cols, k)
    s, b = _child_stats(
        tree.belief.log_w[flat_cols], tree.rows[cand[seg], flat_cols], tree.s[cand],
        tree.b[cand], np.tile(vals, k), seg, k,
    )
    j = int(np.argmin(tree.keys[cand] + (s - b)))
    return int(cand[j]), float(s[j]), float(b[j])


def rewire(
    tree: _Tree, new: int, candidates: IntArray, floorplan: FloorPlan, radius: float,
    spacing: float, horizon: int,
) -> int:
    """Reparent each candidate under ``new`` if that makes it strictly cheaper, its edge is free
    and no node of its subtree ends deeper than ``horizon``; the moved subtrees are recomputed.
    Returns the number of rewires.
    """
    depth_new = int(tree.depths[new])
    if depth_new >= horizon:
        return 0
    cand = candidates[~np.isin(candidates, tree.ancestors(new))]
    if not len(cand):
        return 0
    cols, vals, seg = tree.flat_own(cand)
    k = len(cand)
    s, b = _child_stats(
        tree.belief.log_w[cols], tree.rows[new, cols], np.full(k, tree.s[new]),
        np.full(k, tree.b[new]), vals, seg, k,
    )
    new_keys = tree.keys[new] + (s - b)
    better = new_keys < tree.keys[cand] - _REL_TOL * (1.0 + np.abs(tree.keys[cand]))
    if not np.any(better):
        return 0
    cand, new_keys = cand[better], new_keys[better]
    ends = tree.nodes[cand]
    free = edges_free(floorplan, np.broadcast_to(tree.nodes[new], ends.shape), ends, radius,
                      spacing, np.full(len(cand), tree.clearance[new]))
    n_rewires = 0
    for q, key in zip(cand[free].tolist(), new_keys[free].tolist(), strict=True):
        if not key < tree.keys[q] - _REL_TOL * (1.0 + abs(tree.keys[q])):
            continue  # an earlier rewire in this call already made q cheaper
        levels = tree.subtree_levels(q)
        if depth_new + len(levels) > horizon:
            continue  # the subtree's deepest node would end below the horizon
        tree.children[int(tree.parents[q])].remove(q)
        tree.parents[q] = new
        tree.children[new].append(q)
        tree.recompute_levels(levels)
        n_rewires += 1
    return n_rewires


# ---------------------------------------------------------------------------- the planner


def _check_inputs(
    start_xy: FloatArray, positions: FloatArray, weights: FloatArray, sigma: float, radius: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    start = np.asarray(start_xy, dtype=np.float64)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise ValueError(f"start_xy must be a finite (2,) position [m], got {start_xy!r}")
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"particle_positions must be (N, 2) [m], got shape {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("particle_positions must be finite (found NaN or inf)")
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (len(pos),):
        raise ValueError(f"particle_weights must be ({len(pos)},), got shape {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("particle_weights must be finite and >= 0 (found NaN, inf or < 0)")
    if not (math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma must be a finite float > 0 [m], got {sigma}")
    if not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a finite float >= 0 [m], got {radius}")
    return start, pos, w


def _select_leaf(
    nodes: FloatArray, depths: IntArray, accumulated: FloatArray, start: FloatArray,
    mean_xy: FloatArray | None,
) -> int:
    """The path rule: least accumulated cost at the greatest depth, then the tie-breaks."""
    leaves = np.flatnonzero(depths == depths.max())
    acc = accumulated[leaves]
    best = float(acc.min())
    ties = leaves[acc <= best + _REL_TOL * (1.0 + abs(best))]
    if len(ties) == 1:
        return int(ties[0])
    d = np.hypot(*(nodes[ties] - (start if mean_xy is None else mean_xy)).T)
    return int(ties[np.argmax(d) if mean_xy is None else np.argmin(d)])


def plan(
    start_xy: FloatArray,
    particle_positions: FloatArray,
    particle_weights: FloatArray,
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    sigma: float,
    radius: float,
    config: RRTStarConfig,
    rng: np.random.Generator,
) -> PlanResult:
    """Grow the entropy RRT* from ``start_xy`` and return the least-cost deepest path.

    See the module docstring for shapes, units and the cost and path rules. Zero particles or
    an all-zero weight vector give zero costs everywhere and an exploration path (the deepest
    node farthest from the start). Raises ValueError on malformed or non-finite input.
    """
    start, pos, w = _check_inputs(start_xy, particle_positions, particle_weights, sigma, radius)
    horizon, r_near = config.horizon, config.radius_near
    spacing = min(config.edge_check_spacing, 0.5 * floorplan.cell_size)

    total = float(w.sum())
    positive = w > 0
    mean_xy: FloatArray | None = None
    if total > 0:
        p_all = w[positive] / total
        b0 = float(np.dot(p_all, np.log(p_all)))
        const = math.log(2.0 * math.pi * math.e * sigma**2)  # eq. 2 term per node [nats]
        pos_all = pos[positive]
        mean_xy = p_all @ pos_all
        reach = horizon * r_near + sensor.max_range
        in_reach = np.hypot(*(pos_all - start).T) < reach
        belief = _Belief(pos_all[in_reach], np.log(p_all[in_reach]), sensor, start)
    else:
        p_all, b0, const = np.zeros(0), 0.0, 0.0
        pos_all = np.zeros((0, 2))
        belief = _Belief(pos_all, np.zeros(0), sensor, start)

    tree = _Tree(config.n_iterations + 1, start, belief, b0)
    tree.clearance[0] = float(floorplan.clearance_at(start[None])[0])
    n_rewires = 0
    samples = np.zeros((0, 2))
    for it in range(config.n_iterations):
        j = it % _SAMPLE_BLOCK
        if j == 0:
            samples = sample_points(floorplan, _SAMPLE_BLOCK, rng, pos_all, p_all,
                                    config.particle_bias, config.particle_jitter)
        n = tree.n
        i_near = nearest(tree.nodes[:n], samples[j], tree.depths[:n] < horizon)
        if i_near < 0:
            break  # cannot happen while the root (depth 0 < horizon) is in the tree
        x_new = steer(tree.nodes[i_near], samples[j], config.step)
        if math.dist(x_new, tree.nodes[i_near]) < 1e-9:
            continue  # the sample is on the nearest node
        clearance = float(floorplan.clearance_at(x_new[None])[0])
        if clearance < radius or not edges_free(
            floorplan, tree.nodes[i_near][None], x_new[None], radius, spacing,
            tree.clearance[i_near : i_near + 1],
        )[0]:
            continue
        near_ids = near(tree.nodes[:n], x_new, r_near)
        if not np.any(near_ids == i_near):  # the steered point may fall at r_near by round-off
            near_ids = np.union1d(near_ids, [i_near])
        cols, vals = belief.reading_at(x_new)
        parent, s, b = choose_parent(tree, near_ids, x_new, cols, vals, floorplan, radius,
                                     spacing, horizon)
        if parent < 0:
            continue
        new = tree.add(x_new, parent, cols, vals, s, b, clearance)
        n_rewires += rewire(tree, new, near_ids, floorplan, radius, spacing, horizon)

    n = tree.n
    nodes, depths = tree.nodes[:n].copy(), tree.depths[:n].copy()
    costs = tree.s[:n] - tree.b[:n] + const
    acc = tree.keys[:n] + depths * const  # Σ (Shannon + const) over the path without the root
    leaf = _select_leaf(nodes, depths, acc, start, mean_xy)
    path_indices = np.asarray(tree.ancestors(leaf)[::-1], dtype=np.int64)
    return PlanResult(
        path=nodes[path_indices],
        path_indices=path_indices,
        nodes=nodes,
        parents=tree.parents[:n].copy(),
        costs=costs,
        accumulated=acc,
        depths=depths,
        n_rewires=n_rewires,
    )


def predicted_entropy(
    waypoints: FloatArray,
    particle_positions: FloatArray,
    particle_weights: FloatArray,
    sensor: RFIDSensor,
    sigma: float,
) -> float:
    """Eq. 2 entropy [nats] after a negative reading at each of ``waypoints`` (k, 2) [m].

    The dense, exact reference of the planner's node cost (no likelihood floor): particles
    (N, 2) [m] do not move, ``particle_weights`` (N,) need not be normalised.
    """
    pos = np.asarray(particle_positions, dtype=np.float64)
    w = np.asarray(particle_weights, dtype=np.float64)
    if not np.any(w > 0):
        raise ValueError("predicted_entropy: particle_weights must have a positive entry")
    with np.errstate(divide="ignore"):
        log_w = np.log(w)
    for xy in np.asarray(waypoints, dtype=np.float64).reshape(-1, 2):
        idx, values, rest = sensor.log_likelihood(xy, pos, False)
        log_w[idx] += values - rest
    return entropy_upper_bound(np.exp(log_w - log_w.max()), sigma)
