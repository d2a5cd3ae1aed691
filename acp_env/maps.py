"""Floor plans: rooms, walls, doors, robot-only barriers, and the rasters planners use.

Geometry (metres, world frame, x right, y up):

* A room is an axis-aligned rectangle of free space (its interior). Its walls are rectangles of
  ``wall_thickness`` just outside each side. Two rooms must be at least one wall thickness apart.
* A door joins two rooms through the gap between them: a rectangle of free space spanning the gap,
  ``width`` wide, centred at ``at`` along the shared wall. The gap must be between one and two wall
  thicknesses, so the two rooms' walls close it everywhere but at the door.
* Free space ("valid", where the target and the particles may be) = rooms ∪ doors.
  Accessible space (where robots may be; its belief mass defines "clear") = accessible rooms ∪
  doors between two accessible rooms. The other doors carry a robot-only barrier.

Exact point tests are vectorised: each raster cell stores the (at most two) free rectangles that
overlap it, so ``is_valid`` costs a handful of array operations whatever the number of rooms (a
point exactly on a cell-aligned boundary may count on either side).
Rasters (row = y, column = x, cell ``(r, c)`` centred at ``origin + (c + ½, r + ½)·cell``):
``valid`` and ``accessible`` (cell centre inside), ``clearance`` (distance from the cell centre to
the nearest place robots cannot be, [m]).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_env.backend import env_kernels
from acp_env.config import MapConfig, ScenarioError

__all__ = ["Door", "FloorPlan", "Rect", "choice_cdf"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle ``[x0, x1] × [y0, y1]`` [m]."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    @property
    def center(self) -> tuple[float, float]:
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))

    def contains(self, points: FloatArray) -> BoolArray:
        x, y = points[:, 0], points[:, 1]
        return (x >= self.x0) & (x <= self.x1) & (y >= self.y0) & (y <= self.y1)


@dataclass(frozen=True)
class Door:
    """A door between rooms ``a`` and ``b`` (room indices); ``rect`` spans the wall gap."""

    a: int
    b: int
    rect: Rect
    vertical: bool  # True: the wall runs along y (rooms side by side in x)
    robot_passable: bool


def _subtract_intervals(
    lo: float, hi: float, cuts: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    pieces = [(lo, hi)]
    for c0, c1 in cuts:
        nxt = []
        for p0, p1 in pieces:
            if c1 <= p0 or c0 >= p1:
                nxt.append((p0, p1))
                continue
            if c0 > p0:
                nxt.append((p0, c0))
            if c1 < p1:
                nxt.append((c1, p1))
        pieces = nxt
    return [(a, b) for a, b in pieces if b - a > 1e-9]


class FloorPlan:
    """Rooms, doors, walls and rasters of one scenario map. Immutable after construction."""

    def __init__(self, config: MapConfig) -> None:
        self.config = config
        self.wall_thickness = t = config.wall_thickness  # [m]
        self.cell_size = config.cell_size  # [m]
        self.room_names = [r.name for r in config.rooms]
        self.rooms = [Rect(r.x[0], r.x[1], r.y[0], r.y[1]) for r in config.rooms]
        self.room_accessible = np.array([r.accessible for r in config.rooms], dtype=bool)
        self._check_room_spacing()
        self.doors = [
            self._make_door(k, d.rooms, d.at, d.width) for k, d in enumerate(config.doors)
        ]
        self.room_doors: list[list[int]] = [[] for _ in self.rooms]
        for k, door in enumerate(self.doors):
            self.room_doors[door.a].append(k)
            self.room_doors[door.b].append(k)
        self.walls = self._make_walls()
        self.barriers = [d.rect for d in self.doors if not d.robot_passable]

        # free rectangles: rooms first, then doors; flags per rectangle
        self.free_rects = self.rooms + [d.rect for d in self.doors]
        self._free_bounds = np.array([[r.x0, r.x1, r.y0, r.y1] for r in self.free_rects])
        self._free_accessible = np.concatenate(
            [self.room_accessible, np.array([d.robot_passable for d in self.doors], dtype=bool)]
        )
        self._free_room = np.array(
            list(range(len(self.rooms))) + [-1] * len(self.doors), dtype=np.int64
        )
        self._area_cdfs: dict[bool, tuple[IntArray, FloatArray]] = {}  # see area_cdf
        self._grids: dict[float, tuple[float, float, float, int, int]] = {}  # see grid

        xs = [w.x0 for w in self.walls] + [r.x0 - t for r in self.rooms]
        xe = [w.x1 for w in self.walls] + [r.x1 + t for r in self.rooms]
        ys = [w.y0 for w in self.walls] + [r.y0 - t for r in self.rooms]
        ye = [w.y1 for w in self.walls] + [r.y1 + t for r in self.rooms]
        self.bounds = Rect(min(xs), max(xe), min(ys), max(ye))  # everything drawn [m]
        cs = self.cell_size
        self.origin = np.array([self.bounds.x0, self.bounds.y0])  # lower-left corner [m]
        self._geometry: tuple[Any, ...] | None = None
        self.shape = (
            math.ceil((self.bounds.y1 - self.bounds.y0) / cs),
            math.ceil((self.bounds.x1 - self.bounds.x0) / cs),
        )  # (rows, cols)
        self._build_rasters()

    # ------------------------------------------------------------------ construction

    def _check_room_spacing(self) -> None:
        t = self.wall_thickness
        for i, a in enumerate(self.rooms):
            for j in range(i):
                b = self.rooms[j]
                gx = max(b.x0 - a.x1, a.x0 - b.x1)
                gy = max(b.y0 - a.y1, a.y0 - b.y1)
                if max(gx, gy) < t - 1e-9:
                    raise ScenarioError(
                        f"map.rooms: rooms '{self.room_names[j]}' and '{self.room_names[i]}' are "
                        f"closer than the wall thickness {t} m (they must not overlap and need "
                        f"room for a wall between them)"
                    )

    def _make_door(self, k: int, names: tuple[str, str], at: float, width: float) -> Door:
        ia, ib = self.room_names.index(names[0]), self.room_names.index(names[1])
        a, b = self.rooms[ia], self.rooms[ib]
        t, half = self.wall_thickness, 0.5 * width
        where = f"map.doors[{k}] ({names[0]}-{names[1]})"
        if b.x0 >= a.x1 or a.x0 >= b.x1:  # side by side in x: vertical wall, `at` is y
            left, right = (a, b) if b.x0 >= a.x1 else (b, a)
            gap, lo, hi = right.x0 - left.x1, max(a.y0, b.y0), min(a.y1, b.y1)
            rect = Rect(left.x1, right.x0, at - half, at + half)
            vertical, axis = True, "y"
        elif b.y0 >= a.y1 or a.y0 >= b.y1:
            low, high = (a, b) if b.y0 >= a.y1 else (b, a)
            gap, lo, hi = high.y0 - low.y1, max(a.x0, b.x0), min(a.x1, b.x1)
            rect = Rect(at - half, at + half, low.y1, high.y0)
            vertical, axis = False, "x"
        else:
            raise ScenarioError(f"{where}: the rooms are not side by side")
        if not t - 1e-9 <= gap <= 2 * t + 1e-9:
            raise ScenarioError(
                f"{where}: the rooms are {gap:.3g} m apart; a door needs the gap "
                f"between them to be one to two wall thicknesses ({t}-{2 * t} m)"
            )
        if at - half < lo - 1e-9 or at + half > hi + 1e-9:
            raise ScenarioError(
                f"{where}: opening {axis}=[{at - half:.3g}, {at + half:.3g}] must "
                f"lie within the shared wall {axis}=[{lo:.3g}, {hi:.3g}]"
            )
        passable = bool(self.room_accessible[ia] and self.room_accessible[ib])
        return Door(ia, ib, rect, vertical, passable)

    def _make_walls(self) -> list[Rect]:
        t = self.wall_thickness
        walls: list[Rect] = []
        for room in self.rooms:
            sides = [  # (fixed span, along-axis interval, is the wall vertical)
                ((room.x0 - t, room.x0), (room.y0 - t, room.y1 + t), True),
                ((room.x1, room.x1 + t), (room.y0 - t, room.y1 + t), True),
                ((room.y0 - t, room.y0), (room.x0, room.x1), False),
                ((room.y1, room.y1 + t), (room.x0, room.x1), False),
            ]
            for (f0, f1), (lo, hi), vertical in sides:
                cuts = []
                for door in self.doors:
                    d = door.rect
                    if vertical == door.vertical:
                        span = (d.x0, d.x1) if vertical else (d.y0, d.y1)
                        if span[0] < f1 - 1e-9 and span[1] > f0 + 1e-9:
                            cuts.append((d.y0, d.y1) if vertical else (d.x0, d.x1))
                for p0, p1 in _subtract_intervals(lo, hi, sorted(cuts)):
                    walls.append(Rect(f0, f1, p0, p1) if vertical else Rect(p0, p1, f0, f1))
        return walls

    def _build_rasters(self) -> None:
        """The point-test tables (free rectangles per cell, fast-path labels) and the rasters
        (valid, accessible, clearance), all read-only: one floor plan serves every env on it."""
        ids = self._free_rect_ids()
        self._cell_ids = ids.reshape(2, -1)
        label = self._fast_path_labels(ids)
        self._cell_label = label.reshape(-1).astype(np.intp)
        self._cell_label16 = label.reshape(-1)  # the same labels, cache-friendly for kernels
        self._cell_blocks = self._block_labels(label)
        # read-only before the first point test: the kernels see one array type
        for table in (
            self._cell_label,
            self._cell_label16,
            self._cell_blocks,
            self._cell_ids,
            self._free_bounds,
        ):
            table.flags.writeable = False
        self._build_region_rasters()

    def _free_rect_ids(self) -> NDArray[np.int16]:
        """(2, rows, cols) int16: up to two free rectangles overlapping each cell with positive
        area, -1 for none; more than two is a :class:`ScenarioError`."""
        rows, cols = self.shape
        cs = self.cell_size
        ids = np.full((2, rows, cols), -1, dtype=np.int16)
        for k, r in enumerate(self.free_rects):
            c0 = max(math.floor((r.x0 - self.origin[0]) / cs + 1e-9), 0)
            c1 = min(math.ceil((r.x1 - self.origin[0]) / cs - 1e-9) - 1, cols - 1)
            r0 = max(math.floor((r.y0 - self.origin[1]) / cs + 1e-9), 0)
            r1 = min(math.ceil((r.y1 - self.origin[1]) / cs - 1e-9) - 1, rows - 1)
            block = ids[:, r0 : r1 + 1, c0 : c1 + 1]
            first_free = block[0] < 0
            second_free = ~first_free & (block[1] < 0)
            if np.any(~first_free & ~second_free):
                raise ScenarioError(
                    "map: more than two free regions meet in one raster cell; "
                    "use a smaller map.cell_size"
                )
            block[1][second_free] = k
            block[0][first_free] = k
        assert len(self.free_rects) < np.iinfo(np.int16).max
        return ids

    def _fast_path_labels(self, ids: NDArray[np.int16]) -> NDArray[np.int16]:
        """(rows, cols) int16: k where the cell lies wholly inside free rectangle k, -1 where it
        touches no free rectangle (wall), -2 where a rectangle edge cuts it (tested exactly per
        point). A raster border that is not wall is a :class:`ScenarioError`."""
        rows, cols = self.shape
        cs = self.cell_size
        interior = np.zeros((rows, cols), dtype=bool)
        for r in self.free_rects:
            c0 = math.ceil((r.x0 - self.origin[0]) / cs - 1e-9)
            c1 = math.floor((r.x1 - self.origin[0]) / cs + 1e-9)  # exclusive
            r0 = math.ceil((r.y0 - self.origin[1]) / cs - 1e-9)
            r1 = math.floor((r.y1 - self.origin[1]) / cs + 1e-9)
            interior[max(r0, 0) : max(r1, 0), max(c0, 0) : max(c1, 0)] = True
        label = np.where(ids[0] < 0, -1, -2).astype(np.int16)
        for edge in (label[0], label[-1], label[:, 0], label[:, -1]):
            if np.any(edge != -1):
                raise ScenarioError("map: the raster border must be wall")
        label[interior & (ids[1] < 0)] = ids[0][interior & (ids[1] < 0)]
        return label

    def _build_region_rasters(self) -> None:
        """``valid``, ``accessible`` (rows, cols) bool at the cell centres, and the valid and
        accessible areas [m²] (``clearance`` waits for its first use)."""
        rows, cols = self.shape
        centres = self.cell_centers().reshape(-1, 2)
        self.valid = self.is_valid(centres).reshape(rows, cols)
        self.accessible = self.is_accessible(centres).reshape(rows, cols)
        # one floor plan is shared by every env on the same map: its rasters are read-only
        for raster in (self.valid, self.accessible, self._free_accessible):
            raster.flags.writeable = False
        self.accessible_area = float(
            sum(r.area for r, ok in zip(self.free_rects, self._free_accessible, strict=True) if ok)
        )
        self.valid_area = float(sum(r.area for r in self.free_rects))

    @functools.cached_property
    def clearance(self) -> NDArray[np.float32]:
        """(rows, cols) float32 [m], read-only: the distance from each cell centre to the
        nearest cell centre robots cannot be at (scipy's exact Euclidean distance transform).

        Computed on first use (the planners'), so that the env alone never imports
        ``scipy.ndimage`` (~0.4 s).
        """
        from scipy import ndimage

        edt = ndimage.distance_transform_edt(self.accessible)
        clearance: NDArray[np.float32] = (edt * self.cell_size).astype(np.float32)
        clearance.flags.writeable = False
        return clearance

    BLOCK = 8  # raster cells per side of a block of the kernels' two-level label lookup

    @classmethod
    def _block_labels(cls, label: NDArray[np.int16]) -> NDArray[np.int16]:
        """(⌈R/8⌉, ⌈C/8⌉) int16: the label all cells of an 8 × 8 block share, -3 if they differ.

        A table ~1/64 of the raster that stays in cache: the compiled point test reads the full
        raster only for the points in mixed blocks (near walls and doors).
        """
        b = cls.BLOCK
        rows, cols = label.shape
        padded = np.pad(label, ((0, -rows % b), (0, -cols % b)), mode="edge")
        tiles = padded.reshape(padded.shape[0] // b, b, padded.shape[1] // b, b)
        first = tiles[:, 0, :, 0]
        uniform = (tiles == first[:, None, :, None]).all(axis=(1, 3))
        return np.where(uniform, first, -3).astype(np.int16)

    # ------------------------------------------------------------------ queries

    def kernel_geometry(self) -> tuple[Any, ...]:
        """The arrays and scalars of the point test, as the compiled kernels take them:
        ``(blocks (⌈R/8⌉, ⌈C/8⌉) int16, label (R·C,) int16, ids (2, R·C) int16, bounds (K, 4)
        [m], ox, oy [m], 1/cell [1/m], rows, cols)`` (see :mod:`acp_env._kernels.env`)."""
        if self._geometry is None:
            self._geometry = (
                self._cell_blocks,
                self._cell_label16,
                self._cell_ids,
                self._free_bounds,
                float(self.origin[0]),
                float(self.origin[1]),
                1.0 / self.cell_size,
                int(self.shape[0]),
                int(self.shape[1]),
            )
        return self._geometry

    def grid(self, cell: float) -> tuple[float, float, float, int, int]:
        """A ``cell``-metre grid over the bounds from the origin: ``(ox, oy [m], 1/cell [1/m],
        columns, rows)``, the columns and rows enough to cover the bounds (built once a size)."""
        found = self._grids.get(cell)
        if found is None:
            n_cols = math.ceil((self.bounds.x1 - self.bounds.x0) / cell)
            n_rows = math.ceil((self.bounds.y1 - self.bounds.y0) / cell)
            ox, oy = float(self.origin[0]), float(self.origin[1])
            found = self._grids[cell] = (ox, oy, 1.0 / cell, n_cols, n_rows)
        return found

    def cell_centers(self) -> FloatArray:
        """(rows, cols, 2) cell centres [m]."""
        rows, cols = self.shape
        xs = self.origin[0] + (np.arange(cols) + 0.5) * self.cell_size
        ys = self.origin[1] + (np.arange(rows) + 0.5) * self.cell_size
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=-1)

    def world_to_cell(self, points: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(rows, cols) indices of the cells holding ``points`` (N, 2), clipped to the raster."""
        pts = np.asarray(points, dtype=np.float64)
        c = ((pts[..., 0] - self.origin[0]) / self.cell_size).astype(np.intp)
        r = ((pts[..., 1] - self.origin[1]) / self.cell_size).astype(np.intp)
        return (np.clip(r, 0, self.shape[0] - 1), np.clip(c, 0, self.shape[1] - 1))

    def free_rect_index(self, points: FloatArray) -> NDArray[np.int64]:
        """Index into ``free_rects`` of a free rectangle holding each point, or -1 (in a wall)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        kernels = env_kernels()
        if kernels is not None:
            index: IntArray = kernels.free_rect_index(
                np.ascontiguousarray(pts), *self.kernel_geometry()
            )
            return index
        rows, cols = self.shape
        inv = 1.0 / self.cell_size
        # Points off the raster (and NaN) clamp onto its border cells, which are walls (-1).
        with np.errstate(invalid="ignore"):
            u = ((pts[:, 0] - self.origin[0]) * inv).astype(np.intp)
            v = ((pts[:, 1] - self.origin[1]) * inv).astype(np.intp)
        np.minimum(np.maximum(u, 0, out=u), cols - 1, out=u)
        np.minimum(np.maximum(v, 0, out=v), rows - 1, out=v)
        flat = v * cols + u
        label = np.take(self._cell_label, flat)
        edge = np.flatnonzero(label == -2)  # cells cut by a rectangle edge: test exactly
        if len(edge):
            x, y, f = pts[edge, 0], pts[edge, 1], flat[edge]
            res = np.full(len(edge), -1, dtype=np.int64)
            for layer in (1, 0):  # layer 0 wins
                k = np.take(self._cell_ids[layer], f).astype(np.int64)
                b = self._free_bounds[np.maximum(k, 0)]
                hit = (k >= 0) & (x >= b[:, 0]) & (x <= b[:, 1]) & (y >= b[:, 2]) & (y <= b[:, 3])
                res[hit] = k[hit]
            label[edge] = res
        return np.asarray(label, dtype=np.int64)

    def rect_accessible(self, rect_index: NDArray[np.int64]) -> BoolArray:
        """(N,) True where a ``free_rect_index`` result is in robot-accessible space."""
        accessible: BoolArray = (rect_index >= 0) & np.take(
            self._free_accessible, np.maximum(rect_index, 0)
        )
        return accessible

    def is_valid(self, points: FloatArray) -> BoolArray:
        """(N,) True where a point is inside some room or door (not in a wall, not outside)."""
        return self.free_rect_index(points) >= 0

    def is_accessible(self, points: FloatArray) -> BoolArray:
        """(N,) True where robots may be: accessible rooms and the doors between them."""
        return self.rect_accessible(self.free_rect_index(points))

    def room_of(self, points: FloatArray) -> NDArray[np.int64]:
        """(N,) room index of each point, -1 in a doorway or a wall."""
        k = self.free_rect_index(points)
        return np.where(k >= 0, self._free_room[np.maximum(k, 0)], -1)

    def clearance_at(self, points: FloatArray) -> NDArray[np.float32]:
        """(N,) distance [m] from each point's cell to the nearest place robots cannot be."""
        r, c = self.world_to_cell(points)
        return np.asarray(self.clearance[r, c], dtype=np.float32)

    def segments_free(
        self,
        starts: FloatArray,
        ends: FloatArray,
        spacing: float | None = None,
        assume_valid_starts: bool = False,
    ) -> BoolArray:
        """(N,) True where the segment start→end stays in free space (crosses no wall).

        Both ends are tested exactly; points in between every ``spacing`` (default half the wall
        thickness, so no wall can be crossed between two samples). Segments shorter than the wall
        thickness can only clip a door jamb, never cross a wall, so they need no inner samples.
        ``assume_valid_starts`` skips the test of the starts (particles are always valid).
        """
        starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
        ends = np.asarray(ends, dtype=np.float64).reshape(-1, 2)
        ok = (
            self.is_valid(ends)
            if assume_valid_starts
            else (self.is_valid(ends) & self.is_valid(starts))
        )
        return self.inner_free(starts, ends, ok, spacing)

    def inner_free(
        self,
        starts: FloatArray,
        ends: FloatArray,
        ok: BoolArray,
        spacing: float | None = None,
        same_rect: BoolArray | None = None,
    ) -> BoolArray:
        """``ok`` (N,) with the segments whose inner samples hit a wall set to False (in place).

        ``same_rect`` (N,) marks segments known to start and end in one free rectangle: they are
        free (rectangles are convex) and need no inner samples.
        """
        step = spacing if spacing is not None else 0.5 * self.wall_thickness
        delta = ends - starts
        length2 = delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1]
        candidates = ok & (length2 >= self.wall_thickness**2)
        if same_rect is not None:
            candidates &= ~same_rect
        long = np.flatnonzero(candidates)
        if len(long):
            n_inner = math.ceil(math.sqrt(float(length2[long].max())) / step)
            fractions = np.arange(1, n_inner) / n_inner
            pts = starts[long, None, :] + fractions[None, :, None] * delta[long, None, :]
            inner = self.is_valid(pts.reshape(-1, 2)).reshape(len(long), -1)
            ok[long] = inner.all(axis=1)
        return ok

    def sample_free(
        self,
        n: int,
        rng: np.random.Generator,
        accessible_only: bool = False,
    ) -> FloatArray:
        """(n, 2) points uniform over free space (or the accessible part) [m].

        Draws ``rng.random(3 n)``: what ``rng.choice(K, n, p=areas)`` (the rectangle of each
        point) followed by ``rng.random((n, 2))`` (its place in the rectangle) draw, in one call.
        """
        u = rng.random(3 * n)
        return self.free_points(u[:n], u[n:].reshape(n, 2), accessible_only)

    def free_points(
        self, picks: FloatArray, offsets: FloatArray, accessible_only: bool = False
    ) -> FloatArray:
        """(n, 2) points [m] of free space (or its accessible part) from uniforms in [0, 1):
        ``picks`` (n,) chooses each point's rectangle with probability proportional to its
        area (as ``Generator.choice`` does with ``p``), ``offsets`` (n, 2) its place in it."""
        idx, cumulative = self.area_cdf(accessible_only)
        bb = self._free_bounds[idx[cumulative.searchsorted(picks, side="right")]]
        return np.stack(
            [
                bb[:, 0] + offsets[:, 0] * (bb[:, 1] - bb[:, 0]),
                bb[:, 2] + offsets[:, 1] * (bb[:, 3] - bb[:, 2]),
            ],
            axis=1,
        )

    def area_cdf(self, accessible_only: bool) -> tuple[IntArray, FloatArray]:
        """The free rectangles :meth:`free_points` draws from and their cumulative area shares,
        normalised as ``Generator.choice`` normalises ``p`` (computed once per floor plan)."""
        cached = self._area_cdfs.get(accessible_only)
        if cached is None:
            sel = self._free_accessible if accessible_only else np.ones(len(self.free_rects), bool)
            idx = np.flatnonzero(sel)
            b = self._free_bounds[idx]
            areas = (b[:, 1] - b[:, 0]) * (b[:, 3] - b[:, 2])
            cumulative = choice_cdf(areas / areas.sum())
            for table in (idx, cumulative):
                table.flags.writeable = False
            cached = self._area_cdfs[accessible_only] = (idx, cumulative)
        return cached


def choice_cdf(probabilities: FloatArray) -> FloatArray:
    """(M,) the cumulative sum of ``probabilities`` (M,) normalised to end at 1: the table
    ``Generator.choice(M, p=probabilities)`` searches with its uniform draws
    (``searchsorted(cdf, u, side="right")`` picks what ``choice`` picks)."""
    cdf = np.cumsum(probabilities)
    cdf /= cdf[-1]
    return cdf
