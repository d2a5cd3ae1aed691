"""Fusion strategies of the decentralised belief: how each robot's filter uses the network.

A strategy owns what travels in messages and how a robot's particle filter takes it in; the
network (:mod:`acp_env.comms`) decides what arrives, and when. Chosen by ``comms.fusion``:

``readings``
    Every robot broadcasts the readings it knows, its own and relayed ones, each a
    ``(time step, origin robot, position, reading)`` record, that the receiver has not yet
    acknowledged (oldest first, at most ``bandwidth`` per message), and the acknowledgement of
    what it knows itself: per origin robot, the last step up to which it holds every reading of
    the replay window. Each robot's filter applies the readings of a step together at that step,
    in robot order. A reading that arrives late (for a step already filtered) triggers an
    out-of-sequence replay: the filter returns to its saved state before that step (a ring buffer
    of ``window`` seconds of states, the generator's state included) and re-runs every step since
    with all it knows now. Readings older than the window are discarded (the message counts as
    ``late``). With a perfect network (range inf, period = dt, latency 0, drop 0) every robot
    knows every reading of a step at that step, so its filter equals the shared one bit for bit:
    the robots' generators start as copies of the oracle filter's.

``particles``
    The authors' decentralised scheme (``person_estimator_desc.cpp`` of their repository), with
    the pairing done correctly: each robot filters its own readings only; every ``period`` each
    robot sends ``bandwidth`` particles drawn from its belief (systematic sampling) to every robot
    it reaches (their code paired each robot with one fixed neighbour, and a missing brace left
    some pairs without exchange); a receiver merges them with its own set as an equal-weight
    mixture (own set, and each received set, weigh ``1 / (k + 1)`` for ``k`` received sets) and
    resamples ``N`` particles. Messages older than ``window`` are discarded as late.

``geometric``
    A third strategy from the literature on fusing beliefs of unknown correlation: the
    weighted geometric mean of densities (generalised covariance intersection, Mahler 2000;
    the Kullback–Leibler average of Battistelli & Chisci 2014), which counts information two
    robots share once, unlike a product, and keeps what a robot ruled out ruled out, unlike the
    mixture of ``particles`` (a cell any robot has cleared stays near zero). Each robot filters
    its own readings; every ``period`` it sends the ``bandwidth`` heaviest cells of its belief
    histogram on a ``comms.cell`` grid; a receiver reweights its particles towards
    ``h_0^ω Π h_s^ω`` (``ω = 1 / (k + 1)``) and resamples (:class:`GeometricFusion`).
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import ParticleFilter
from acp_env.comms import Message, Network
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = [
    "BeliefGrid",
    "FusionStrategy",
    "GeometricFusion",
    "ParticlesFusion",
    "ReadingsFusion",
    "clone_filter",
    "make_fusion",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def clone_filter(pf: ParticleFilter) -> ParticleFilter:
    """An independent copy of ``pf`` (every array copied) sharing its immutable floor plan."""
    return copy.deepcopy(pf, memo={id(pf.floorplan): pf.floorplan})


def _copy_attributes(attributes: dict[str, Any]) -> dict[str, Any]:
    """``attributes`` with every writeable array copied; other values shared, read-only arrays
    too (the filter's weights: it replaces them, never writes into them)."""
    return {
        key: value.copy() if isinstance(value, np.ndarray) and value.flags.writeable else value
        for key, value in attributes.items()
    }


def _same(a: NDArray[Any], b: NDArray[Any]) -> bool:
    """``np.array_equal`` of two arrays of one dtype, without its conversions; one array is
    equal to itself (a filter's arrays hold no NaN). The filters share their read-only weights
    with the oracle after copying its step, so that test is often the first."""
    return a is b or (a.shape == b.shape and bool((a == b).all()))


def save_state(pf: ParticleFilter) -> dict[str, Any]:
    """A snapshot of ``pf`` for replay: its attributes with every array copied.

    Cheaper than :func:`clone_filter`; the filter's other attributes are numbers and strings.
    """
    return _copy_attributes(vars(pf))


def restore_state(pf: ParticleFilter, saved: dict[str, Any]) -> None:
    """Put ``pf`` back in a :func:`save_state` snapshot, keeping its identity (the arrays are
    copied again: the filter changes its arrays in place and the snapshot must not change)."""
    pf.__dict__.update(_copy_attributes(saved))


def systematic_sample(weights: FloatArray, k: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """(k,) indices drawn from normalised ``weights`` (N,) by systematic sampling (one draw)."""
    cumulative = np.cumsum(weights)
    cumulative /= cumulative[-1]
    probes = (rng.random() + np.arange(k)) / k
    return np.minimum(np.searchsorted(cumulative, probes, side="right"), len(weights) - 1)


class FusionStrategy(ABC):
    """What the decentralised belief calls once per env step; the state every strategy shares.

    ``filters[i]`` is robot i's :class:`~acp_env.belief.ParticleFilter` and ``rngs[i]`` its
    generator (the strategy owns their updates); messages go through ``network``; messages (or
    readings) more than ``window_steps`` env steps old are discarded as late; ``bandwidth`` caps
    what one message carries (readings, particles or cells, per strategy).
    """

    def __init__(
        self,
        filters: list[ParticleFilter],
        rngs: list[np.random.Generator],
        sensor: RFIDSensor,
        network: Network,
        window_steps: int,
        bandwidth: int,
    ) -> None:
        self.filters = filters
        self.rngs = rngs
        self.sensor = sensor
        self.network = network
        self.m = len(filters)
        self.window = window_steps
        self.bandwidth = bandwidth
        self._init_state()

    @abstractmethod
    def _init_state(self) -> None:
        """Set up the strategy's own book-keeping (called at the end of ``__init__``)."""

    @abstractmethod
    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> list[Message]:
        """Run every live robot's filter through ``step`` (readings of live robots, (m,) bool;
        positions (m, 2) [m]); send and deliver this step's messages, drawing losses from
        ``rng``. Returns the messages delivered this step."""

    @abstractmethod
    def metrics(self) -> dict[str, int]:
        """Strategy counters for the episode metrics (numbers only)."""

    def _own_updates(self, positions: FloatArray, readings: BoolArray, alive: BoolArray) -> None:
        """One filter step of every live robot with its own reading only."""
        for j in map(int, np.flatnonzero(alive)):
            self.filters[j].step(
                positions[j : j + 1], readings[j : j + 1], self.sensor, self.rngs[j]
            )

    def _fresh(self, delivered: list[Message], step: int) -> list[list[Message]]:
        """Per receiver, the delivered messages at most ``window`` steps old (the others are
        counted late)."""
        inbox: list[list[Message]] = [[] for _ in range(self.m)]
        for msg in delivered:
            if step - msg.sent_step > self.window:
                self.network.count_late()
            else:
                inbox[msg.receiver].append(msg)
        return inbox


class _BeliefExchange(FusionStrategy):
    """A strategy that filters its own readings and, at every broadcast step, sends every
    robot it reaches one payload summarising its belief (:meth:`_payload`); what a robot does
    with its fresh inbox is :meth:`_receive`. Payloads are made in robot order, so each robot's
    generator is drawn from in the same order every run."""

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> list[Message]:
        self._own_updates(positions, readings, alive)
        if self.network.is_broadcast_step(step):
            payloads: dict[tuple[int, int], Any] = {}
            for i in map(int, np.flatnonzero(alive)):
                payload = self._payload(i)
                payloads.update({(i, j): payload for j in range(self.m) if j != i})
            self.network.send(step, positions, alive, payloads, rng)
        delivered = self.network.deliver(step, alive)
        for j, inbox in enumerate(self._fresh(delivered, step)):
            self._receive(j, inbox)
        return delivered

    @abstractmethod
    def _payload(self, i: int) -> Any:
        """What robot i sends this broadcast step (the same to every receiver)."""

    @abstractmethod
    def _receive(self, j: int, inbox: list[Message]) -> None:
        """Fuse robot j's fresh messages (possibly none) into its filter."""


@dataclass
class _Snapshot:
    """A robot filter's state and its generator's, saved before a step (for replay)."""

    pf_state: dict[str, Any]
    rng_state: Mapping[str, Any]


class ReadingsFusion(FusionStrategy):
    """Readings broadcast with acknowledgements; out-of-sequence readings replayed (see above).

    Book-keeping lives in ring buffers of ``R = window + latency + 2`` steps (slot ``s % R``):
    what was sensed (``_xy`` (R, m, 2) [m], ``_z`` (R, m)), and what each robot knows
    (``_known`` (m robots, R, m origins) bool). ``_acked[i, j]`` (m,) holds, per origin, the
    step up to which robot j last told robot i it knows every reading of its window.
    """

    def _init_state(self) -> None:
        m = self.m
        r = self.n_slots = self.window + self.network.latency_steps + 2
        self._slot_step = np.full(r, -1, dtype=np.int64)  # which step each slot holds
        self._xy = np.zeros((r, m, 2))
        self._z = np.zeros((r, m), dtype=bool)
        self._known = np.zeros((m, r, m), dtype=bool)
        self._acked = np.full((m, m, m), -1, dtype=np.int64)
        self._saved: list[dict[int, _Snapshot]] = [{} for _ in range(m)]
        self.replays = 0  # out-of-sequence replays run
        self.replayed_steps = 0  # filter steps re-run by them
        self._oracle: tuple[ParticleFilter, np.random.Generator] | None = None
        self._before: tuple[FloatArray, FloatArray, Any, int] | None = None
        self._oracle_set = np.ones(m, dtype=bool)  # whose readings the oracle's step used
        self.in_sync = np.zeros(m, dtype=bool)  # (m,) filter and generator are the oracle's

    def attach_oracle(self, oracle: ParticleFilter, rng: np.random.Generator) -> None:
        """Let robots whose filter is the oracle's take its step instead of recomputing it.

        ``oracle`` is the filter fed every live reading and ``rng`` its generator; the owner
        calls :meth:`before_oracle_step`, steps the oracle with the readings of the robots
        ``alive`` says, then calls :meth:`step`. A robot whose filter and generator equal the
        oracle's before the step and that holds exactly those readings at that step (no
        replay) would compute the oracle's result bit for bit: it copies it instead (a
        shortcut only; the results are the same). ``in_sync`` (m,) says, after each step,
        which robots' filters and generators are the oracle's.
        """
        self._oracle = (oracle, rng)
        self.in_sync[:] = True

    def before_oracle_step(self) -> None:
        """Note the oracle's state before its step (what a robot must equal to copy it)."""
        if self._oracle is not None:
            oracle, rng = self._oracle
            state = rng.bit_generator.state
            self._before = (oracle.positions.copy(), oracle.log_weights, state, oracle.n_collapses)

    # ------------------------------------------------------------------ one env step

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> list[Message]:
        self._oracle_set = alive
        self._record(step, positions, readings, alive)
        if self.network.is_broadcast_step(step):
            acks, (entries, start) = self._acks(step), self._all_entries(step)
            m, cap = self.m, self.bandwidth
            payloads = {
                (i, j): (entries[start[k] : min(start[k + 1], start[k] + cap)], acks[i])
                for i in map(int, np.flatnonzero(alive))
                for j in range(m)
                if j != i
                for k in (i * m + j,)
            }
            self.network.send(step, positions, alive, payloads, rng)
        delivered = self.network.deliver(step, alive)
        first = self._receive(delivered, step)
        for j in map(int, np.flatnonzero(alive)):
            self._advance(j, int(first[j]), step)
        self.in_sync &= alive
        self._before = None
        return delivered

    def metrics(self) -> dict[str, int]:
        return {"oosm_replays": self.replays, "oosm_replayed_steps": self.replayed_steps}

    # ------------------------------------------------------------------ bookkeeping

    def _record(
        self, step: int, positions: FloatArray, readings: BoolArray, alive: BoolArray
    ) -> None:
        slot = step % self.n_slots
        self._slot_step[slot] = step
        self._xy[slot] = positions
        self._z[slot] = readings
        self._known[:, slot, :] = False
        self._known[alive, slot, np.flatnonzero(alive)] = True  # each robot knows its own
        oldest = step - self.window
        for saved in self._saved:
            saved.pop(oldest - 1, None)

    def _window(self, step: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Steps of the replay window ending at ``step``, oldest first, and their slots."""
        steps = np.arange(max(0, step - self.window), step + 1)
        return steps, steps % self.n_slots

    def _ack(self, i: int, step: int) -> NDArray[np.int64]:
        """(m,) per origin: the last step up to which robot i knows every reading in the window."""
        steps, slots = self._window(step)
        missing = ~self._known[i, slots]  # (w, m)
        has_gap = missing.any(axis=0)
        first_gap = np.argmax(missing, axis=0)
        return np.where(has_gap, steps[0] + first_gap - 1, step)

    def _acks(self, step: int) -> NDArray[np.int64]:
        """(m, m) ``[i, origin]``: :meth:`_ack` of every robot at once."""
        steps, slots = self._window(step)
        missing = ~self._known[:, slots, :]  # (m, w, m)
        has_gap = missing.any(axis=1)
        first_gap = np.argmax(missing, axis=1)
        return np.where(has_gap, steps[0] + first_gap - 1, step)

    def _all_entries(self, step: int) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
        """The (K, 2) [step, origin] readings each robot i knows and robot j has not
        acknowledged, link by link (``i * m + j``), each link's oldest first (then by origin),
        not yet cut to ``bandwidth``; and (m² + 1,) where each link's rows start."""
        steps, slots = self._window(step)
        known = self._known[:, slots, :]  # (m senders, w, m origins)
        fresh = known[:, None] & (steps[None, None, :, None] > self._acked[:, :, None, :])
        i, j, rows, origins = np.nonzero(fresh)  # C order: by link, then step, then origin
        counts = np.bincount(i * self.m + j, minlength=self.m * self.m)
        start = np.zeros(len(counts) + 1, dtype=np.intp)
        np.cumsum(counts, out=start[1:])
        return np.stack([steps[rows], origins], axis=1), start

    def _receive(self, delivered: list[Message], step: int) -> NDArray[np.int64]:
        """Take in this step's messages (all at once); returns (m,) the first step each robot
        must (re)run: the earliest step of a reading new to it, ``step`` if none."""
        first = np.full(self.m, step, dtype=np.int64)
        if not delivered:
            return first
        receivers = np.array([msg.receiver for msg in delivered])
        senders = np.array([msg.sender for msg in delivered])
        acks = np.stack([msg.payload[1] for msg in delivered])
        # unbuffered: two messages of one link can arrive together
        np.maximum.at(self._acked, (receivers, senders), acks)
        entries = [msg.payload[0] for msg in delivered]
        sizes = np.array([len(e) for e in entries])
        if not sizes.sum():
            return first
        steps, origins = np.concatenate(entries).T
        message = np.repeat(np.arange(len(delivered)), sizes)
        robot = receivers[message]
        slots = steps % self.n_slots
        kept = self._slot_step[slots] == steps  # else overwritten: far too old
        unknown = ~kept | ~self._known[robot, slots, origins]
        usable = steps >= step - self.window
        late = np.unique(message[unknown & ~usable])  # new to the robot, older than its window
        if len(late):
            self.network.count_late(len(late))
        new = unknown & usable
        self._known[robot[new], slots[new], origins[new]] = True
        np.minimum.at(first, robot[new], steps[new])
        return first

    def latest_known(self, j: int, step: int) -> NDArray[np.int64]:
        """(m,) per origin robot: the latest step of the window whose reading robot j holds
        (directly or relayed), -1 for none."""
        steps, slots = self._window(step)
        known = self._known[j, slots]  # (w, m)
        last = len(steps) - 1 - np.argmax(known[::-1], axis=0)
        return np.where(known.any(axis=0), steps[last], -1)

    def latest_known_xy(self, j: int, step: int) -> tuple[NDArray[np.int64], FloatArray]:
        """:meth:`latest_known` and where each origin robot was then ((m, 2) [m]; NaN for
        none)."""
        latest = self.latest_known(j, step)
        xy = self._xy[latest % self.n_slots, np.arange(self.m)]
        xy[latest < 0] = np.nan
        return latest, xy

    def complete_through(self, j: int, origins: BoolArray, step: int) -> int:
        """The last step up to which robot j holds every reading of ``origins`` (m,) bool
        (``step - window - 1`` when a gap starts the window)."""
        ack = self._ack(j, step)
        return int(ack[origins].min()) if origins.any() else step

    def state_after(self, j: int, s: int, step: int) -> ParticleFilter:
        """A copy of robot j's filter as it stood after step ``s`` (``s + 1`` in the replay
        window ending at the current ``step``; ``s = -1``: the prior, before step 0), with what
        it knows now of the steps up to ``s``."""
        pf = clone_filter(self.filters[j])
        if s < step:
            restore_state(pf, self._saved[j][s + 1].pf_state)
        return pf

    # ------------------------------------------------------------------ the filters

    def _advance(self, j: int, first: int, step: int) -> None:
        """Run robot j's filter through ``step``, replaying from ``first`` if it is earlier."""
        pf, rng = self.filters[j], self.rngs[j]
        if first < step:
            saved = self._saved[j][first]
            restore_state(pf, saved.pf_state)
            rng.bit_generator.state = saved.rng_state
            self.replays += 1
            self.replayed_steps += step - first
        for s in range(first, step + 1):
            self._saved[j][s] = _Snapshot(save_state(pf), rng.bit_generator.state)
            slot = s % self.n_slots
            known = self._known[j, slot]
            if s == first == step and self._can_copy_oracle(j, known):
                self._take_oracle_step(j)
                return
            pf.step(self._xy[slot][known], self._z[slot][known], self.sensor, rng)
        self.in_sync[j] = self._equals_oracle(j)

    def _can_copy_oracle(self, j: int, known: BoolArray) -> bool:
        """Whether robot j, about to filter this step with the readings ``known`` (m,) bool,
        would compute the oracle's step: the same readings, the same state before it."""
        if self._before is None or not self.in_sync[j]:  # in_sync: a cheap first test
            return False
        positions, log_weights, rng_state, _ = self._before
        pf = self.filters[j]
        return (
            _same(known, self._oracle_set)
            and _same(pf.positions, positions)
            and _same(pf.log_weights, log_weights)
            and self.rngs[j].bit_generator.state == rng_state
        )

    def _take_oracle_step(self, j: int) -> None:
        """Robot j's filter and generator after this step: the oracle's (see attach_oracle)."""
        assert self._oracle is not None and self._before is not None
        oracle, oracle_rng = self._oracle
        pf = self.filters[j]
        pf.positions = oracle.positions.copy()
        pf._rects = oracle._rects.copy()
        pf._store(oracle.log_weights, oracle.weights)  # read-only arrays: safe to share
        pf.last_collapse = oracle.last_collapse
        pf.n_collapses += oracle.n_collapses - self._before[3]
        self.rngs[j].bit_generator.state = oracle_rng.bit_generator.state

    def _equals_oracle(self, j: int) -> bool:
        """Whether robot j's filter and generator are the oracle's now, bit for bit."""
        if self._oracle is None:
            return False
        oracle, oracle_rng = self._oracle
        pf = self.filters[j]
        return (
            _same(pf.positions, oracle.positions)
            and _same(pf.log_weights, oracle.log_weights)
            and self.rngs[j].bit_generator.state == oracle_rng.bit_generator.state
        )


class ParticlesFusion(_BeliefExchange):
    """The authors' particle exchange with every reachable neighbour (see the module docstring)."""

    def _init_state(self) -> None:
        self.merges = 0

    def _payload(self, i: int) -> FloatArray:
        """``bandwidth`` particles of robot i's set, drawn systematically by weight."""
        pf = self.filters[i]
        k = min(self.bandwidth, pf.n_particles)
        return pf.positions[systematic_sample(pf.weights, k, self.rngs[i])]

    def _receive(self, j: int, inbox: list[Message]) -> None:
        if inbox:
            self._merge(j, [msg.payload for msg in inbox])

    def _merge(self, j: int, sets: list[FloatArray]) -> None:
        """Equal-weight mixture of robot j's set and the received ones, resampled to N."""
        pf = self.filters[j]
        share = 1.0 / (len(sets) + 1)
        positions = np.concatenate([pf.positions, *sets])
        weights = np.concatenate(
            [pf.weights * share] + [np.full(len(s), share / len(s)) for s in sets]
        )
        idx = systematic_sample(weights, pf.n_particles, self.rngs[j])
        pf.set_particles(positions[idx])
        self.merges += 1

    def metrics(self) -> dict[str, int]:
        return {"particle_merges": self.merges}


class BeliefGrid:
    """A coarse grid over the floor plan on which beliefs travel as histograms.

    Cells of ``cell`` metres from the plan's lower-left corner, row-major; ``valid`` (C,) bool
    marks the cells holding some free space (a raster cell centre of the plan that is valid).
    """

    def __init__(self, floorplan: FloorPlan, cell: float) -> None:
        self.cell = cell  # [m]
        self.origin = floorplan.origin
        b = floorplan.bounds
        self.n_cols = max(1, math.ceil((b.x1 - b.x0) / cell))
        self.n_rows = max(1, math.ceil((b.y1 - b.y0) / cell))
        centres = floorplan.cell_centers().reshape(-1, 2)
        self.valid = np.zeros(self.n_rows * self.n_cols, dtype=bool)
        self.valid[self.index(centres[floorplan.is_valid(centres)])] = True
        self.n_valid = int(self.valid.sum())

    def index(self, points: FloatArray) -> NDArray[np.intp]:
        """(N,) cell index of each of ``points`` (N, 2) [m], clipped to the grid."""
        rel = (points - self.origin) * (1.0 / self.cell)
        c = np.clip(rel[:, 0].astype(np.intp), 0, self.n_cols - 1)
        r = np.clip(rel[:, 1].astype(np.intp), 0, self.n_rows - 1)
        index: NDArray[np.intp] = r * self.n_cols + c
        return index

    def masses(self, cells: NDArray[np.intp], weights: FloatArray) -> FloatArray:
        """(C,) belief mass per cell of particles in ``cells`` (N,) with ``weights`` (N,)."""
        return np.bincount(cells, weights=weights, minlength=self.n_rows * self.n_cols).astype(
            np.float64, copy=False
        )

    def sparse(self, masses: FloatArray, k: int) -> tuple[NDArray[np.intp], FloatArray]:
        """The ``k`` heaviest non-empty cells of ``masses`` (C,): (indices, masses), heaviest
        first (ties to the lower index)."""
        nonzero = np.flatnonzero(masses > 0)
        order = np.argsort(-masses[nonzero], kind="stable")[:k]
        top = nonzero[order]
        return top, masses[top]

    def dense(self, cells: NDArray[np.intp], masses: FloatArray) -> FloatArray:
        """(C,) histogram from a sparse message: the mass it leaves out spread evenly over the
        valid cells it does not name (all of it sent: those cells hold 0)."""
        out = np.zeros(self.n_rows * self.n_cols)
        rest = self.valid.copy()
        rest[cells] = False
        n_rest = int(rest.sum())
        if n_rest:
            out[rest] = max(0.0, 1.0 - float(masses.sum())) / n_rest
        out[cells] = masses
        return out


class GeometricFusion(_BeliefExchange):
    """Weighted geometric mean of the robots' beliefs (see the module docstring).

    Each robot filters its own readings only; every ``period`` it sends the ``bandwidth``
    heaviest cells of its belief histogram on :class:`BeliefGrid` to every robot it reaches. A
    robot that receives histograms ``h_1 … h_k`` (the latest of each sender) fuses them with
    its own ``h_0`` into ``p ∝ h_0^ω · h_1^ω ⋯ h_k^ω``, ``ω = 1 / (k + 1)``: each particle in
    cell c is reweighted by ``Π_s ((h_s(c) + a) / (h_0(c) + a))^ω`` and the set resampled to
    ``N``. The pseudo-count ``a = 1 / N`` (one particle's mass in every cell, on both sides)
    keeps sparse cells from draining: a cell holding one of robot j's particles holds at least
    that particle, while a teammate's independent sample of it is often empty, so unsmoothed
    ratios shrink thin regions at every fusion.
    """

    def __init__(
        self,
        filters: list[ParticleFilter],
        rngs: list[np.random.Generator],
        sensor: RFIDSensor,
        network: Network,
        window_steps: int,
        bandwidth: int,
        cell: float = 2.0,
    ) -> None:
        self.grid = BeliefGrid(network.floorplan, cell)
        super().__init__(filters, rngs, sensor, network, window_steps, bandwidth)

    def _init_state(self) -> None:
        self.fusions = 0

    def _payload(self, i: int) -> tuple[NDArray[np.intp], FloatArray]:
        """The ``bandwidth`` heaviest cells of robot i's belief histogram."""
        pf = self.filters[i]
        return self.grid.sparse(
            self.grid.masses(self.grid.index(pf.positions), pf.weights), self.bandwidth
        )

    def _receive(self, j: int, inbox: list[Message]) -> None:
        latest = {msg.sender: msg.payload for msg in inbox}  # FIFO: the last is the newest
        if latest:
            self._fuse(j, [self.grid.dense(*latest[s]) for s in sorted(latest)])

    def _fuse(self, j: int, received: list[FloatArray]) -> None:
        """Robot j's filter reweighted towards the geometric mean with ``received`` (C,)
        histograms, then resampled."""
        pf = self.filters[j]
        cells = self.grid.index(pf.positions)
        prior = 1.0 / pf.n_particles  # one particle's mass in every cell, on both sides
        own = np.log(self.grid.masses(cells, pf.weights) + prior)
        omega = 1.0 / (len(received) + 1)
        log_ratio = np.zeros_like(own)
        for hist in received:
            log_ratio += np.log(hist + prior) - own
        log_w = np.log(np.maximum(pf.weights, 1e-300)) + omega * log_ratio[cells]
        weights = np.exp(log_w - log_w.max())
        idx = systematic_sample(weights / weights.sum(), pf.n_particles, self.rngs[j])
        pf.set_particles(pf.positions[idx])
        self.fusions += 1

    def metrics(self) -> dict[str, int]:
        return {"geometric_fusions": self.fusions}


def make_fusion(
    name: str,
    filters: list[ParticleFilter],
    rngs: list[np.random.Generator],
    sensor: RFIDSensor,
    network: Network,
    window_steps: int,
    bandwidth: int,
    cell: float = 2.0,
) -> FusionStrategy:
    """The strategy named by ``comms.fusion`` (``cell`` [m]: the grid of ``geometric``)."""
    if name == "geometric":
        return GeometricFusion(filters, rngs, sensor, network, window_steps, bandwidth, cell)
    strategies: dict[str, type[ReadingsFusion] | type[ParticlesFusion]] = {
        "readings": ReadingsFusion,
        "particles": ParticlesFusion,
    }
    if name not in strategies:
        raise ValueError(
            f"comms.fusion must be one of {sorted([*strategies, 'geometric'])}, got {name!r}"
        )
    return strategies[name](filters, rngs, sensor, network, window_steps, bandwidth)
