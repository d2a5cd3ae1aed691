"""Entropy-based fixed-depth RRT* (paper III-B): where one robot should read next.

Contract. :func:`plan` grows a tree from the robot position through the accessible free space of
a :class:`~acp_env.maps.FloorPlan` (2-D, holonomic robot) and returns the path to the leaf that
minimises the predicted entropy accumulated along it. Shapes and units:

- ``start_xy``: (2,) float64 [m], the robot position; always the root, even inside an obstacle
  margin (then only the start of its first edge may stay in the margin, see :func:`edges_free`);
- ``particle_positions``: (N, 2) float64 [m] and ``particle_weights``: (N,) float64 >= 0, the
  robot's (allocated) particle subset; the weights need not sum to 1 (they are normalised);
- ``sigma`` [m]: the target's standard deviation of eq. 2; ``radius`` [m]: the robot radius;
- :class:`PlanResult`: ``path`` (k+1, 2) [m] from ``start_xy`` (k <= ``horizon`` under the
  depth cap), and the tree: ``nodes`` (n, 2) [m], ``parents`` (n,) int64 (-1 for the root, node
  0), ``costs`` (n,) [nats], ``accumulated`` (n,) [nats], ``depths`` (n,) int64 (edges from the
  root), ``keys`` (n,) (what growth minimised, see "The authors' rules").

The rules below are this project's (:class:`RRTStarConfig` defaults); "The authors' rules" says
what ``node_cost``, ``path_rule="least_cost"`` and ``horizon_rule="min_length"`` change.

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
start (an exploration path); then to the lowest index. Only equal-depth paths are compared:
every node adds its whole entropy, about log(n_particles) + log(2πeσ²), far more than one reading
gains, so across depths the accumulated cost mostly counts nodes (the root, having learnt
nothing, would beat every path; for small σ the sign flips and the longest path would win). At
equal depth D, Σ_k H_k = D·H_0 − Σ_k (H_0 − H_k): the rule maximises the information gained along
the path, a gain made early counting once for every later node.

Tree growth (RRT*, one function each): :func:`sample_points` → :func:`nearest` → :func:`steer` →
:func:`edges_free` → :func:`near` → :func:`choose_parent` → :func:`rewire`. Choose-parent and
rewire minimise the growth cost Σ_k (H_k − H_0) over the path, i.e. ``accumulated − depth·H_0``,
minus the accumulated information gain: the same ranking as ``accumulated`` at equal depth, but
a node is not charged for existing. Growing with ``accumulated`` itself makes choose-parent pick
the parent with the fewest hops: the tree becomes a shortest-hop tree whose deepest nodes lie
K steps away in straight lines, and the chosen path runs out of the particles. Measured on
two_rooms (500 particles uniform in a 10 × 8 m subset, a start inside it, K = 20, 12 seeds), the
entropy of the chosen path's last node was 0.05 nats below the root's with 300 iterations
against 0.21 with the gain, and fell to 0.04 with 500 iterations where the gain rose to 0.22.
No node is deeper than ``horizon``; nodes at that depth are not expanded, and a rewire that would
push any node of the moved subtree beyond it is skipped (growth favours deeper, better-informed
routes, so without this check most trees would break the horizon). Growth costs can be negative,
so a rewire never reparents an ancestor of the new node (that would close a cycle). Costs depend
on the whole path, so RRT*'s rewire condition (the rewired node gets cheaper) says nothing about
its descendants: their costs can go either way, and are recomputed.

Deviation from the authors' code: a rewire recomputes the weights, costs, accumulated costs and
depths of the whole subtree it moves (level by level, vectorised); the authors' code left the
descendants' costs as they were.

The authors' rules (``motion_planner_coop.py``, commit 610bc33 of
jmisrbackup/monarch_active_perception; the "authors" profile of :mod:`baselines.policies`). The key
of node k is the :class:`NodeCost` ``C_k = 10·H_k + 0.2·d_k + 0.05·L_k`` (H_k the entropy of the
weights after the negative readings along its path, d_k [m] its distance to the nearest particle,
L_k [m] its path length): its own, not accumulated. Choose-parent and rewire minimise it; the path
runs to the node of least C, the root excluded (``path_rule="least_cost"``); ``horizon`` is no
depth cap but a minimum length (``horizon_rule="min_length"``): growth stops as soon as some node's
entropy differs from the root's by 1e-6 and the least-cost node is at least ``horizon`` edges
deep, else after ``n_iterations``. A node with no particle in range reads nothing and so keeps
its parent's weights (the authors copy them explicitly). Where their code is inconsistent this
implementation follows the rule it states: the authors evaluate a candidate parent's distance
term at the candidate rather than at the new node, keep the weights computed under the nearest
node whichever parent wins, and do not update a rewired node's descendants; here every key is
that of the node's own path, recomputed for moved subtrees. Their near radius,
``min(γ·sqrt(log n / n), η)``, is η = 0.5 m on this map for every tree size they reach; it is
``near_radius`` = 0.5 m here.

Representation. Per node, only log-weight increments are stored, never particle positions: a row
of the cumulative negative-reading log-likelihood over the particles the tree can touch (positive
weight, within ``horizon · near_radius + max_range`` of the start; the others only enter the
normalisation), the node's own reading (the particles within ``max_range`` of it, culled by
bisection along the wider axis, and their log-likelihood), the log ``s`` of the unnormalised
weight mass and the mean log-weight ``b``, so that the Shannon entropy is ``s − b``. A child's
entropy needs only its parent's ``s``, ``b`` and row at the child's own particles. That working
state, :class:`~baselines.entropy_tree.Tree` and :class:`~baselines.entropy_tree.Belief`, lives
in :mod:`baselines.entropy_tree`; :func:`plan` and :class:`PlanResult` are the API.

Complexity per iteration, n nodes: O(n) vectorised for nearest and near, O(n_near · n_range) for
choose-parent and the rewire screening (n_range: particles within range of a node),
O(subtree size · n_range) per rewire, one row copy (n_reach floats) per new node and raster
samples only for edges the distance field cannot vouch for; memory O(n · n_reach) floats. In
this numpy reference (``ACP_BACKEND=numpy``) the cost is mostly Python and NumPy call overhead,
~0.1 ms per iteration, nearly independent of N; under numba (the default) the growth loop is
compiled (:mod:`baselines._kernels.rrt`: the same tree, node for node, ~10-20x faster) and
:func:`plan` only draws the samples and assembles the result.

Determinism: the same ``rng`` state gives the same tree, bit for bit; samples are drawn in blocks
of 64, so ``n_iterations = k`` builds exactly the tree of the first k iterations of a longer run.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import ModuleType
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from acp_env.belief import entropy_upper_bound
from acp_env.maps import FloorPlan, choice_cdf
from acp_env.sensors import RFIDSensor
from baselines._kernels import rrt_kernels
from baselines.entropy_tree import (
    MIN_NEGATIVE_LIKELIHOOD,
    Belief,
    GainKeys,
    KeyRule,
    NodeCost,
    Reading,
    Tree,
)

__all__ = [
    "NodeCost",
    "PlanResult",
    "RRTStarConfig",
    "choose_parent",
    "edge_certified",
    "edges_free",
    "near",
    "nearest",
    "plan",
    "point_clearance",
    "predicted_entropy",
    "rewire",
    "sample_points",
    "steer",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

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
    """Fraction of the samples drawn near particles (picked by weight, also beyond the tree's
    reach, so that it grows towards far particles) instead of uniformly in the accessible region."""
    particle_jitter: float = 0.5
    """Standard deviation [m] of the Gaussian offset of a particle-biased sample."""
    edge_check_spacing: float = 0.1
    """Spacing [m] of the clearance samples along an edge, capped at half a raster cell."""
    node_cost: NodeCost | None = None
    """What choose-parent and rewire minimise: None, this project's growth cost (minus the
    information gained along the path, see the module docstring); a :class:`NodeCost`, the
    authors' weighted sum of the node's entropy, distance to the nearest particle and path
    length."""
    path_rule: Literal["deepest", "least_cost"] = "deepest"
    """Which node the path runs to: ``"deepest"``, the least accumulated entropy among the
    deepest nodes; ``"least_cost"`` (the authors' code), the node of least key, root excluded."""
    horizon_rule: Literal["depth_cap", "min_length"] = "depth_cap"
    """What ``horizon`` means: ``"depth_cap"``, no node deeper than K; ``"min_length"`` (the
    authors' "max path size"), no depth limit, and growth stops early once some node has gained
    information and the path the rule would return has at least K edges."""

    def __post_init__(self) -> None:
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int | np.integer):
            raise ValueError(f"RRTStarConfig.horizon must be an int, got {self.horizon!r}")
        if self.horizon < 1:
            raise ValueError(
                f"RRTStarConfig.horizon must be >= 1 (the maximum path size K, in edges), "
                f"got {self.horizon}"
            )
        if isinstance(self.n_iterations, bool) or not isinstance(
            self.n_iterations, int | np.integer
        ):
            raise ValueError(
                f"RRTStarConfig.n_iterations must be an int, got {self.n_iterations!r}"
            )
        if self.n_iterations < 1:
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
        if self.node_cost is not None and not isinstance(self.node_cost, NodeCost):
            raise ValueError(
                f"RRTStarConfig.node_cost must be None or a NodeCost, got {self.node_cost!r}"
            )
        if self.path_rule not in ("deepest", "least_cost"):
            raise ValueError(
                f"RRTStarConfig.path_rule must be 'deepest' or 'least_cost', got {self.path_rule!r}"
            )
        if self.horizon_rule not in ("depth_cap", "min_length"):
            raise ValueError(
                "RRTStarConfig.horizon_rule must be 'depth_cap' or 'min_length', "
                f"got {self.horizon_rule!r}"
            )

    @property
    def radius_near(self) -> float:
        """The choose-parent and rewire radius [m]."""
        return 1.5 * self.step if self.near_radius is None else float(self.near_radius)

    @property
    def depth_limit(self) -> int:
        """The deepest a node may be [edges]: K, or (``min_length``) the tree's capacity."""
        return self.horizon if self.horizon_rule == "depth_cap" else self.n_iterations + 1

    @property
    def key_rule(self) -> KeyRule:
        """The rule of the nodes' keys: :class:`GainKeys` or the :class:`NodeCost`."""
        return GainKeys() if self.node_cost is None else self.node_cost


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
    keys: FloatArray  # (n,) what growth minimised: the growth cost [nats] or the NodeCost


# ---------------------------------------------------------------------------- RRT* steps


def sample_points(
    floorplan: FloorPlan,
    n: int,
    rng: np.random.Generator,
    particle_positions: FloatArray,
    particle_probabilities: FloatArray,
    bias: float,
    jitter: float,
    particle_cdf: FloatArray | None = None,
) -> FloatArray:
    """(n, 2) [m] samples: uniform in the accessible region, a fraction ``bias`` near particles.

    A biased sample is a particle picked with ``particle_probabilities`` (M,) (summing to 1)
    plus N(0, ``jitter``²) per axis; it may land in a wall: it only gives a direction to steer.
    ``particle_cdf`` (M,), if given, is :func:`choice_cdf` of the probabilities (computed once
    per plan by the caller).

    Two generator calls: ``rng.random(5 n)`` holds, in order, the bias coin of each sample, the
    two uniform draws of :meth:`FloorPlan.sample_free` and the particle pick (what ``choice``
    with ``p`` draws), then ``rng.standard_normal((n, 2))`` the offsets (``normal(0, jitter)``
    is ``jitter · standard_normal``); without particles or bias only ``rng.random(4 n)``.
    """
    u, normals = _sample_draws(n, rng, len(particle_positions) > 0 and bias > 0)
    points = floorplan.free_points(u[n : 2 * n], u[2 * n : 4 * n].reshape(n, 2), True)
    if len(normals):
        cdf = choice_cdf(particle_probabilities) if particle_cdf is None else particle_cdf
        picks = cdf.searchsorted(u[4 * n :], side="right")
        offsets = normals * jitter
        biased = u[:n] < bias
        points[biased] = particle_positions[picks[biased]] + offsets[biased]
    return points


_NO_NORMALS = np.zeros((0, 2))  # no element to change: shared by every unbiased block


def _sample_draws(n: int, rng: np.random.Generator, biased: bool) -> tuple[FloatArray, FloatArray]:
    """The draws of :func:`sample_points` for ``n`` samples: ``(uniforms (5n,), normals (n, 2))``
    if samples may be ``biased`` to particles, else ``(uniforms (4n,), (0, 2) empty)``."""
    if not biased:
        return rng.random(4 * n), _NO_NORMALS
    return rng.random(5 * n), rng.standard_normal((n, 2))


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


def point_clearance(floorplan: FloorPlan, xy: FloatArray) -> float:
    """``floorplan.clearance_at`` for one point (2,) [m], without the array overhead."""
    cs = floorplan.cell_size
    rows, cols = floorplan.shape
    c = min(max(int((float(xy[0]) - float(floorplan.origin[0])) / cs), 0), cols - 1)
    r = min(max(int((float(xy[1]) - float(floorplan.origin[1])) / cs), 0), rows - 1)
    return float(floorplan.clearance[r, c])


def edge_certified(
    start: FloatArray,
    end: FloatArray,
    start_clearance: float,
    end_clearance: float,
    radius: float,
    cell_size: float,
) -> bool:
    """True if the distance field alone proves the edge free (see :func:`edges_free`)."""
    slack = radius + math.sqrt(2.0) * cell_size
    surplus = max(start_clearance - slack, 0.0) + max(end_clearance - slack, 0.0)
    return end_clearance >= radius and math.dist(start, end) <= surplus


def edges_free(
    floorplan: FloorPlan,
    starts: FloatArray,
    ends: FloatArray,
    radius: float,
    spacing: float,
    start_clearances: FloatArray,
    end_clearances: FloatArray,
) -> BoolArray:
    """(k,) True where the straight edge starts[i] → ends[i] keeps ``radius`` [m] of clearance.

    ``starts``, ``ends``: (k, 2) [m] with their raster clearances (k,) [m]. The clearance raster
    (``floorplan.clearance_at``) is sampled every <= ``spacing`` [m], ends included, except where
    the distance field already vouches for it: the raster is 1-Lipschitz between cell centres, so
    a point at distance t from an end of clearance c has raster clearance >= c − t − √2·cell, and
    the stretch within ``max(0, c − radius − √2·cell)`` of either end needs no sample (in open
    space, no edge needs any). Escape rule for a start inside the margin (clearance below
    ``radius``, only ever the root): samples closer than ``radius`` to the start need only the
    start's clearance, so a robot pushed into the margin can leave it but not go deeper.
    """
    delta = ends - starts
    lengths = np.hypot(delta[:, 0], delta[:, 1])
    slack = radius + math.sqrt(2.0) * floorplan.cell_size
    head = np.maximum(start_clearances - slack, 0.0)  # vouched-for stretch from the start [m]
    tail = np.maximum(end_clearances - slack, 0.0)
    free = np.asarray(end_clearances >= radius)
    check = np.flatnonzero(free & (lengths > head + tail))
    if not len(check):
        return free
    t0 = np.minimum(head[check], lengths[check])  # sampled stretch [t0, t1] along the edge [m]
    t1 = np.maximum(lengths[check] - tail[check], t0)
    n_samples = max(math.ceil(float((t1 - t0).max()) / spacing) + 1, 2)
    t = t0[:, None] + (t1 - t0)[:, None] * np.linspace(0.0, 1.0, n_samples)[None, :]
    unit = delta[check] / np.maximum(lengths[check], 1e-300)[:, None]
    points = starts[check, None, :] + t[:, :, None] * unit[:, None, :]
    clear = floorplan.clearance_at(points.reshape(-1, 2)).reshape(len(check), n_samples)
    need = np.full(clear.shape, radius)
    start_clear = start_clearances[check]
    low = start_clear < radius
    if np.any(low):
        relax = low[:, None] & (t < radius)
        need[relax] = np.broadcast_to(start_clear[:, None], need.shape)[relax]
    free[check] = np.all(clear >= need, axis=1)
    return free


def near(nodes: FloatArray, point: FloatArray, radius: float) -> IntArray:
    """Sorted indices of the ``nodes`` (n, 2) within ``radius`` [m] of ``point`` (2,)."""
    dx = nodes[:, 0] - point[0]
    dy = nodes[:, 1] - point[1]
    return np.flatnonzero(dx * dx + dy * dy <= radius * radius).astype(np.int64)


def choose_parent(
    tree: Tree,
    candidates: IntArray,
    xy: FloatArray,
    clearance: float,
    reading: Reading,
    floorplan: FloorPlan,
    radius: float,
    spacing: float,
    horizon: int,
    pull: float = 0.0,
) -> tuple[int, float, float, float]:
    """``(parent, s, b, key)``: among ``candidates`` (sorted) shallower than ``horizon`` with a
    free edge to ``xy``, the one giving the new node the least key (``tree.rule``; ties: lowest
    index), or -1; and the new node's stats and key under it. Edges are checked best candidate
    first. ``pull`` [m]: the new node's distance to the nearest particle (if the rule uses it).
    """
    cand = candidates[tree.depths[candidates] < horizon]
    if not len(cand):
        return -1, 0.0, 0.0, 0.0
    s, b = tree.stats_under(
        cand, reading.cols[None, :], reading.expm1_v[None, :], reading.exp_v_times_v[None, :]
    )
    keys = tree.rule.child_keys(tree, cand, xy[None, :], np.full(len(cand), pull), s, b)
    order = np.argsort(keys, kind="stable")
    best = int(order[0])
    if edge_certified(
        tree.nodes[cand[best]],
        xy,
        float(tree.clearance[cand[best]]),
        clearance,
        radius,
        floorplan.cell_size,
    ):  # the usual case: no raster sample needed
        return int(cand[best]), float(s[best]), float(b[best]), float(keys[best])
    ends = np.broadcast_to(xy, (len(order), 2))
    free = edges_free(
        floorplan,
        tree.nodes[cand[order]],
        ends,
        radius,
        spacing,
        tree.clearance[cand[order]],
        np.full(len(order), clearance),
    )
    if not np.any(free):
        return -1, 0.0, 0.0, 0.0
    j = int(order[np.argmax(free)])
    return int(cand[j]), float(s[j]), float(b[j]), float(keys[j])


def rewire(
    tree: Tree,
    new: int,
    candidates: IntArray,
    floorplan: FloorPlan,
    radius: float,
    spacing: float,
    horizon: int,
) -> int:
    """Reparent each candidate under ``new`` if that lowers its key, its edge is free,
    it is no ancestor of ``new`` and no node of its subtree ends deeper than ``horizon``; each
    moved subtree is recomputed whole. Returns the number of rewires.
    """
    depth_new = int(tree.depths[new])
    if depth_new >= horizon:
        return 0
    ancestors = set(tree.ancestors(new))  # rewiring one of them under `new` would close a cycle
    cand = np.array([q for q in candidates.tolist() if q not in ancestors], dtype=np.int64)
    if not len(cand):
        return 0
    slots = tree.own_slots(cand)
    s, b = tree.stats_under(
        np.full(len(cand), new), tree.buf_cols[slots], tree.buf_em1[slots], tree.buf_evv[slots]
    )
    new_keys = tree.rule.child_keys(
        tree, np.full(len(cand), new), tree.nodes[cand], tree.pull[cand], s, b
    )
    better = new_keys < tree.keys[cand] - _REL_TOL * (1.0 + np.abs(tree.keys[cand]))
    if not np.any(better):
        return 0
    cand, new_keys = cand[better], new_keys[better]
    ends = tree.nodes[cand]
    free = edges_free(
        floorplan,
        np.broadcast_to(tree.nodes[new], ends.shape),
        ends,
        radius,
        spacing,
        np.full(len(cand), tree.clearance[new]),
        tree.clearance[cand],
    )
    n_rewires = 0
    for q, key in zip(cand[free].tolist(), new_keys[free].tolist(), strict=True):
        if not key < tree.keys[q] - _REL_TOL * (1.0 + abs(tree.keys[q])):
            continue  # (an earlier rewire in this call may already have made q cheaper)
        levels = tree.subtree_levels(q)
        if depth_new + len(levels) > horizon:
            continue  # the subtree's deepest node would end below the horizon
        tree.children[int(tree.parents[q])].remove(q)
        tree.parents[q] = new
        tree.children[new].append(q)
        tree.recompute(levels)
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
    nodes: FloatArray,
    depths: IntArray,
    accumulated: FloatArray,
    start: FloatArray,
    mean_xy: FloatArray | None,
) -> int:
    """The ``deepest`` path rule: least accumulated cost at the greatest depth, then the
    tie-breaks."""
    leaves = np.flatnonzero(depths == depths.max())
    acc = accumulated[leaves]
    best = float(acc.min())
    ties = leaves[acc <= best + _REL_TOL * (1.0 + abs(best))]
    if len(ties) == 1:
        return int(ties[0])
    d = np.hypot(*(nodes[ties] - (start if mean_xy is None else mean_xy)).T)
    return int(ties[np.argmax(d) if mean_xy is None else np.argmin(d)])


def least_cost_node(keys: FloatArray) -> int:
    """The ``least_cost`` path rule (the authors' ``get_best_path``): the node of least key
    (n,), the root excluded (its cost is infinite there); ties go to the lowest index; the root
    only when it is alone."""
    if len(keys) < 2:
        return 0
    return 1 + int(np.argmin(keys[1:]))


def _path_sums(parents: IntArray, depths: IntArray, costs: FloatArray) -> FloatArray:
    """(n,) the sum of ``costs`` over each node's path, root excluded (level by level)."""
    acc = np.zeros(len(parents))
    for depth in range(1, int(depths.max(initial=0)) + 1):
        ks = np.flatnonzero(depths == depth)
        acc[ks] = acc[parents[ks]] + costs[ks]
    return acc


def _ancestors(parents: IntArray, k: int) -> list[int]:
    """``k`` and its ancestors up to the root, ``k`` first."""
    out = []
    while k >= 0:
        out.append(k)
        k = int(parents[k])
    return out


class _Particles(NamedTuple):
    """The planner's view of the input particles (positive weight only)."""

    positions: FloatArray  # (M, 2) [m]
    probabilities: FloatArray  # (M,) summing to 1 (empty without mass)
    cdf: FloatArray  # (M,) choice_cdf(probabilities): how the samples pick particles
    b0: float  # −(Shannon entropy of the probabilities) [nats]
    const: float  # eq. 2 term per node [nats], log(2πeσ²); 0 without mass
    mean_xy: FloatArray | None  # weighted mean [m]; None without mass


def _particles(pos: FloatArray, w: FloatArray, sigma: float) -> _Particles:
    total = float(w.sum())
    if not total > 0:
        return _Particles(np.zeros((0, 2)), np.zeros(0), np.zeros(0), 0.0, 0.0, None)
    positive = w > 0
    p_all = w[positive] / total
    pos_all = pos[positive]
    b0 = float(np.dot(p_all, np.log(p_all)))
    const = math.log(2.0 * math.pi * math.e * sigma**2)
    return _Particles(pos_all, p_all, choice_cdf(p_all), b0, const, p_all @ pos_all)


class _Problem(NamedTuple):
    """One planning problem, ready to grow a tree (shared by both backends)."""

    start: FloatArray  # (2,) [m]
    floorplan: FloorPlan
    radius: float  # robot radius [m]
    config: RRTStarConfig
    spacing: float  # clearance sample spacing along edges [m]
    parts: _Particles
    belief: Belief  # the particles within the tree's reach
    uses_pull: bool  # the key uses the distance to the nearest particle


def _problem(
    start: FloatArray,
    pos: FloatArray,
    w: FloatArray,
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    sigma: float,
    radius: float,
    config: RRTStarConfig,
) -> _Problem:
    parts = _particles(pos, w, sigma)
    reach = config.depth_limit * config.radius_near + sensor.max_range  # no node is farther
    in_reach = np.hypot(*(parts.positions - start).T) < reach
    with np.errstate(divide="ignore"):
        log_p = np.log(parts.probabilities[in_reach])
    return _Problem(
        start=start,
        floorplan=floorplan,
        radius=radius,
        config=config,
        spacing=min(config.edge_check_spacing, 0.5 * floorplan.cell_size),
        parts=parts,
        belief=Belief(parts.positions[in_reach], log_p, sensor),
        uses_pull=config.key_rule.uses_particle_distance and parts.mean_xy is not None,
    )


def _draw_samples(problem: _Problem, rng: np.random.Generator) -> FloatArray:
    """The next block of :data:`_SAMPLE_BLOCK` samples (the only use of ``rng``)."""
    parts, config = problem.parts, problem.config
    return sample_points(
        problem.floorplan,
        _SAMPLE_BLOCK,
        rng,
        parts.positions,
        parts.probabilities,
        config.particle_bias,
        config.particle_jitter,
        parts.cdf,
    )


def _draw_samples_compiled(
    k: ModuleType, problem: _Problem, rng: np.random.Generator
) -> FloatArray:
    """:func:`_draw_samples` with the draws made into points by a kernel: the same points."""
    parts, config, fp_ = problem.parts, problem.config, problem.floorplan
    biased = len(parts.positions) > 0 and config.particle_bias > 0
    uniforms, normals = _sample_draws(_SAMPLE_BLOCK, rng, biased)
    rect_ids, rect_cdf = fp_.area_cdf(accessible_only=True)
    samples: FloatArray = k.block_samples(
        _SAMPLE_BLOCK,
        uniforms,
        normals,
        rect_ids,
        rect_cdf,
        fp_.kernel_geometry()[3],
        parts.cdf,
        parts.positions,
        config.particle_bias,
        config.particle_jitter,
    )
    return samples


class _Grown(NamedTuple):
    """The grown tree (n nodes), as both backends return it."""

    nodes: FloatArray  # (n, 2) [m]
    parents: IntArray  # (n,)
    depths: IntArray  # (n,)
    s: FloatArray  # (n,) log unnormalised weight mass
    b: FloatArray  # (n,) mean unnormalised log-weight
    keys: FloatArray  # (n,)
    n_rewires: int


class _Extension(NamedTuple):
    """What one iteration did: ``stop`` (no expandable node), else the node added (-1: none),
    its stats and the rewires it caused."""

    stop: bool
    new: int = -1
    s: float = 0.0
    b: float = 0.0
    n_rewires: int = 0


_SKIP = _Extension(stop=False)


def _near_ids(tree: Tree, x_new: FloatArray, i_near: int, r_near: float) -> IntArray:
    """The nodes within ``r_near`` of ``x_new``, with ``i_near`` always among them."""
    near_ids = near(tree.nodes[: tree.n], x_new, r_near)
    if not np.any(near_ids == i_near):  # the steered point may fall at r_near by round-off
        near_ids = np.union1d(near_ids, [i_near])
    return near_ids


def _extend(tree: Tree, problem: _Problem, sample: FloatArray, pull: _Pull) -> _Extension:
    """One RRT* iteration towards ``sample``: nearest → steer → choose parent → add → rewire."""
    config, floorplan, radius = problem.config, problem.floorplan, problem.radius
    n, depth_limit = tree.n, config.depth_limit
    i_near = nearest(tree.nodes[:n], sample, tree.depths[:n] < depth_limit)
    if i_near < 0:
        return _Extension(stop=True)  # cannot happen while the root (depth 0) is in the tree
    x_new = steer(tree.nodes[i_near], sample, config.step)
    if math.dist(x_new, tree.nodes[i_near]) < 1e-9:
        return _SKIP  # the sample is on the nearest node
    clearance = point_clearance(floorplan, x_new)
    if clearance < radius:
        return _SKIP
    near_ids = _near_ids(tree, x_new, i_near, config.radius_near)
    reading = problem.belief.reading_at(x_new)
    d_new = pull(x_new)
    parent, s, b, key = choose_parent(
        tree,
        near_ids,
        x_new,
        clearance,
        reading,
        floorplan,
        radius,
        problem.spacing,
        depth_limit,
        d_new,
    )
    if parent < 0:
        return _SKIP
    new = tree.add(x_new, clearance, parent, reading, s, b, key, d_new)
    n_rewires = rewire(tree, new, near_ids, floorplan, radius, problem.spacing, depth_limit)
    return _Extension(False, new, s, b, n_rewires)


class _Pull:
    """Distance [m] from a point to the nearest particle (0 if the key does not use it)."""

    def __init__(self, problem: _Problem) -> None:
        self.kd = cKDTree(problem.parts.positions) if problem.uses_pull else None

    def __call__(self, xy: FloatArray) -> float:
        return 0.0 if self.kd is None else float(self.kd.query(xy)[0])


def _done(tree: Tree, config: RRTStarConfig, informative: bool) -> bool:
    """The ``min_length`` stop rule: some node has gained information and the path the rule
    would return now has at least ``horizon`` edges."""
    if not informative:
        return False
    n = tree.n
    if config.path_rule == "least_cost":
        leaf = least_cost_node(tree.keys[:n])
    else:
        leaf = int(np.argmax(tree.depths[:n]))
    return bool(tree.depths[leaf] >= config.horizon)


def _grow(problem: _Problem, rng: np.random.Generator) -> _Grown:
    """The numpy reference: grow the tree one :func:`_extend` at a time."""
    config, parts = problem.config, problem.parts
    pull = _Pull(problem)
    start = problem.start
    tree = Tree(
        config.n_iterations + 1,
        start,
        point_clearance(problem.floorplan, start),
        problem.belief,
        parts.b0,
        config.key_rule,
        pull(start),
    )
    n_rewires = 0
    informative = False  # some node's entropy differs from the root's (authors: by 1e-6)
    samples = np.zeros((0, 2))
    for it in range(config.n_iterations):
        if it % _SAMPLE_BLOCK == 0:
            samples = _draw_samples(problem, rng)
        ext = _extend(tree, problem, samples[it % _SAMPLE_BLOCK], pull)
        if ext.stop:
            break
        n_rewires += ext.n_rewires
        if ext.new >= 0 and config.horizon_rule == "min_length":
            informative = informative or abs(ext.s - ext.b - tree.offset) >= 1e-6
            if _done(tree, config, informative):
                break
    n = tree.n
    return _Grown(
        tree.nodes[:n].copy(),
        tree.parents[:n].copy(),
        tree.depths[:n].copy(),
        tree.s[:n].copy(),
        tree.b[:n].copy(),
        tree.keys[:n].copy(),
        n_rewires,
    )


def _result(grown: _Grown, problem: _Problem) -> PlanResult:
    """The path the config's rule chooses, and the tree as :class:`PlanResult`."""
    config, parts = problem.config, problem.parts
    costs = grown.s - grown.b + parts.const
    if config.node_cost is None:  # keys are growth costs: Σ costs over the path, root excluded
        acc = grown.keys + grown.depths * (parts.const - parts.b0)
    else:
        kernels = rrt_kernels()
        sums = _path_sums if kernels is None else kernels.path_sums
        acc = sums(grown.parents, grown.depths, costs)
    if config.path_rule == "least_cost":
        leaf = least_cost_node(grown.keys)
    else:
        leaf = _select_leaf(grown.nodes, grown.depths, acc, problem.start, parts.mean_xy)
    path_indices = np.asarray(_ancestors(grown.parents, leaf)[::-1], dtype=np.int64)
    return PlanResult(
        path=grown.nodes[path_indices],
        path_indices=path_indices,
        nodes=grown.nodes,
        parents=grown.parents,
        costs=costs,
        accumulated=acc,
        depths=grown.depths,
        n_rewires=grown.n_rewires,
        keys=grown.keys,
    )


def _nearest_distance(xy: FloatArray, positions: FloatArray) -> float:
    """Distance [m] from ``xy`` (2,) to the nearest of ``positions`` (M, 2), M >= 1: the value
    ``cKDTree.query`` returns (the square root of the least dx² + dy²)."""
    dx = positions[:, 0] - xy[0]
    dy = positions[:, 1] - xy[1]
    return math.sqrt(float((dx * dx + dy * dy).min()))


def _kernel_params(
    k: ModuleType, problem: _Problem, sensor: RFIDSensor
) -> tuple[FloatArray, IntArray]:
    """The scalars of :func:`baselines._kernels.rrt.grow` (``fparams``, ``iparams``)."""
    f, i = _fixed_kernel_params(k, problem.config, sensor, problem.floorplan, problem.radius)
    f, i = f.copy(), i.copy()
    f[k.F_OFFSET] = -problem.parts.b0
    i[k.I_AXIS] = problem.belief.axis
    i[k.I_USE_PULL] = problem.uses_pull
    return f, i


@functools.lru_cache(maxsize=64)
def _fixed_kernel_params(
    k: ModuleType, config: RRTStarConfig, sensor: RFIDSensor, fp_: FloorPlan, radius: float
) -> tuple[FloatArray, IntArray]:
    """The parameters that do not depend on the particles (cached: one policy plans with the
    same config, sensor and floor plan all episode)."""
    cost = config.node_cost if config.node_cost is not None else NodeCost(0.0, 0.0, 0.0)
    geometry = fp_.kernel_geometry()
    f = np.zeros(k.N_FPARAMS)
    f[k.F_STEP], f[k.F_R_NEAR], f[k.F_RADIUS] = config.step, config.radius_near, radius
    f[k.F_SPACING] = min(config.edge_check_spacing, 0.5 * fp_.cell_size)
    f[k.F_CELL] = fp_.cell_size
    f[k.F_OX], f[k.F_OY] = float(fp_.origin[0]), float(fp_.origin[1])
    f[k.F_SLACK] = radius + math.sqrt(2.0) * fp_.cell_size
    f[k.F_MAX_RANGE], f[k.F_R50] = sensor.max_range, sensor.r50
    f[k.F_SCALE] = 1.0 / (math.sqrt(2.0) * sensor.spread)
    f[k.F_FP], f[k.F_GAIN] = sensor.fp, 1.0 - sensor.fp - sensor.fn
    rest = 1.0 - sensor.fp
    f[k.F_LOG_REST] = math.log(rest) if rest > 0 else -math.inf
    f[k.F_LOG_FLOOR] = math.log(MIN_NEGATIVE_LIKELIHOOD)
    f[k.F_WALL2] = fp_.wall_thickness**2
    f[k.F_W_H], f[k.F_W_D], f[k.F_W_L] = cost.entropy, cost.particle_distance, cost.path_length
    f[k.F_RATIO_FLOOR] = MIN_NEGATIVE_LIKELIHOOD * 1e-3
    f[k.F_REL_TOL] = _REL_TOL
    f[k.F_INV_CELL] = geometry[6]
    i = np.zeros(k.N_IPARAMS, dtype=np.int64)
    i[k.I_DEPTH_LIMIT], i[k.I_HORIZON] = config.depth_limit, config.horizon
    i[k.I_MIN_LENGTH] = config.horizon_rule == "min_length"
    i[k.I_LEAST_COST] = config.path_rule == "least_cost"
    i[k.I_NODE_COST] = config.node_cost is not None
    i[k.I_OCCLUSION] = bool(sensor.occlusion)
    i[k.I_ROWS], i[k.I_COLS] = geometry[7], geometry[8]
    return f, i


def _grow_compiled(
    k: ModuleType, problem: _Problem, sensor: RFIDSensor, rng: np.random.Generator
) -> _Grown:
    """The compiled growth loop (:mod:`baselines._kernels.rrt`): one kernel call per block of
    samples, drawn here with ``rng`` exactly as :func:`_grow` draws them."""
    config, belief, fp_ = problem.config, problem.belief, problem.floorplan
    cap, m = config.n_iterations + 1, belief.n_particles
    nodes = np.zeros((cap, 2))
    fstate = np.zeros((k.N_FSTATE, cap))
    istate = np.zeros((k.N_ISTATE, cap), dtype=np.int64)
    istate[[k.PARENT, k.HEAD, k.NEXT, k.PREV]] = -1
    rows = np.empty((cap, m + 1))  # each node's row is written when the node is added
    rows[0] = 0.0
    buf_cols = np.full(1 + 16 * cap, m, dtype=np.int64)
    buf_f = np.zeros((3, len(buf_cols)))
    counts = np.array([1, 1, 0, 0], dtype=np.int64)  # the root; slot 0 is the padding entry
    nodes[0] = problem.start
    fstate[k.CLEAR, 0] = point_clearance(fp_, problem.start)
    fstate[k.B, 0] = problem.parts.b0
    by_x = np.argsort(problem.parts.positions[:, 0], kind="stable")
    pull_xy = np.ascontiguousarray(problem.parts.positions[by_x].T)
    if problem.uses_pull:
        fstate[k.PULL, 0] = _nearest_distance(problem.start, problem.parts.positions)
    fparams, iparams = _kernel_params(k, problem, sensor)
    blocks, label, ids, bounds = fp_.kernel_geometry()[:4]
    for block_start in range(0, config.n_iterations, _SAMPLE_BLOCK):
        samples = _draw_samples_compiled(k, problem, rng)
        it, end = block_start, min(block_start + _SAMPLE_BLOCK, config.n_iterations)
        while True:
            status, it = k.grow(
                it, end, samples, block_start, nodes, fstate, istate, rows, buf_cols, buf_f,
                counts, belief.positions, belief.coordinates, belief.log_w, pull_xy[0], pull_xy[1],
                fp_.clearance, blocks, label, ids, bounds, fparams, iparams,
            )  # fmt: skip
            if status != k.FULL:
                break
            grow = max(len(buf_cols), m)  # room for any reading
            buf_cols = np.append(buf_cols, np.full(grow, m, dtype=np.int64))
            buf_f = np.concatenate([buf_f, np.zeros((3, grow))], axis=1)
        if status == k.STOPPED:
            break
    n = int(counts[k.N_NODES])
    return _Grown(
        nodes[:n].copy(),
        istate[k.PARENT, :n].copy(),
        istate[k.DEPTH, :n].copy(),
        fstate[k.S, :n].copy(),
        fstate[k.B, :n].copy(),
        fstate[k.KEY, :n].copy(),
        int(counts[k.REWIRES]),
    )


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
    """Grow the entropy RRT* from ``start_xy`` and return the path the config's rules choose.

    See the module docstring for shapes, units and the cost and path rules. Zero particles or
    an all-zero weight vector give zero costs everywhere and an exploration path (the deepest
    node farthest from the start). Raises ValueError on malformed or non-finite input. Under the
    numba backend the growth loop is compiled (:mod:`baselines._kernels.rrt`): the same tree.
    """
    start, pos, w = _check_inputs(start_xy, particle_positions, particle_weights, sigma, radius)
    problem = _problem(start, pos, w, floorplan, sensor, sigma, radius, config)
    kernels = rrt_kernels()
    if kernels is None:
        grown = _grow(problem, rng)
    else:
        grown = _grow_compiled(kernels, problem, sensor, rng)
    return _result(grown, problem)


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
