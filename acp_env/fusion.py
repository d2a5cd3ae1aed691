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
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import ParticleFilter
from acp_env.comms import Message, Network
from acp_env.sensors import RFIDSensor

__all__ = ["FusionStrategy", "ParticlesFusion", "ReadingsFusion", "clone_filter", "make_fusion"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def clone_filter(pf: ParticleFilter) -> ParticleFilter:
    """An independent copy of ``pf`` (every array copied) sharing its immutable floor plan."""
    return copy.deepcopy(pf, memo={id(pf.floorplan): pf.floorplan})


def _copy_attributes(attributes: dict[str, Any]) -> dict[str, Any]:
    """``attributes`` with every array copied (its write flag kept); other values shared."""
    out = {}
    for key, value in attributes.items():
        if isinstance(value, np.ndarray):
            writeable = value.flags.writeable
            value = value.copy()
            value.flags.writeable = writeable
        out[key] = value
    return out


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


class FusionStrategy(Protocol):
    """What the decentralised belief calls once per env step."""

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
        ...

    def metrics(self) -> dict[str, int]:
        """Strategy counters for the episode metrics (numbers only)."""
        ...


@dataclass
class _Snapshot:
    """A robot filter's state and its generator's, saved before a step (for replay)."""

    pf_state: dict[str, Any]
    rng_state: Mapping[str, Any]


class ReadingsFusion:
    """Readings broadcast with acknowledgements; out-of-sequence readings replayed (see above).

    Book-keeping lives in ring buffers of ``R = window + latency + 2`` steps (slot ``s % R``):
    what was sensed (``_xy`` (R, m, 2) [m], ``_z`` (R, m)), and what each robot knows
    (``_known`` (m robots, R, m origins) bool). ``_acked[i, j]`` (m,) holds, per origin, the
    step up to which robot j last told robot i it knows every reading of its window.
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
        m = self.m = len(filters)
        self.window = window_steps
        self.bandwidth = bandwidth
        r = self.n_slots = window_steps + network.latency_steps + 2
        self._slot_step = np.full(r, -1, dtype=np.int64)  # which step each slot holds
        self._xy = np.zeros((r, m, 2))
        self._z = np.zeros((r, m), dtype=bool)
        self._known = np.zeros((m, r, m), dtype=bool)
        self._acked = np.full((m, m, m), -1, dtype=np.int64)
        self._saved: list[dict[int, _Snapshot]] = [{} for _ in range(m)]
        self.replays = 0  # out-of-sequence replays run
        self.replayed_steps = 0  # filter steps re-run by them

    # ------------------------------------------------------------------ one env step

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> list[Message]:
        self._record(step, positions, readings, alive)
        if self.network.is_broadcast_step(step):
            payloads = {}
            for i in map(int, np.flatnonzero(alive)):
                ack = self._ack(i, step)
                for j in range(self.m):
                    if j != i:
                        payloads[(i, j)] = (self._entries(i, j, step), ack)
            self.network.send(step, positions, alive, payloads, rng)
        delivered = self.network.deliver(step, alive)
        first = self._receive(delivered, step)
        for j in map(int, np.flatnonzero(alive)):
            self._advance(j, int(first[j]), step)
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

    def _entries(self, i: int, j: int, step: int) -> NDArray[np.int64]:
        """(k, 2) [step, origin] readings robot i knows and robot j has not acknowledged,
        oldest first (then by origin), at most ``bandwidth``."""
        steps, slots = self._window(step)
        fresh = self._known[i, slots] & (steps[:, None] > self._acked[i, j][None, :])
        rows, origins = np.nonzero(fresh)
        return np.stack([steps[rows], origins], axis=1)[: self.bandwidth]

    def _receive(self, delivered: list[Message], step: int) -> NDArray[np.int64]:
        """Take in this step's messages (all at once); returns (m,) the first step each robot
        must (re)run: the earliest step of a reading new to it, ``step`` if none."""
        first = np.full(self.m, step, dtype=np.int64)
        if not delivered:
            return first
        receivers = np.array([msg.receiver for msg in delivered])
        senders = np.array([msg.sender for msg in delivered])
        acks = np.stack([msg.payload[1] for msg in delivered])
        for k in range(len(delivered)):  # two messages of one link can arrive together
            np.maximum(
                self._acked[receivers[k], senders[k]],
                acks[k],
                out=self._acked[receivers[k], senders[k]],
            )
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
            pf.step(self._xy[slot][known], self._z[slot][known], self.sensor, rng)


class ParticlesFusion:
    """The authors' particle exchange with every reachable neighbour (see the module docstring)."""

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
        self.merges = 0

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> list[Message]:
        for j in map(int, np.flatnonzero(alive)):
            self.filters[j].step(
                positions[j : j + 1], readings[j : j + 1], self.sensor, self.rngs[j]
            )
        if self.network.is_broadcast_step(step):
            payloads: dict[tuple[int, int], Any] = {}
            for i in map(int, np.flatnonzero(alive)):
                pf = self.filters[i]
                k = min(self.bandwidth, pf.n_particles)
                sample = pf.positions[systematic_sample(pf.weights, k, self.rngs[i])]
                payloads.update({(i, j): sample for j in range(self.m) if j != i})
            self.network.send(step, positions, alive, payloads, rng)
        delivered = self.network.deliver(step, alive)
        inbox: list[list[FloatArray]] = [[] for _ in range(self.m)]
        for msg in delivered:
            if step - msg.sent_step > self.window:
                self.network.count_late()
            else:
                inbox[msg.receiver].append(msg.payload)
        for j, sets in enumerate(inbox):
            if sets:
                self._merge(j, sets)
        return delivered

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


def make_fusion(
    name: str,
    filters: list[ParticleFilter],
    rngs: list[np.random.Generator],
    sensor: RFIDSensor,
    network: Network,
    window_steps: int,
    bandwidth: int,
) -> FusionStrategy:
    """The strategy named by ``comms.fusion``."""
    strategies: dict[str, type[ReadingsFusion] | type[ParticlesFusion]] = {
        "readings": ReadingsFusion,
        "particles": ParticlesFusion,
    }
    if name not in strategies:
        raise ValueError(f"comms.fusion must be one of {sorted(strategies)}, got {name!r}")
    return strategies[name](filters, rngs, sensor, network, window_steps, bandwidth)
