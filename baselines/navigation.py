"""Getting a robot along a path: a grid shortest-path planner and a path follower.

* :class:`GridRoutes` — shortest collision-free routes on a coarse grid of the cells a robot of
  radius r fits in (clearance ≥ r), by Dijkstra over the 8-connected grid (scipy's csgraph).
  Used by the classic baselines (lawnmower, greedy) and to get around walls.
* :class:`PathFollower` — turns a path of waypoints into velocity actions for the env, with a
  reached tolerance and stuck detection (no progress for a while → ask for a new plan).

Units: metres and seconds; actions are fractions of ``max_speed`` in [-1, 1] per axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from acp_env.maps import FloorPlan

__all__ = ["GridRoutes", "PathFollower", "segment_clear"]

FloatArray = NDArray[np.float64]


def segment_clear(
    floorplan: FloorPlan, a: FloatArray, b: FloatArray, radius: float, spacing: float = 0.1
) -> bool:
    """True if a robot of ``radius`` [m] can move straight from ``a`` to ``b`` (2,) [m]."""
    n = max(2, math.ceil(math.dist(a, b) / spacing) + 1)
    pts = np.linspace(np.asarray(a, float), np.asarray(b, float), n)
    return bool(np.all(floorplan.clearance_at(pts) >= radius))


class GridRoutes:
    """Shortest routes between points on a coarse grid of robot-free cells.

    ``cell`` [m] is the grid step; a cell is free when the clearance at its centre is at least
    ``radius`` [m] (plus ``margin``). Routes are lists of cell centres, from start to goal.
    """

    def __init__(
        self, floorplan: FloorPlan, radius: float, cell: float = 0.5, margin: float = 0.05
    ) -> None:
        self.floorplan = floorplan
        self.cell = cell
        b = floorplan.bounds
        self.cols = max(1, math.ceil((b.x1 - b.x0) / cell))
        self.rows = max(1, math.ceil((b.y1 - b.y0) / cell))
        xs = b.x0 + (np.arange(self.cols) + 0.5) * cell
        ys = b.y0 + (np.arange(self.rows) + 0.5) * cell
        gx, gy = np.meshgrid(xs, ys)
        self.centers = np.stack([gx.ravel(), gy.ravel()], axis=1)  # (rows*cols, 2) [m]
        self.free = floorplan.clearance_at(self.centers) >= radius + margin
        self._graph = self._build_graph()
        self._cache: dict[int, tuple[FloatArray, NDArray[np.int32]]] = {}

    def _build_graph(self) -> csr_matrix:
        rows, cols = self.rows, self.cols
        src, dst, cost = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            r, c = np.meshgrid(
                np.arange(rows - dr), np.arange(max(0, -dc), cols - max(0, dc)), indexing="ij"
            )
            a = (r * cols + c).ravel()
            b = ((r + dr) * cols + c + dc).ravel()
            ok = self.free[a] & self.free[b]
            if dr and dc:  # no corner cutting past a blocked cell
                ok &= (
                    self.free[(r * cols + c + dc).ravel()]
                    & self.free[((r + dr) * cols + c).ravel()]
                )
            src.append(a[ok])
            dst.append(b[ok])
            cost.append(np.full(int(ok.sum()), math.hypot(dr, dc) * self.cell))
        s, d, w = np.concatenate(src), np.concatenate(dst), np.concatenate(cost)
        n = rows * cols
        both = (np.concatenate([s, d]), np.concatenate([d, s]))
        return coo_matrix((np.concatenate([w, w]), both), shape=(n, n)).tocsr()

    def nearest_free(self, point: FloatArray) -> int:
        """Index of the free grid cell nearest ``point`` (2,) [m]."""
        free = np.flatnonzero(self.free)
        if len(free) == 0:
            raise ValueError("no grid cell is free for this robot radius")
        d = np.sum((self.centers[free] - np.asarray(point)) ** 2, axis=1)
        return int(free[int(np.argmin(d))])

    def _tree(self, source: int) -> tuple[FloatArray, NDArray[np.int32]]:
        if source not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            dist, pred = dijkstra(self._graph, indices=source, return_predecessors=True)
            self._cache[source] = (dist, pred)
        return self._cache[source]

    def distances_from(self, point: FloatArray) -> FloatArray:
        """(rows*cols,) route lengths [m] from ``point`` to every grid cell (inf: unreachable)."""
        return self._tree(self.nearest_free(point))[0]

    def route_lengths(self, start: FloatArray, points: FloatArray) -> FloatArray:
        """(P,) route lengths [m] from ``start`` to the grid cell of each of ``points`` (P, 2)
        [m] (points off the grid take its nearest edge cell; inf: unreachable)."""
        cells = np.clip(
            ((points - self.centers[0]) / self.cell + 0.5).astype(int),
            0,
            [self.cols - 1, self.rows - 1],
        )
        lengths: FloatArray = self.distances_from(start)[cells[:, 1] * self.cols + cells[:, 0]]
        return lengths

    def route(self, start: FloatArray, goal: FloatArray) -> FloatArray:
        """(k, 2) waypoints [m] from near ``start`` to ``goal`` (just ``goal`` if unreachable)."""
        s, g = self.nearest_free(start), self.nearest_free(goal)
        dist, pred = self._tree(s)
        if not np.isfinite(dist[g]):
            return np.asarray(goal, dtype=np.float64).reshape(1, 2)
        cells = [g]
        while cells[-1] != s:
            cells.append(int(pred[cells[-1]]))
        return self.centers[cells[::-1]]


@dataclass
class PathFollower:
    """Follows waypoints at full speed; detects arrival and lack of progress.

    ``tolerance`` [m]: a waypoint counts as reached within this distance. ``stuck_time`` [s]:
    if the distance to the current waypoint has not shrunk by ``stuck_progress`` [m] in this
    long, the follower reports ``stuck`` (the policy replans).
    """

    tolerance: float = 0.3
    stuck_time: float = 2.0
    stuck_progress: float = 0.2
    path: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    _index: int = 0
    _best: float = math.inf
    _since: float = 0.0

    def __post_init__(self) -> None:
        for name in ("tolerance", "stuck_time", "stuck_progress"):
            value = getattr(self, name)
            if not 0 < value < math.inf:  # NaN fails this too
                raise ValueError(f"PathFollower.{name} must be a finite number > 0, got {value}")

    def set_path(self, path: FloatArray) -> None:
        """Follow ``path`` (k, 2) [m]; a first waypoint at the robot itself is skipped."""
        self.path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        self._index = 0
        self._best, self._since = math.inf, 0.0

    @property
    def done(self) -> bool:
        return self._index >= len(self.path)

    @property
    def remaining(self) -> int:
        """Waypoints not reached yet."""
        return max(0, len(self.path) - self._index)

    def stuck(self) -> bool:
        return self._since >= self.stuck_time

    def command(self, position: FloatArray, dt: float) -> FloatArray:
        """(2,) action in [-1, 1] towards the current waypoint, advancing past reached ones
        (on Python floats: the same values as the array arithmetic, without its overhead)."""
        here = position.tolist()
        while not self.done and math.dist(here, self.path[self._index]) <= self.tolerance:
            self._index += 1
            self._best, self._since = math.inf, 0.0
        if self.done:
            return np.zeros(2)
        wx, wy = self.path[self._index].tolist()
        dx, dy = wx - here[0], wy - here[1]
        gap = math.hypot(dx, dy)
        if gap < self._best - self.stuck_progress:
            self._best, self._since = gap, 0.0
        else:
            self._since += dt
        return np.array([dx / gap, dy / gap])
