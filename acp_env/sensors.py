"""The RFID reader: an isotropic detection model with false-negative and false-positive rates.

``p(d) = ½·erfc((d − r50) / (√2·spread))`` for ``d < max_range`` and 0 beyond — the paper's Fig. 4
(2×2 m image: r50 ≈ 0.64 m, spread ≈ 0.20 m, p ≈ 0.03 at 1 m). With rates ``fn`` and ``fp``::

    P(z = True | target at x) = fp + (1 − fp − fn) · p(|x − robot|)

With ``occlusion`` a wall between reader and tag drops ``p`` to 0 (the reading is then a false
positive at rate ``fp`` or nothing). Every function is vectorised over points.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_env.backend import env_kernels
from acp_env.config import SensorConfig
from acp_env.maps import FloorPlan

__all__ = ["RFIDSensor"]

FloatArray = NDArray[np.float64]

# geometry of a one-cell all-wall plan, for kernels called without a floor plan (never read)
_NO_GEOMETRY: tuple[Any, ...] = (
    1.0,
    np.full((1, 1), -1, np.int16),
    np.full(1, -1, np.int16),
    np.full((2, 1), -1, np.int16),
    np.zeros((1, 4)),
    0.0,
    0.0,
    1.0,
    1,
    1,
)


def erfc(x: FloatArray) -> FloatArray:
    """``scipy.special.erfc`` (imported on first use: the numba backend's kernels carry their
    own port of it, so the env never imports ``scipy.special``, ~0.3 s)."""
    from scipy.special import erfc as scipy_erfc

    result: FloatArray = scipy_erfc(x)
    return result


class RFIDSensor:
    """Detection model of one RFID reader; the same model for every robot."""

    def __init__(self, config: SensorConfig, floorplan: FloorPlan | None = None) -> None:
        self.config = config
        self.r50 = config.r50  # [m]
        self.spread = config.spread  # [m]
        self.max_range = config.max_range  # [m]
        self.fn = config.fn
        self.fp = config.fp
        self.occlusion = config.occlusion
        self.floorplan = floorplan
        if self.occlusion and floorplan is None:
            raise ValueError("RFIDSensor: occlusion=True needs the floorplan")
        self._scale = 1.0 / (math.sqrt(2.0) * self.spread)
        self._gain = 1.0 - self.fp - self.fn
        with np.errstate(divide="ignore"):  # numpy's log, as the reference computes it
            self._log_rest = np.log(np.array([1.0 - self.fp, self.fp]))
        self._log_rest.flags.writeable = False
        self._model: tuple[Any, ...] | None = None  # see kernel_model

    def _geometry(self) -> tuple[Any, ...]:
        """``(wall_thickness², *FloorPlan.kernel_geometry())`` (a dummy one-cell plan without a
        floor plan: it is only read with occlusion, which needs the floor plan)."""
        if self.floorplan is None:
            return _NO_GEOMETRY
        return (self.floorplan.wall_thickness**2, *self.floorplan.kernel_geometry())

    def kernel_model(self, floorplan: FloorPlan | None = None) -> tuple[Any, ...]:
        """The reader's model as the compiled kernels take it after the range: ``(r50 [m],
        1/(√2 spread) [1/m], fp, 1 − fp − fn, occlusion, wall_thickness² [m²],
        *FloorPlan.kernel_geometry())``, on ``floorplan`` (default: the reader's own, a dummy
        one-cell plan without one; built once)."""
        if floorplan is not None and floorplan is not self.floorplan:
            geometry = (floorplan.wall_thickness**2, *floorplan.kernel_geometry())
            return (*self._reader_model(), *geometry)
        if self._model is None:
            self._model = (*self._reader_model(), *self._geometry())
        return self._model

    def _reader_model(self) -> tuple[float, float, float, float, bool]:
        """The first five entries of :meth:`kernel_model`: the reader without the floor plan."""
        return (self.r50, self._scale, self.fp, self._gain, bool(self.occlusion))

    def profile(self, distances: FloatArray) -> FloatArray:
        """p(d) of the ideal reader, (N,) in [0, 1]; 0 from ``max_range`` on."""
        d = np.asarray(distances, dtype=np.float64)
        return np.where(d < self.max_range, 0.5 * erfc((d - self.r50) * self._scale), 0.0)

    def line_of_sight(self, starts: FloatArray, ends: FloatArray) -> NDArray[np.bool_]:
        """(n,) True where no wall stands between ``starts`` and ``ends`` (n, 2) [m].

        A pair inside one free rectangle sees each other (rectangles are convex); only the other
        pairs are sampled along the segment.
        """
        assert self.floorplan is not None
        fp = self.floorplan
        a, b = fp.free_rect_index(starts), fp.free_rect_index(ends)
        same = (a == b) & (a >= 0)
        ok = (a >= 0) & (b >= 0)
        return fp.inner_free(starts, ends, ok, spacing=0.1, same_rect=same)

    def _visible(self, robot_xy: FloatArray, points: FloatArray) -> NDArray[np.bool_]:
        """:meth:`line_of_sight` from one reader at ``robot_xy`` (2,) to ``points`` (n, 2): the
        same answer, with the reader's free rectangle looked up once."""
        assert self.floorplan is not None
        fp = self.floorplan
        a = int(fp.free_rect_index(np.reshape(robot_xy, (1, 2)))[0])
        b = fp.free_rect_index(points)
        if a < 0:
            return np.zeros(len(b), dtype=bool)
        starts = np.broadcast_to(np.reshape(robot_xy, (1, 2)), (len(b), 2))
        return fp.inner_free(starts, points, b >= 0, spacing=0.1, same_rect=b == a)

    def detection_probability(self, robot_xy: FloatArray, points: FloatArray) -> FloatArray:
        """P(z=True | target at each point) for a reader at ``robot_xy`` (2,); points (N, 2) [m].

        Only points within ``max_range`` are evaluated (the rest get ``fp``).
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        rxy = np.asarray(robot_xy, dtype=np.float64).reshape(2)
        out = np.full(len(pts), self.fp)
        near, dist = self.in_range(rxy, pts)
        if len(near):
            p = self.profile(dist)
            if self.occlusion:
                p = p * self._visible(rxy, pts[near])
            out[near] = self.fp + (1.0 - self.fp - self.fn) * p
        return out

    def in_range(
        self, robot_xy: FloatArray, points: FloatArray
    ) -> tuple[NDArray[np.intp], FloatArray]:
        """Indices of the points closer than ``max_range`` to ``robot_xy`` and their distances."""
        dx = points[:, 0] - robot_xy[0]
        dy = points[:, 1] - robot_xy[1]
        r = self.max_range
        box = np.flatnonzero((np.abs(dx) < r) & (np.abs(dy) < r))
        d = np.hypot(dx[box], dy[box])
        keep = d < r
        return box[keep], d[keep]

    def in_range_many(
        self,
        robot_xy: FloatArray,
        points: FloatArray,
    ) -> list[tuple[NDArray[np.intp], FloatArray]]:
        """``in_range`` for each of ``robot_xy`` (m, 2), culling all robots in one pass."""
        r2 = self.max_range**2
        dx = points[None, :, 0] - robot_xy[:, 0, None]
        dy = points[None, :, 1] - robot_xy[:, 1, None]
        d2 = dx * dx
        d2 += dy * dy
        out = []
        for i, row in enumerate(d2 < r2):
            near = np.flatnonzero(row)
            out.append((near, np.sqrt(np.take(d2[i], near))))
        return out

    def log_likelihood_at(
        self, distances: FloatArray, reading: bool, robot_xy: FloatArray, points: FloatArray
    ) -> tuple[FloatArray, float]:
        """Log-likelihood of ``reading`` for in-range hypotheses ``points`` at ``distances``.

        Returns ``(values, rest)``: ``values`` (n,) for these points and ``rest``, the value for
        every target out of range (``log fp`` for a positive reading, ``log(1 - fp)`` else).
        """
        p_det = self.profile(distances)
        if self.occlusion and len(points):
            p_det = p_det * self._visible(robot_xy, points)
        p_true = self.fp + (1.0 - self.fp - self.fn) * p_det
        values, rest = (p_true, self.fp) if reading else (1.0 - p_true, 1.0 - self.fp)
        with np.errstate(divide="ignore"):
            return np.log(values), (math.log(rest) if rest > 0 else -math.inf)

    def log_likelihood(
        self,
        robot_xy: FloatArray,
        points: FloatArray,
        reading: bool,
    ) -> tuple[NDArray[np.intp], FloatArray, float]:
        """Log-likelihood of ``reading`` for target hypotheses ``points``, culled to the range.

        Returns ``(indices, values, rest)``: the log-likelihood is ``values`` at ``indices`` and
        ``rest`` (the value for a target out of range) everywhere else.
        """
        rxy = np.asarray(robot_xy, dtype=np.float64).reshape(2)
        near, dist = self.in_range(rxy, points)
        values, rest = self.log_likelihood_at(dist, reading, rxy, points[near])
        return near, values, rest

    def log_likelihood_many(
        self, robot_xy: FloatArray, readings: NDArray[np.bool_], points: FloatArray
    ) -> FloatArray:
        """(N,) summed log-likelihood of every robot's reading for target hypotheses ``points``.

        robot_xy (m, 2) [m], readings (m,) bool, points (N, 2) [m]. All robots are culled in one
        pass; only (robot, point) pairs within ``max_range`` are evaluated. A value is ``-inf``
        where a reading is impossible (a positive reading out of range with ``fp = 0``).
        """
        if env_kernels() is not None:
            prior = np.zeros(len(points))
            prior.flags.writeable = False  # as the filter's log-weights: one compiled version
            return self.log_posterior(prior, points, robot_xy, readings)
        n = len(points)
        r2 = self.max_range**2
        dx = points[None, :, 0] - robot_xy[:, 0, None]
        dy = points[None, :, 1] - robot_xy[:, 1, None]
        d2 = dx * dx
        d2 += dy * dy
        robot, point = np.nonzero(d2 < r2)
        p_det = 0.5 * erfc((np.sqrt(d2[robot, point]) - self.r50) * self._scale)
        if self.occlusion and len(point):
            p_det = p_det * self.line_of_sight(robot_xy[robot], points[point])
        p_true = self.fp + (1.0 - self.fp - self.fn) * p_det
        z = np.asarray(readings, dtype=bool)
        positive = z[robot]
        with np.errstate(divide="ignore"):
            values = np.log(np.where(positive, p_true, 1.0 - p_true))
        rest_per_robot = np.where(z, self.fp, 1.0 - self.fp)  # likelihood out of range
        impossible = rest_per_robot <= 0.0
        with np.errstate(divide="ignore"):
            log_rest = np.log(rest_per_robot)
        finite_rest = np.where(impossible, 0.0, log_rest)
        total = np.bincount(point, weights=values - finite_rest[robot], minlength=n).astype(
            np.float64, copy=False
        )  # int64 when no pair is in range
        total += finite_rest.sum()
        for i in np.flatnonzero(impossible):  # out of this robot's range is ruled out
            seen = np.zeros(n, dtype=bool)
            seen[point[robot == i]] = True
            total[~seen] = -math.inf
        return total

    def log_posterior(
        self,
        prior: FloatArray,
        points: FloatArray,
        robot_xy: FloatArray,
        readings: NDArray[np.bool_],
    ) -> FloatArray:
        """(N,) ``prior`` + :meth:`log_likelihood_many`, with the compiled kernels.

        The pairs' likelihoods come from a kernel, their ``log`` from numpy (so that the values
        are numpy's to the last bit), the sums from a second kernel in the reference's order.
        """
        kernels = env_kernels()
        assert kernels is not None, "log_posterior needs the numba backend"
        z = np.ascontiguousarray(readings, dtype=np.bool_)
        robot, point, likelihood = kernels.likelihood_pairs(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(robot_xy, dtype=np.float64).reshape(-1, 2),
            z,
            self.max_range**2,
            *self.kernel_model(),
        )
        with np.errstate(divide="ignore"):
            values = np.log(likelihood)
        total: FloatArray = kernels.sum_log_likelihood(
            prior, robot, point, values, z, self.fp, self._log_rest
        )
        return total

    def sample_many(
        self, robot_xy: FloatArray, target_xy: FloatArray, uniforms: FloatArray
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """Every robot's reading of the true target, given one U[0, 1) draw per robot.

        robot_xy (m, 2) [m], target_xy (2,) [m], uniforms (m,) (``rng.random(m)`` draws what
        ``m`` calls of :meth:`sample` draw). Returns ``(readings, true_detections)``, (m,) bool.
        """
        xy = np.ascontiguousarray(robot_xy, dtype=np.float64).reshape(-1, 2)
        u = np.asarray(uniforms, dtype=np.float64).reshape(-1)
        if len(u) != len(xy):
            raise ValueError(f"sample_many: {len(xy)} robot positions but {len(u)} uniforms")
        kernels = env_kernels()
        if kernels is not None:
            result: tuple[NDArray[np.bool_], NDArray[np.bool_]] = kernels.sample_readings(
                xy,
                float(target_xy[0]),
                float(target_xy[1]),
                u,
                self.max_range,
                *self.kernel_model(),
            )
            return result
        readings = np.zeros(len(xy), dtype=bool)
        detections = np.zeros(len(xy), dtype=bool)
        for i in range(len(xy)):
            readings[i], detections[i] = self._reading(xy[i], target_xy, float(u[i]))
        return readings, detections

    def sample(
        self, robot_xy: FloatArray, target_xy: FloatArray, rng: np.random.Generator
    ) -> tuple[bool, bool]:
        """Draw one reading for the true target; returns ``(reading, true_detection)``.

        A true detection is a positive reading caused by the tag (not a false positive).
        """
        return self._reading(robot_xy, target_xy, rng.random())

    def _reading(self, robot_xy: FloatArray, target_xy: FloatArray, u: float) -> tuple[bool, bool]:
        """The numpy reference of one reading with the uniform draw ``u``."""
        rx, ry = float(robot_xy[0]), float(robot_xy[1])
        tx, ty = float(target_xy[0]), float(target_xy[1])
        d = math.hypot(tx - rx, ty - ry)
        p = 0.5 * math.erfc((d - self.r50) * self._scale) if d < self.max_range else 0.0
        if (
            self.occlusion
            and p > 0
            and not self._visible(np.array([rx, ry]), np.array([[tx, ty]]))[0]
        ):
            p = 0.0
        p_tag = (1.0 - self.fp - self.fn) * p
        return bool(u < p_tag + self.fp), bool(u < p_tag)
