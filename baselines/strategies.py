"""The two strategies of :class:`~baselines.policies.EntropyPlannerPolicy`: an allocator and a
belief source.

A planner policy is an allocator × a belief source; the registered methods are four of the
pairs (``baselines.policies``):

===============  ==============  ===================================================
method           allocator       belief source
===============  ==============  ===================================================
pf_dwaa          ``dwaa``        ``shared`` (or ``decentralised`` when the env's is)
pf_nodwaa        ``none``        ``shared`` (or ``decentralised``)
nopf_nodwaa      ``none``        ``own``
fixed_area       ``fixed_area``  ``shared`` (or ``decentralised``)
===============  ==============  ===================================================

**Allocator** (paper III-C): which of a belief's particles robot i plans on.
:meth:`Allocator.subset` gets the positions (k, 2) [m] and weights (k,) of the pool of one
filter (all its particles, or those robots can reach) and returns int64 indices into that pool;
:meth:`Allocator.overlap` says, for the live robots dividing one common pool, how many particles
two or more of them claim and how many none claims (the episode metrics
``max_overlap_particles`` and ``unassigned_particles``). Neither draws random numbers.

**Belief source**: which filter robot i plans on and which it allocates on. ``shared`` is the
env's one filter (``env.belief``, fed by every robot: the paper); ``decentralised`` each robot's
own filter of the env's ``belief.mode: decentralised`` (``env.beliefs[i]``), allocating on it or
on the agreed snapshot (``allocate_on``); ``own`` a private filter per robot fed only by its own
readings (noPF-noDWAA), seeded from the policy's generator at reset. A source is ``common`` when
every robot allocates on the very same filter, so that subsets compare by particle index.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import ParticleFilter
from acp_env.env import ACPParallelEnv
from baselines.allocation import (
    allocate,
    allocation_overlap,
    fixed_area_bounds,
    fixed_area_owners,
)
from baselines.decentralised import believed_team

__all__ = [
    "Allocator",
    "BeliefSource",
    "DWAAAllocator",
    "DecentralisedBeliefSource",
    "FixedAreaAllocator",
    "NoAllocator",
    "OwnBeliefSource",
    "SharedBeliefSource",
    "make_allocator",
    "make_belief_source",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
AllocationName = Literal["dwaa", "none", "fixed_area"]
BeliefName = Literal["shared", "own"]
AllocateOn = Literal["own", "agreed"]


# ---------------------------------------------------------------------- allocators


class Allocator:
    """Which particles of a pool robot i plans on (see the module docstring)."""

    name: str = ""
    allocates: bool = True  # False: every robot plans on the whole pool

    def subset(
        self, env: ACPParallelEnv, i: int, positions: FloatArray, weights: FloatArray
    ) -> IntArray:
        """(k_i,) int64 indices into ``positions`` (k, 2) [m] / ``weights`` (k,) for robot i."""
        raise NotImplementedError

    def overlap(
        self, robots: list[int], positions: FloatArray, weights: FloatArray
    ) -> tuple[int, int]:
        """``(claimed twice or more, claimed by none)`` over one pool divided by ``robots``
        (the live robots, ascending), each robot taking its :meth:`subset`."""
        raise NotImplementedError


class NoAllocator(Allocator):
    """No allocation (PF-noDWAA, noPF-noDWAA): every robot plans on its whole pool."""

    name = "none"
    allocates = False

    def subset(
        self, env: ACPParallelEnv, i: int, positions: FloatArray, weights: FloatArray
    ) -> IntArray:
        return np.arange(len(positions), dtype=np.int64)

    def overlap(
        self, robots: list[int], positions: FloatArray, weights: FloatArray
    ) -> tuple[int, int]:
        raise ValueError("overlap: nothing is allocated without an allocator")


class DWAAAllocator(Allocator):
    """DWAA (paper III-C, Algorithms 1 and 2) among the team robot i believes alive."""

    name = "dwaa"

    def __init__(
        self,
        variant: Literal["paper", "consistent", "authors"],
        p_ini: FloatArray,
        p_end: FloatArray,
    ) -> None:
        self.variant = variant
        self.p_ini, self.p_end = p_ini, p_end

    def subset(
        self, env: ACPParallelEnv, i: int, positions: FloatArray, weights: FloatArray
    ) -> IntArray:
        m, rank = believed_team(env, i)
        return allocate(positions, weights, m, rank, self.p_ini, self.p_end, self.variant)

    def overlap(
        self, robots: list[int], positions: FloatArray, weights: FloatArray
    ) -> tuple[int, int]:
        # on one common belief every live robot believes the same team: the live robots, each
        # its rank among them, which is the division allocation_overlap measures
        return allocation_overlap(
            positions, weights, len(robots), self.p_ini, self.p_end, self.variant
        )


class FixedAreaAllocator(Allocator):
    """Fixed areas (paper V-B): robot i takes the particles in region i of the accessible map,
    cut once into ``n_robots`` equal-area slabs across ``p_ini → p_end``."""

    name = "fixed_area"

    def __init__(self, env: ACPParallelEnv, p_ini: FloatArray, p_end: FloatArray) -> None:
        self.p_ini, self.p_end = p_ini, p_end
        cells = env.floorplan.cell_centers()[env.floorplan.accessible]
        self.bounds = fixed_area_bounds(cells, env.n_robots, p_ini, p_end)  # (m+1,) [m]

    def _owners(self, positions: FloatArray) -> IntArray:
        return fixed_area_owners(positions, self.bounds, self.p_ini, self.p_end)

    def subset(
        self, env: ACPParallelEnv, i: int, positions: FloatArray, weights: FloatArray
    ) -> IntArray:
        return np.flatnonzero(self._owners(positions) == i).astype(np.int64, copy=False)

    def overlap(
        self, robots: list[int], positions: FloatArray, weights: FloatArray
    ) -> tuple[int, int]:
        # regions never overlap; a failed robot's region is nobody's
        return 0, int((~np.isin(self._owners(positions), robots)).sum())


def make_allocator(
    name: AllocationName,
    env: ACPParallelEnv,
    variant: Literal["paper", "consistent", "authors"],
    p_ini: FloatArray,
    p_end: FloatArray,
) -> Allocator:
    """The allocator called ``name`` (``"dwaa"``, ``"fixed_area"`` or ``"none"``)."""
    if name == "dwaa":
        return DWAAAllocator(variant, p_ini, p_end)
    if name == "fixed_area":
        return FixedAreaAllocator(env, p_ini, p_end)
    if name == "none":
        return NoAllocator()
    raise ValueError(f"allocation must be 'dwaa', 'none' or 'fixed_area', got {name!r}")


# ---------------------------------------------------------------------- belief sources


class BeliefSource:
    """Which filter robot i plans on and allocates on (see the module docstring)."""

    name: str = ""
    common: bool = False  # True: every robot allocates on ``env.belief`` itself

    def __init__(self, env: ACPParallelEnv) -> None:
        self.env = env
        self.clear_times: list[float | None] = []
        """For :attr:`own_filters`, per robot, the env time [s] its filter's accessible mass
        first fell below ``episode.clear_threshold`` (the robot itself confident), ``None``
        until then; empty for a source without filters of its own."""

    @property
    def own_filters(self) -> list[ParticleFilter]:
        """The filters this source keeps itself (empty: it reads the env's)."""
        return []

    def reset(self, rng: np.random.Generator) -> None:
        """Start of an episode; ``rng`` is the policy's generator, just made from the seed."""

    def observe(self, infos: dict[str, dict[str, Any]]) -> None:
        """After every env step (and after reset): take in the robots' readings if needed."""

    def planning_filter(self, i: int) -> ParticleFilter:
        """The filter robot i plans on when nothing is allocated."""
        raise NotImplementedError

    def allocation_filter(self, i: int) -> ParticleFilter:
        """The filter robot i divides among its team."""
        return self.planning_filter(i)


class SharedBeliefSource(BeliefSource):
    """The paper's shared filter: every robot plans and allocates on ``env.belief``."""

    name = "shared"
    common = True

    def planning_filter(self, i: int) -> ParticleFilter:
        return self.env.belief


class DecentralisedBeliefSource(BeliefSource):
    """Each robot's filter of the env's decentralised belief (``env.beliefs[i]``); allocation on
    it (``allocate_on="own"``) or on the snapshot the team agrees on (``"agreed"``)."""

    name = "decentralised"

    def __init__(self, env: ACPParallelEnv, allocate_on: AllocateOn) -> None:
        super().__init__(env)
        self.allocate_on = allocate_on

    def planning_filter(self, i: int) -> ParticleFilter:
        return self.env.beliefs[i]

    def allocation_filter(self, i: int) -> ParticleFilter:
        if self.allocate_on == "agreed":
            return self.env.agreed_belief(i)
        return self.env.beliefs[i]


class OwnBeliefSource(BeliefSource):
    """A private filter per robot, fed only by its own readings (noPF-noDWAA, paper V-A).

    The filters are made at every reset from the scenario's ``filter`` block, robot i's with
    the i-th generator spawned from the policy's; each steps once per env step after the first
    (the env's shared filter takes no reading at reset either).
    """

    name = "own"

    def __init__(self, env: ACPParallelEnv) -> None:
        super().__init__(env)
        self._filters: list[ParticleFilter] = []
        self._rngs: list[np.random.Generator] = []
        self._fresh = True

    @property
    def own_filters(self) -> list[ParticleFilter]:
        return self._filters

    def reset(self, rng: np.random.Generator) -> None:
        env = self.env
        self._rngs = rng.spawn(env.n_robots)  # one stream per robot's own PF
        self._filters = [
            ParticleFilter.from_config(config=env.config.filter, floorplan=env.floorplan, rng=r)
            for r in self._rngs
        ]
        self._fresh = True
        self.clear_times = [None] * env.n_robots

    def observe(self, infos: dict[str, dict[str, Any]]) -> None:
        if self._fresh:  # reset() takes no reading; the env's shared PF does not update either
            self._fresh = False
            return
        env = self.env
        positions = env.robot_positions
        for i, (pf, rng) in enumerate(zip(self._filters, self._rngs, strict=True)):
            reading = bool(infos.get(env.possible_agents[i], {}).get("reading", False))
            pf.step(positions[i : i + 1], np.array([reading]), env.sensor, rng)
            if self.clear_times[i] is None and (
                pf.accessible_mass() < env.config.episode.clear_threshold
            ):
                self.clear_times[i] = env.sim_time

    def planning_filter(self, i: int) -> ParticleFilter:
        return self._filters[i]


def make_belief_source(
    name: BeliefName, env: ACPParallelEnv, allocate_on: AllocateOn
) -> BeliefSource:
    """The belief source ``name`` (``"shared"`` or ``"own"``); ``"shared"`` on an env whose
    ``belief.mode`` is decentralised is the :class:`DecentralisedBeliefSource`."""
    if name == "own":
        return OwnBeliefSource(env)
    if name != "shared":
        raise ValueError(f"belief must be 'shared' or 'own', got {name!r}")
    if env.config.belief.mode == "decentralised":
        return DecentralisedBeliefSource(env, allocate_on)
    return SharedBeliefSource(env)
