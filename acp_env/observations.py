"""Observations: a fixed-shape belief raster per robot plus its state vector.

The raster covers the whole floor plan at ``observation.cell`` metres (rows = y from the bottom,
columns = x from the left), so its shape is fixed per scenario: ``(4, H, W)`` float32 in [0, 1].

=======  ==========================================================================
channel  content
=======  ==========================================================================
0        belief: particle mass per cell, divided by the largest cell mass
1        obstacles: fraction of the cell robots cannot occupy (walls, barriers,
         inaccessible rooms, outside)
2        other robots: 1 in the cells of the other robots
3        self: 1 in the cell of this robot
=======  ==========================================================================

State vector ``(8,)`` float32 in [-1, 1]: x, y scaled to [-1, 1] over the map bounds;
cos and sin of the heading; vx, vy over ``max_speed`` (clipped); the last RFID reading (0/1);
the fraction of ``max_time`` elapsed.
"""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from acp_env.backend import env_kernels
from acp_env.maps import FloorPlan

__all__ = ["N_CHANNELS", "STATE_DIM", "ObservationBuilder"]

N_CHANNELS = 4
STATE_DIM = 8


class ObservationBuilder:
    """Builds every robot's observation from the env state; holds the static obstacle channel."""

    def __init__(self, floorplan: FloorPlan, cell: float, n_robots: int, max_speed: float) -> None:
        self.floorplan = floorplan
        self.cell = cell  # [m]
        self.n_robots = n_robots
        self.max_speed = max_speed  # [m/s]
        b = floorplan.bounds
        self.shape = (math.ceil((b.y1 - b.y0) / cell), math.ceil((b.x1 - b.x0) / cell))
        self.center = np.array(b.center)
        self.half_extent = np.array([0.5 * (b.x1 - b.x0), 0.5 * (b.y1 - b.y0)])
        self.obstacles = self._obstacle_channel()
        h, w = self.shape
        self.space = spaces.Dict(
            {
                "belief": spaces.Box(0.0, 1.0, (N_CHANNELS, h, w), np.float32),
                "state": spaces.Box(-1.0, 1.0, (STATE_DIM,), np.float32),
            }
        )
        self.state_space = spaces.Box(-1.0, 1.0, (3 * h * w + 5 * n_robots + 1,), np.float32)
        # the observation kernel's arguments that never change: scaling, obstacles, raster
        self._kernel_constants = (
            self.center,
            self.half_extent,
            float(self.max_speed),
            self.obstacles,
            float(floorplan.origin[0]),
            float(floorplan.origin[1]),
            1.0 / cell,
        )

    def _obstacle_channel(self) -> NDArray[np.float32]:
        fp = self.floorplan
        h, w = self.shape
        centres = fp.cell_centers().reshape(-1, 2)
        r = np.clip(((centres[:, 1] - fp.origin[1]) / self.cell).astype(np.intp), 0, h - 1)
        c = np.clip(((centres[:, 0] - fp.origin[0]) / self.cell).astype(np.intp), 0, w - 1)
        keys = r * w + c
        free = np.bincount(keys, weights=fp.accessible.reshape(-1), minlength=h * w)
        total = np.bincount(keys, minlength=h * w).astype(np.float64)
        frac_free = np.divide(free, total, out=np.zeros_like(free), where=total > 0)
        return (1.0 - frac_free).reshape(h, w).astype(np.float32)

    def cells(self, points: NDArray[np.float64]) -> NDArray[np.intp]:
        """Flat raster index of each point (N, 2) [m], clipped to the raster."""
        h, w = self.shape
        o = self.floorplan.origin
        c = ((points[:, 0] - o[0]) * (1.0 / self.cell)).astype(np.intp)
        r = ((points[:, 1] - o[1]) * (1.0 / self.cell)).astype(np.intp)
        np.minimum(np.maximum(c, 0, out=c), w - 1, out=c)
        np.minimum(np.maximum(r, 0, out=r), h - 1, out=r)
        cells: NDArray[np.intp] = r * w + c
        return cells

    def density(
        self,
        positions: NDArray[np.float64],
        weights: NDArray[np.float64],
    ) -> NDArray[np.float32]:
        """(H, W) belief mass per cell over the largest cell mass."""
        h, w = self.shape
        mass = np.bincount(self.cells(positions), weights=weights, minlength=h * w).astype(
            np.float64, copy=False
        )
        top = mass.max()
        if top > 0:
            mass /= top
        return mass.reshape(h, w).astype(np.float32)

    def state_vectors(
        self,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        headings: NDArray[np.float64],
        readings: NDArray[np.bool_],
        time_frac: float,
    ) -> NDArray[np.float32]:
        """(m, 8) state vectors."""
        m = len(positions)
        out = np.empty((m, STATE_DIM), dtype=np.float64)
        out[:, 0:2] = (positions - self.center) / self.half_extent
        out[:, 2] = np.cos(headings)
        out[:, 3] = np.sin(headings)
        out[:, 4:6] = velocities / self.max_speed
        out[:, 6] = readings
        out[:, 7] = time_frac
        np.minimum(np.maximum(out, -1.0, out=out), 1.0, out=out)
        return out.astype(np.float32)

    def build(
        self,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        headings: NDArray[np.float64],
        readings: NDArray[np.bool_],
        time_frac: float,
        particle_positions: NDArray[np.float64],
        particle_weights: NDArray[np.float64],
    ) -> tuple[list[dict[str, NDArray[np.float32]]], NDArray[np.float32], NDArray[np.float32]]:
        """Every robot's observation, the (3, H, W) shared raster and the (m, 8) state vectors
        (``obs[i]["state"]`` are views of its rows) that ``state()`` is built from.

        The shared raster holds density, obstacles and all robots; pass it with the state
        vectors to :meth:`global_state` when a state is asked for.
        """
        kernels = env_kernels()
        if kernels is not None:
            return self._build_compiled(
                kernels,
                positions,
                velocities,
                headings,
                readings,
                time_frac,
                particle_positions,
                particle_weights,
            )
        h, w = self.shape
        density = self.density(particle_positions, particle_weights)
        robot_cells = self.cells(positions)
        counts = np.bincount(robot_cells, minlength=h * w)
        robots = np.minimum(counts, 1).astype(np.float32).reshape(h, w)
        states = self.state_vectors(positions, velocities, headings, readings, time_frac)
        base = np.stack([density, self.obstacles, robots, np.zeros_like(robots)])
        obs = []
        for i, cell in enumerate(robot_cells):
            r, c = divmod(int(cell), w)
            raster = base.copy()
            raster[2, r, c] = 1.0 if counts[cell] > 1 else 0.0  # others sharing my cell stay
            raster[3, r, c] = 1.0
            obs.append({"belief": raster, "state": states[i]})
        return obs, base[:3], states

    def _build_compiled(
        self,
        kernels: ModuleType,
        positions: NDArray[np.float64],
        velocities: NDArray[np.float64],
        headings: NDArray[np.float64],
        readings: NDArray[np.bool_],
        time_frac: float,
        particle_positions: NDArray[np.float64],
        particle_weights: NDArray[np.float64],
    ) -> tuple[list[dict[str, NDArray[np.float32]]], NDArray[np.float32], NDArray[np.float32]]:
        """:meth:`build` in one compiled kernel (the same values; numpy's cos and sin)."""
        rasters, shared, states = kernels.observations(
            particle_positions,
            particle_weights,
            np.ascontiguousarray(positions, dtype=np.float64),
            np.ascontiguousarray(velocities, dtype=np.float64),
            np.cos(headings),
            np.sin(headings),
            np.ascontiguousarray(readings, dtype=np.bool_),
            float(time_frac),
            *self._kernel_constants,
        )
        obs = [{"belief": rasters[i], "state": states[i]} for i in range(len(states))]
        return obs, shared, states

    def global_state(
        self,
        shared: NDArray[np.float32],
        states: NDArray[np.float32],
    ) -> NDArray[np.float32]:
        """(3·H·W + 5·m + 1,) state: the shared raster, then x, y, vx, vy, reading per robot,
        then the time fraction."""
        return np.concatenate(
            [shared.reshape(-1), states[:, [0, 1, 4, 5, 6]].reshape(-1), states[:1, 7]]
        ).astype(np.float32)
