"""The shared particle filter of the paper (III-A) and the entropy bound of its eq. 2.

Contract and shapes:

* ``positions``: (N, 2) float64 [m], always inside free space (``FloorPlan.is_valid``).
* ``log_weights``: (N,) float64, normalised in log space with the max-subtraction trick;
  ``weights`` = ``exp(log_weights)`` sums to 1 and is never NaN.
* ``predict(rng)``: random walk, N(0, σ²) per axis per PF step; a move whose segment crosses a
  wall (or ends outside free space) is rejected and the particle stays.
* ``update(robot_xy (m, 2), readings (m,), sensor)``: Bayes' rule with every robot's reading.
  Each sensor only touches the particles within its range (the rest share one likelihood).
* ``resample(rng)``: systematic resampling, at every iteration (the paper) or when the
  effective sample size falls below a threshold.
* Collapse (every weight zero, e.g. a positive reading where no particle is) is detected and
  recovered: the particles are redrawn uniformly and the reading applied to them; if that also
  collapses the reading is skipped. ``last_collapse`` says what happened at the last update.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from acp_env.backend import env_kernels
from acp_env.config import FilterConfig
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = ["ParticleFilter", "entropy_upper_bound", "systematic_resample"]

FloatArray = NDArray[np.float64]


def entropy_upper_bound(weights: FloatArray, sigma: float) -> float:
    """Paper eq. 2: ``H ≤ Σ w_j (−log w_j + ½ log((2πe)² σ⁴))`` [nats].

    ``weights`` (N,) need not be normalised (they are); zero weights contribute nothing.
    Equals the Shannon entropy of the weights plus ``log(2πeσ²)``.
    """
    w = np.asarray(weights, dtype=np.float64)
    total = w.sum()
    if not total > 0:
        raise ValueError("entropy_upper_bound: weights must have a positive sum")
    w = w / total
    nz = w[w > 0]
    return float(-(nz * np.log(nz)).sum() + math.log(2.0 * math.pi * math.e * sigma**2))


def systematic_resample(weights: FloatArray, rng: np.random.Generator) -> NDArray[np.intp]:
    """(N,) indices drawn by systematic resampling of normalised ``weights`` (N,), in O(N).

    Probes ``(u + j) / N``, ``u ~ U[0, 1)``; particle i receives every probe in
    ``[c_{i-1}, c_i)`` of the cumulative weights, i.e. ``ceil(N c_i − u) − ceil(N c_{i-1} − u)``
    copies (the same indices as a ``searchsorted`` of the probes, without the sort cost).
    """
    n = len(weights)
    cumulative = np.cumsum(weights)
    # round-off leaves the sum a little off 1: rescale it to end at exactly 1, so no probe indexes
    # past the end or lands on a trailing particle of zero weight
    cumulative /= cumulative[-1]
    u = rng.random()
    edges = np.ceil(cumulative * n - u)
    np.clip(edges, 0, n, out=edges)
    counts = np.diff(edges, prepend=0.0).astype(np.intp)
    return np.repeat(np.arange(n), counts)


class ParticleFilter:
    """The shared belief over the target position: N weighted particles in the floor plan.

    Made from a scenario's ``filter`` block by :meth:`from_config` (the env, the planners'
    private filters and the benchmarks all go through it); the constructor is for tests and
    custom set-ups.
    """

    @classmethod
    def from_config(
        cls,
        *,
        config: FilterConfig,
        floorplan: FloorPlan,
        rng: np.random.Generator | int,
    ) -> ParticleFilter:
        """The filter a scenario's validated ``filter`` block describes (N, σ, resampling),
        uniform over the free cells of ``floorplan``, drawn with ``rng``."""
        if not isinstance(config, FilterConfig):
            raise TypeError(
                "ParticleFilter.from_config: config must be a FilterConfig (a scenario's "
                f"`filter` block, e.g. load_scenario(...).filter), got {type(config).__name__}"
            )
        return cls(
            floorplan,
            config.n_particles,
            config.sigma,
            rng,
            config.resample,
            config.ess_threshold,
        )

    def __init__(
        self,
        floorplan: FloorPlan,
        n_particles: int = 1000,
        sigma: float = 0.15,
        rng: np.random.Generator | int | None = None,
        resample: Literal["always", "ess"] = "always",
        ess_threshold: float = 0.5,
    ) -> None:
        if n_particles < 1:
            raise ValueError(f"n_particles must be >= 1, got {n_particles}")
        if not sigma > 0:
            raise ValueError(f"sigma must be > 0 [m], got {sigma}")
        self.floorplan = floorplan
        self.n_particles = int(n_particles)
        self.sigma = float(sigma)  # random-walk std per PF step [m]
        self.resample_mode = resample
        self.ess_threshold = ess_threshold
        self.last_collapse: str | None = None  # None | "reinit" | "skip"
        self.n_collapses = 0
        if rng is None:
            raise ValueError(
                "ParticleFilter needs rng: a numpy Generator or an int seed for the "
                "initial particles (there is no hidden or unseeded generator)"
            )
        if not isinstance(rng, np.random.Generator):
            rng = np.random.default_rng(rng)
        self.positions: FloatArray = floorplan.sample_free(self.n_particles, rng)
        self._store_uniform()
        self._rects = floorplan.free_rect_index(self.positions)  # free rectangle per particle

    # ---------------------------------------------------------------- state

    @property
    def log_weights(self) -> FloatArray:
        """(N,) normalised log-weights (read-only view; use ``set_particles`` to change)."""
        return self._log_weights

    @property
    def weights(self) -> FloatArray:
        """(N,) normalised weights (read-only view)."""
        return self._weights

    def _store(self, log_w: FloatArray, w: FloatArray | None = None) -> None:
        self._log_weights = log_w
        self._weights = np.exp(log_w) if w is None else w
        self._log_weights.flags.writeable = False
        self._weights.flags.writeable = False

    def set_particles(self, positions: FloatArray, weights: FloatArray | None = None) -> None:
        """Replace the particle set (tests, custom priors: paper II, input 4)."""
        pos = np.array(positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) < 1:
            raise ValueError(f"positions must be (N, 2) with N >= 1, got shape {pos.shape}")
        if not np.all(self.floorplan.is_valid(pos)):
            bad = np.flatnonzero(~self.floorplan.is_valid(pos))
            raise ValueError(
                f"positions {bad[:5].tolist()} are not in free space (in a wall or "
                "outside every room)"
            )
        if weights is None:
            w = np.full(len(pos), 1.0 / len(pos))
        else:
            w = np.array(weights, dtype=np.float64)
            if (
                w.shape != (len(pos),)
                or not np.all(np.isfinite(w))
                or np.any(w < 0)
                or not w.sum() > 0
            ):
                raise ValueError(f"weights must be ({len(pos)},) finite, >= 0, with a positive sum")
        self.positions = pos
        self.n_particles = len(pos)
        self._rects = self.floorplan.free_rect_index(pos)
        with np.errstate(divide="ignore"):
            self._set_log_weights(np.log(w))

    def _set_log_weights(self, log_w: FloatArray) -> None:
        self._normalise_shifted(log_w - log_w.max())

    def _normalise_shifted(self, shifted: FloatArray) -> None:
        """Store the weights for log-weights ``shifted`` whose max is 0 (numpy's exp)."""
        w = np.exp(shifted)
        total = w.sum()
        w /= total
        self._store(shifted - math.log(total), w)

    def _store_uniform(self) -> None:
        n = self.n_particles
        uniform = getattr(self, "_uniform", None)
        if uniform is None or len(uniform[0]) != n:
            # read-only, so one pair of arrays serves every resampling at this N
            self._uniform = (np.full(n, -math.log(n)), np.full(n, 1.0 / n))
            self._store(*self._uniform)
            return
        self._log_weights, self._weights = self._uniform

    # ---------------------------------------------------------------- the filter

    def predict(self, rng: np.random.Generator) -> None:
        """Random walk with σ per axis; moves that cross a wall are rejected (particle stays)."""
        proposals = rng.standard_normal(self.positions.shape)
        kernels = env_kernels()
        if kernels is not None:
            fp = self.floorplan
            kernels.pf_predict(
                self.positions,
                self._rects,
                proposals,
                self.sigma,
                fp.wall_thickness**2,
                0.5 * fp.wall_thickness,
                *fp.kernel_geometry(),
            )
            return
        proposals *= self.sigma
        proposals += self.positions
        rects = self.floorplan.free_rect_index(proposals)
        ok = self.floorplan.inner_free(
            self.positions, proposals, rects >= 0, same_rect=rects == self._rects
        )
        np.copyto(self.positions, proposals, where=ok[:, None])
        np.copyto(self._rects, rects, where=ok)

    def _log_likelihood(
        self,
        positions: FloatArray,
        robot_xy: FloatArray,
        readings: NDArray[np.bool_],
        sensor: RFIDSensor,
    ) -> FloatArray:
        """(N,) summed log-likelihood of every robot's reading; sensors touch only their range."""
        return sensor.log_likelihood_many(robot_xy, readings, positions)

    def update(
        self,
        robot_xy: FloatArray,
        readings: NDArray[np.bool_] | list[bool],
        sensor: RFIDSensor,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Bayes' rule with every robot's reading: robot_xy (m, 2) [m], readings (m,) bool."""
        xy = np.asarray(robot_xy, dtype=np.float64).reshape(-1, 2)
        z = np.asarray(readings, dtype=bool).reshape(-1)
        if len(xy) != len(z):
            raise ValueError(f"update: {len(xy)} robot positions but {len(z)} readings")
        self.last_collapse = None
        kernels = env_kernels()
        if kernels is not None:
            total = sensor.log_posterior(self._log_weights, self.positions, xy, z)
            finite, shifted = kernels.shift_by_max(total)
            if finite:
                self._normalise_shifted(shifted)
                return
        else:
            log_w = self.log_weights + self._log_likelihood(self.positions, xy, z, sensor)
            if np.isfinite(log_w.max()):
                self._set_log_weights(log_w)
                return
        self._recover(xy, z, sensor, rng)

    def _recover(
        self,
        xy: FloatArray,
        z: NDArray[np.bool_],
        sensor: RFIDSensor,
        rng: np.random.Generator | None,
    ) -> None:
        """Collapse: no particle explains the readings. Redraw uniformly, else skip them."""
        self.n_collapses += 1
        if rng is not None:
            fresh = self.floorplan.sample_free(self.n_particles, rng)
            log_w = self._log_likelihood(fresh, xy, z, sensor)
            if np.isfinite(log_w.max()):
                self.positions = fresh
                self._rects = self.floorplan.free_rect_index(fresh)
                self._set_log_weights(log_w)
                self.last_collapse = "reinit"
                return
        self.last_collapse = "skip"  # keep the prior: the readings contradict every hypothesis

    def effective_sample_size(self) -> float:
        w = self.weights
        return float(1.0 / np.dot(w, w))

    def resample(self, rng: np.random.Generator) -> bool:
        """Systematic resampling; returns True if it resampled (mode ``ess`` may not)."""
        if (
            self.resample_mode == "ess"
            and self.effective_sample_size() >= self.ess_threshold * self.n_particles
        ):
            return False
        kernels = env_kernels()
        if kernels is not None:
            self.positions, self._rects = kernels.pf_resample(
                self.positions, self._rects, self.weights, rng.random()
            )
        else:
            idx = systematic_resample(self.weights, rng)
            self.positions = np.take(self.positions, idx, axis=0)
            self._rects = np.take(self._rects, idx)
        self._store_uniform()
        return True

    def step(
        self,
        robot_xy: FloatArray,
        readings: NDArray[np.bool_],
        sensor: RFIDSensor,
        rng: np.random.Generator,
    ) -> None:
        """One PF iteration: predict → update (all robots) → resample."""
        kernels = env_kernels()
        if kernels is not None and self._fusable(sensor):
            self._step_compiled(kernels, robot_xy, readings, sensor, rng)
            return
        self.predict(rng)
        self.update(robot_xy, readings, sensor, rng)
        self.resample(rng)

    def _fusable(self, sensor: RFIDSensor) -> bool:
        """The fused step computes exactly predict → update → resample: not if a subclass
        overrides one of them (or the sensor its likelihood), or the sensor has another map."""
        cls = type(self)
        return (
            sensor.floorplan in (None, self.floorplan)
            and cls.predict is ParticleFilter.predict
            and cls.update is ParticleFilter.update
            and cls.resample is ParticleFilter.resample
            and cls._log_likelihood is ParticleFilter._log_likelihood
            and type(sensor).log_likelihood_many is RFIDSensor.log_likelihood_many
        )

    def _step_compiled(
        self,
        kernels: ModuleType,
        robot_xy: FloatArray,
        readings: NDArray[np.bool_],
        sensor: RFIDSensor,
        rng: np.random.Generator,
    ) -> None:
        """:meth:`step` compiled: one kernel (``pf_step``) when ``rng`` is numpy's PCG64 and
        numpy's ``log``/``exp`` are the C library's on this CPU (:func:`libm_is_numpys`),
        otherwise three (predict + in-range pairs, posterior + its max, normalisation +
        resampling) with numpy's ``log``/``exp`` and draws between them. The collapse recovery
        and the ``ess`` resampling rule stay in Python. The same draws from ``rng`` in the same
        order, the same results."""
        xy = np.ascontiguousarray(robot_xy, dtype=np.float64).reshape(-1, 2)
        z = np.ascontiguousarray(readings, dtype=np.bool_).reshape(-1)
        if len(xy) != len(z):
            raise ValueError(f"update: {len(xy)} robot positions but {len(z)} readings")
        fp = self.floorplan
        model = sensor.kernel_model(fp)  # the reader's model on the filter's floor plan
        moves = (self.sigma, 0.5 * fp.wall_thickness, xy, z, sensor.max_range**2, *model)
        always = self.resample_mode == "always"  # then the weights are only resampled
        self.last_collapse = None
        words = kernels.words_of(rng)  # a view of rng's PCG64 state, or None
        if words is not None and kernels.libm_is_numpys():
            state = (self.positions, self._rects, self._log_weights, words, always)
            step = kernels.pf_step(*state, *moves, sensor._log_rest)
        else:
            step = self._three_kernel_step(kernels, words, moves, z, sensor, always, rng)
        finite, resampled, positions, rects, log_w = step
        if resampled:
            self.positions, self._rects = positions, rects
            self._store_uniform()
            return
        if finite:
            self._normalise_shifted(log_w)
        else:
            self._recover(xy, z, sensor, rng)
        self.resample(rng)

    def _three_kernel_step(
        self,
        kernels: ModuleType,
        words: NDArray[np.uint64] | None,
        moves: tuple[Any, ...],
        z: NDArray[np.bool_],
        sensor: RFIDSensor,
        always: bool,
        rng: np.random.Generator,
    ) -> tuple[bool, bool, FloatArray, NDArray[np.int64], FloatArray]:
        """``pf_step``'s result from three kernels with numpy's ``log``/``exp`` (and numpy's
        normals when ``rng`` has no PCG64 view ``words``) between them; ``moves`` are the
        predict-and-pairs kernel's arguments after the particles' (``z`` the readings among
        them)."""
        normals = (
            rng.standard_normal(self.positions.shape)
            if words is None
            else kernels.standard_normal(words, self.positions.size).reshape(-1, 2)
        )
        robot, point, likelihood = kernels.pf_predict_pairs(
            self.positions, self._rects, normals, *moves
        )
        if likelihood.all():  # the common case, without errstate's cost
            values = np.log(likelihood)
        else:  # an impossible reading somewhere (fp = 0 or fn = 0): log 0 = -inf
            with np.errstate(divide="ignore"):
                values = np.log(likelihood)
        finite, log_w, distinct, slot = kernels.pf_posterior(
            self._log_weights, robot, point, values, z, sensor.fp, sensor._log_rest
        )
        if not (finite and always):
            return finite, False, self.positions, self._rects, log_w
        positions, rects = kernels.pf_normalise_resample(
            self.positions, self._rects, np.exp(distinct), slot, rng.random()
        )
        return True, True, positions, rects, log_w

    # ---------------------------------------------------------------- summaries

    def entropy(self) -> float:
        """Paper eq. 2 for the current weights [nats]."""
        return entropy_upper_bound(self.weights, self.sigma)

    def mass_in(self, mask: NDArray[np.bool_]) -> float:
        """Belief mass of the particles selected by ``mask`` (N,) bool."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self.n_particles,):
            raise ValueError(f"mass_in: mask must be ({self.n_particles},) bool, got {m.shape}")
        return float(self.weights[m].sum())

    def accessible_mass(self) -> float:
        """Belief mass where robots can go (the paper's "clear" criterion)."""
        kernels = env_kernels()
        if kernels is not None:
            return float(
                kernels.accessible_mass(self.weights, self._rects, self.floorplan._free_accessible)
            )
        return float(self.weights[self.floorplan.rect_accessible(self._rects)].sum())

    def mean(self) -> FloatArray:
        """(2,) weighted mean position [m]."""
        return np.asarray(self.weights @ self.positions)

    def spatial_entropy(self, cell: float = 1.0) -> float:
        """Entropy [nats] of the belief binned on a ``cell``-metre grid, plus log(cell area).

        Unlike eq. 2 (constant right after resampling), this falls as the particles gather, so it
        measures what the team has learned so far; it is the reward's entropy term.
        """
        kernels = env_kernels()
        grid = self.floorplan.grid(cell)
        if kernels is not None:
            mass = kernels.grid_masses(self.positions, self.weights, *grid)
        else:
            ox, oy, inv, n_cols, n_rows = grid
            rel = (self.positions - (ox, oy)) * inv
            c = np.minimum(rel[:, 0].astype(np.intp), n_cols - 1)  # particles are inside the map
            r = np.minimum(rel[:, 1].astype(np.intp), n_rows - 1)
            mass = np.bincount(r * n_cols + c, weights=self.weights, minlength=n_rows * n_cols)
            mass = mass[mass > 0]
        return _cell_entropy(mass, cell)

    def summaries(self, cell: float = 1.0) -> tuple[float, float]:
        """``(accessible_mass(), spatial_entropy(cell))``, in one kernel call under numba."""
        kernels = env_kernels()
        if kernels is None:
            return self.accessible_mass(), self.spatial_entropy(cell)
        fp = self.floorplan
        in_kernel = kernels.libm_is_numpys()  # then the kernel's log is numpy's
        mass, cells, plogp = kernels.belief_summaries(
            self.weights,
            self._rects,
            fp._free_accessible,
            self.positions,
            *fp.grid(cell),
            in_kernel,
        )
        if in_kernel:
            return float(mass), -plogp + 2.0 * math.log(cell)
        return float(mass), _cell_entropy(cells, cell)


def _cell_entropy(masses: FloatArray, cell: float) -> float:
    """Entropy [nats] of the positive cell ``masses`` of a ``cell``-metre grid, plus log(cell
    area): :meth:`ParticleFilter.spatial_entropy` from its bins (``belief_summaries`` computes
    the same sum in its kernel)."""
    return float(-(masses * np.log(masses)).sum() + 2.0 * math.log(cell))
