"""DWAA without a common belief: the team each robot divides among, and overlap measures.

DWAA (paper III-C) gives disjoint subsets only when every robot uses the same coordination
variables: the particle set B and the number of robots m. With decentralised beliefs
(``belief.mode: decentralised``) each robot divides its own filter among the teammates it
believes alive, so the subsets can overlap. Subsets of different particle sets cannot be
compared by index; they are compared on the map instead: a robot claims the points whose
nearest particle (of those it divided) is one it kept, and the oracle filter's particles
(every reading: the env's ``belief``) and a grid over the accessible map are counted where two
robots, or none, claim them.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from acp_env.maps import FloorPlan

__all__ = ["CELL_M", "believed_team", "claim_counts", "overlap_against_oracle"]

CELL_M = 0.5  # [m] grid cell of the claimed-area comparison (the observation raster's)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


def believed_team(env: Any, i: int) -> tuple[int, int]:
    """``(m, rank)``: how many robots robot i believes working (itself included) and its
    0-based place among them, for ``allocate(..., n_robots=m, robot_index=rank)``."""
    alive = np.asarray(env.unwrapped.believed_alive(i), dtype=bool).copy()
    alive[i] = True
    return int(alive.sum()), int(alive[:i].sum())


def claim_counts(points: FloatArray, partitions: list[tuple[FloatArray, BoolArray]]) -> IntArray:
    """(P,) how many robots claim each of ``points`` (P, 2) [m].

    ``partitions``: per robot ``(pool (k, 2) [m], mine (k,) bool)``, the particles it divided
    and those it kept. A robot claims a point when the nearest particle of its pool is one it
    kept, i.e. its subset read as a region of the map. Robots that divided the same particle
    set with the paper's DWAA claim every point exactly once.
    """
    counts = np.zeros(len(points), dtype=np.int64)
    for pool, mine in partitions:
        if len(pool) == 0:
            continue
        _, nearest = cKDTree(pool).query(points)
        counts += mine[nearest]
    return counts


def overlap_against_oracle(
    partitions: list[tuple[FloatArray, BoolArray]],
    oracle: FloatArray,
    floorplan: FloorPlan,
) -> tuple[int, int, float]:
    """Compare the partitions of robots that divided different beliefs.

    ``partitions`` as for :func:`claim_counts`; ``oracle``: (N, 2) [m] the oracle belief's
    particles. Returns ``(twice, nobody, share)``: the oracle particles claimed by two robots
    or more, those claimed by nobody, and the share of the accessible map (cells of ``CELL_M``)
    claimed by two robots or more.
    """
    on_oracle = claim_counts(oracle, partitions)
    on_map = claim_counts(_accessible_cells(floorplan), partitions)
    share = float((on_map > 1).mean()) if len(on_map) else 0.0
    return int((on_oracle > 1).sum()), int((on_oracle == 0).sum()), share


@functools.cache
def _accessible_cells(floorplan: FloorPlan) -> FloatArray:
    """(n, 2) [m] centres of a ``CELL_M`` grid over the accessible part of the map."""
    b = floorplan.bounds
    xs = np.arange(b.x0 + 0.5 * CELL_M, b.x1, CELL_M)
    ys = np.arange(b.y0 + 0.5 * CELL_M, b.y1, CELL_M)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    return grid[floorplan.is_accessible(grid)]
