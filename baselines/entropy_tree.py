"""The entropy bookkeeping of the RRT* (:mod:`baselines.rrt_star`): per-node readings and weights.

Per node, only log-weight increments are stored, never particle positions: a row of the
cumulative negative-reading log-likelihood over the particles the tree can touch, the node's own
reading (the particles within ``max_range`` of it, culled by bisection along the wider axis, and
their log-likelihood), the log ``s`` of the unnormalised weight mass and the mean log-weight
``b``, so that the Shannon entropy is ``s − b``. A child's entropy needs only its parent's ``s``,
``b`` and row at the child's own particles (:func:`child_stats`). :class:`Belief` holds the
particles, :class:`Tree` the nodes; :mod:`baselines.rrt_star` grows the tree.

Every node also has a key, the number choose-parent and rewire minimise, derived from its
parent's by a key rule: :class:`GainKeys` (this project's planner, the growth cost Σ (H_k − H_0)
along the path) or :class:`NodeCost` (the authors' code, a weighted sum of the node's own
entropy, its distance to the nearest particle and its path length).
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from acp_env.sensors import RFIDSensor

__all__ = [
    "MIN_NEGATIVE_LIKELIHOOD",
    "Belief",
    "GainKeys",
    "KeyRule",
    "NodeCost",
    "Reading",
    "Tree",
    "child_stats",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MIN_NEGATIVE_LIKELIHOOD = 1e-6  # floor of P(z = False | x) / P(z = False | out of range)
_LOG_FLOOR = math.log(MIN_NEGATIVE_LIKELIHOOD)


def child_stats(
    log_w: FloatArray,
    parent_s: FloatArray,
    parent_b: FloatArray,
    expm1_v: FloatArray,
    exp_v_times_v: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``(s, b)`` (k,) of k children from their parents' ``parent_s``, ``parent_b`` (k,).

    ``log_w`` (k, m): the parent's unnormalised log-weights ℓ of the particles the child's
    reading touches; ``expm1_v`` = e^v − 1 and ``exp_v_times_v`` = e^v·v (k, m) of the child's
    negative-reading log-likelihood v <= 0 there (a padding entry has v = 0: it contributes
    nothing). With q the parent's normalised weights, the mass ratio is r = 1 + Σ q·(e^v − 1),
    the mean log-weight b' = (b + Σ q·((e^v − 1)·ℓ + e^v·v)) / r and s' = s + log r.
    """
    q = np.exp(log_w - parent_s[:, None])
    qe = q * expm1_v
    ratio = 1.0 + qe.sum(axis=1)
    # the likelihood floor keeps ratio >= 1e-6 >> round-off; the guard only stops a NaN
    ratio = np.maximum(ratio, MIN_NEGATIVE_LIKELIHOOD * 1e-3)
    b = (parent_b + (qe * log_w + q * exp_v_times_v).sum(axis=1)) / ratio
    return parent_s + np.log(ratio), b


class Reading(NamedTuple):
    """A node's own negative reading: the particles in range and functions of v there."""

    cols: IntArray  # (m,) sorted particle columns
    v: FloatArray  # (m,) log-likelihood relative to an out-of-range particle, <= 0
    expm1_v: FloatArray  # (m,) e^v − 1
    exp_v_times_v: FloatArray  # (m,) e^v · v


class Belief:
    """The particles a tree can touch (working state of :func:`plan`), sorted along the wider
    axis for range culling.

    Column ``n_particles`` is a scratch column (log-weight 0, never read by a real reading) that
    pads the ragged per-node readings into rectangles.
    """

    def __init__(self, positions: FloatArray, log_w: FloatArray, sensor: RFIDSensor) -> None:
        self.sensor = sensor
        self.max_range = float(sensor.max_range)
        span = np.ptp(positions, axis=0) if len(positions) else np.zeros(2)
        self.axis = int(np.argmax(span))
        order = np.argsort(positions[:, self.axis], kind="stable")
        self.positions = positions[order]
        self.coordinates = np.ascontiguousarray(self.positions[:, self.axis])  # sorted [m]
        self.n_particles = len(positions)
        self.log_w = np.append(log_w[order], 0.0)
        empty = np.zeros(0)
        self.nothing = Reading(np.zeros(0, dtype=np.int64), empty, empty, empty)

    @functools.cached_property
    def keys(self) -> list[float]:
        """The sorted coordinates as a list, for ``bisect`` (built on first use)."""
        keys: list[float] = self.coordinates.tolist()
        return keys

    def reading_at(self, xy: FloatArray) -> Reading:
        """The negative reading at ``xy``, culled to the particles within range; v is floored
        at log 1e-6."""
        centre = float(xy[self.axis])
        lo = bisect.bisect_left(self.keys, centre - self.max_range)
        hi = bisect.bisect_right(self.keys, centre + self.max_range)
        if hi <= lo:
            return self.nothing
        pts = self.positions[lo:hi]
        idx, dist = self.sensor.in_range(xy, pts)
        if not len(idx):
            return self.nothing
        values, rest = self.sensor.log_likelihood_at(dist, False, xy, pts[idx])
        v = np.maximum(values - rest, _LOG_FLOOR)
        em1 = np.expm1(v)
        return Reading((idx + lo).astype(np.int64), v, em1, (em1 + 1.0) * v)


class KeyRule(Protocol):
    """How a node's key (what choose-parent, rewire and the least-cost path rule minimise)
    follows from its parent's and its own state."""

    @property
    def uses_particle_distance(self) -> bool:
        """True if the key needs each node's distance to the nearest particle (``Tree.pull``)."""
        ...

    def child_keys(
        self,
        tree: Tree,
        parents: IntArray,
        xy: FloatArray,
        pull: FloatArray,
        s: FloatArray,
        b: FloatArray,
    ) -> FloatArray:
        """(k,) keys of k children at ``xy`` (k, 2) [m] (distance ``pull`` (k,) [m] to the
        nearest particle) under ``parents`` (k,), with their stats ``s``, ``b`` (k,)."""
        ...


class GainKeys:
    """This project's growth cost: the parent's key plus ``H_k − H_0`` [nats], i.e. minus the
    information gained along the path, each gain counted once for every later node."""

    uses_particle_distance = False

    def child_keys(
        self,
        tree: Tree,
        parents: IntArray,
        xy: FloatArray,
        pull: FloatArray,
        s: FloatArray,
        b: FloatArray,
    ) -> FloatArray:
        return tree.keys[parents] + (s - b - tree.offset)


@dataclass(frozen=True)
class NodeCost:
    """The authors' node cost (``motion_planner_coop.py``, ``rrt_entropy_bias``,
    ``rrt_nearest_part_bias``, ``rrt_total_dist_bias`` of ``simulation_coop_4.launch``)::

        C_k = entropy · H_k + particle_distance · d_k + path_length · L_k

    ``H_k`` [nats]: the Shannon entropy of the weights after negative readings along the path
    root → k (the eq. 2 constant, the same for every node, is left out); a node with no particle
    in range keeps its parent's weights and entropy. ``d_k`` [m]: distance from the node to the
    nearest particle, a pull towards the particles when no reading gains anything. ``L_k`` [m]:
    the path length from the root. Not accumulated: a node's cost is its own.
    """

    entropy: float = 10.0
    particle_distance: float = 0.2
    path_length: float = 0.05

    def __post_init__(self) -> None:
        for name in ("entropy", "particle_distance", "path_length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"NodeCost.{name} must be a finite float >= 0, got {value!r}")

    @property
    def uses_particle_distance(self) -> bool:
        return self.particle_distance != 0.0

    def child_keys(
        self,
        tree: Tree,
        parents: IntArray,
        xy: FloatArray,
        pull: FloatArray,
        s: FloatArray,
        b: FloatArray,
    ) -> FloatArray:
        edge = np.hypot(*(np.reshape(xy, (-1, 2)) - tree.nodes[parents]).T)
        keys: FloatArray = (
            self.entropy * (s - b)
            + self.particle_distance * pull
            + self.path_length * (tree.length[parents] + edge)
        )
        return keys


class Tree:
    """The planner's working state (preallocated arrays), grown by :func:`plan` through
    :func:`choose_parent` and :func:`rewire`; the maths lives in the functions around it.
    :class:`PlanResult` is the stable view of it.

    The nodes' own readings live in flat buffers (CSR: ``own_start``, ``own_len``); slot 0 is
    the padding entry (scratch column, v = 0). ``rule`` derives a node's key from its parent's.
    """

    def __init__(
        self,
        capacity: int,
        start: FloatArray,
        clearance: float,
        belief: Belief,
        b0: float,
        rule: KeyRule | None = None,
        pull: float = 0.0,
    ) -> None:
        self.belief = belief
        self.rule: KeyRule = GainKeys() if rule is None else rule
        self.nodes = np.zeros((capacity, 2))
        self.parents = np.full(capacity, -1, dtype=np.int64)
        self.depths = np.zeros(capacity, dtype=np.int64)
        self.keys = np.zeros(capacity)  # the rule's key (GainKeys: accumulated growth cost [nats])
        self.length = np.zeros(capacity)  # path length from the root [m]
        self.pull = np.zeros(capacity)  # distance to the nearest particle [m] (if the rule uses it)
        self.offset = -b0  # the root's Shannon entropy: keys are −(accumulated gain) [nats]
        self.s = np.zeros(capacity)  # log of the unnormalised weight mass
        self.b = np.zeros(capacity)  # mean unnormalised log-weight; Shannon entropy = s − b
        self.clearance = np.zeros(capacity)  # [m]
        self.rows = np.zeros((capacity, belief.n_particles + 1))  # cumulative increments
        self.children: list[list[int]] = [[] for _ in range(capacity)]
        self.own_start = np.zeros(capacity, dtype=np.int64)
        self.own_len = np.zeros(capacity, dtype=np.int64)
        size = 1 + 16 * capacity
        self.buf_cols = np.full(size, belief.n_particles, dtype=np.int64)
        self.buf_v, self.buf_em1, self.buf_evv = np.zeros(size), np.zeros(size), np.zeros(size)
        self.buf_used = 1
        self.nodes[0] = start
        self.clearance[0] = clearance
        self.b[0] = b0
        self.pull[0] = pull
        self.n = 1

    def _store(self, k: int, reading: Reading) -> None:
        m, at = len(reading.cols), self.buf_used
        if at + m > len(self.buf_cols):
            grow = max(len(self.buf_cols), m)
            self.buf_cols = np.append(self.buf_cols, np.full(grow, self.belief.n_particles))
            self.buf_v, self.buf_em1, self.buf_evv = (
                np.append(a, np.zeros(grow)) for a in (self.buf_v, self.buf_em1, self.buf_evv)
            )
        self.buf_cols[at : at + m] = reading.cols
        self.buf_v[at : at + m] = reading.v
        self.buf_em1[at : at + m] = reading.expm1_v
        self.buf_evv[at : at + m] = reading.exp_v_times_v
        self.own_start[k], self.own_len[k] = at, m
        self.buf_used = at + m

    def add(
        self,
        xy: FloatArray,
        clearance: float,
        parent: int,
        reading: Reading,
        s: float,
        b: float,
        key: float,
        pull: float = 0.0,
    ) -> int:
        """Add the node at ``xy`` under ``parent`` with its stats and key (from ``rule``)."""
        k = self.n
        self.nodes[k] = xy
        self.clearance[k] = clearance
        self.parents[k] = parent
        self.depths[k] = self.depths[parent] + 1
        self.length[k] = self.length[parent] + math.dist(xy, self.nodes[parent])
        self.pull[k] = pull
        self.s[k], self.b[k] = s, b
        self.keys[k] = key
        self.rows[k] = self.rows[parent]
        self.rows[k, reading.cols] += reading.v
        self._store(k, reading)
        self.children[parent].append(k)
        self.n += 1
        return k

    def ancestors(self, k: int) -> list[int]:
        """``k`` and its ancestors up to the root, ``k`` first."""
        out = []
        while k >= 0:
            out.append(k)
            k = int(self.parents[k])
        return out

    def subtree_levels(self, top: int) -> list[list[int]]:
        """The subtree of ``top`` level by level, ``[[top], children, grandchildren, ...]``."""
        levels = [[top]]
        while True:
            nxt = [c for p in levels[-1] for c in self.children[p]]
            if not nxt:
                return levels
            levels.append(nxt)

    def own_slots(self, ks: IntArray) -> IntArray:
        """(k, m) buffer slots of the own readings of nodes ``ks``, padded with slot 0."""
        lengths = self.own_len[ks]
        j = np.arange(int(lengths.max(initial=0)))
        slots = self.own_start[ks][:, None] + j[None, :]
        return np.where(j[None, :] < lengths[:, None], slots, 0)

    def stats_under(
        self, parents: IntArray, cols: IntArray, expm1_v: FloatArray, exp_v_times_v: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``(s, b)`` of children with own readings at ``cols`` (k, m) (or (1, m), shared)."""
        log_w = self.belief.log_w[cols] + self.rows[parents[:, None], cols]
        return child_stats(log_w, self.s[parents], self.b[parents], expm1_v, exp_v_times_v)

    def recompute(self, levels: list[list[int]]) -> None:
        """Depths, path lengths, rows, entropies and keys of ``levels`` (top first) from their
        parents."""
        for level in levels:
            ks = np.asarray(level, dtype=np.int64)
            ps = self.parents[ks]
            slots = self.own_slots(ks)
            cols = self.buf_cols[slots]
            s, b = self.stats_under(ps, cols, self.buf_em1[slots], self.buf_evv[slots])
            self.rows[ks] = self.rows[ps]
            self.rows[ks[:, None], cols] += self.buf_v[slots]  # padding: 0 to the scratch column
            self.depths[ks] = self.depths[ps] + 1
            self.length[ks] = self.length[ps] + np.hypot(*(self.nodes[ks] - self.nodes[ps]).T)
            self.s[ks], self.b[ks] = s, b
            self.keys[ks] = self.rule.child_keys(self, ps, self.nodes[ks], self.pull[ks], s, b)
