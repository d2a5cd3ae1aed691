"""Where each robot's belief comes from: the shared filter, or one filter per robot over a network.

The env calls a belief source once per step and asks it for the filter each robot plans and is
rewarded on (``filters[i]``), the team each robot believes alive, and the extra infos and
episode metrics of its mode. ``belief.mode`` chooses:

``shared`` (:class:`SharedBeliefs`)
    The paper: one filter fed by every live robot's reading at once, with the env's generator
    (bit for bit the env before belief modes existed). Every robot knows at once who is alive.

``decentralised`` (:class:`DecentralisedBeliefs`)
    Every robot owns a :class:`~acp_env.belief.ParticleFilter`, fed through the simulated network
    (:mod:`acp_env.comms`) by a fusion strategy (:mod:`acp_env.fusion`). The env's ``belief``
    stays the oracle: a shared filter fed every live reading, on which completion is measured.
    At reset one integer is drawn from the episode's generator to seed the filter noise; the
    oracle and every robot filter start from the same particles with generators in that same
    state, so that with a perfect network the ``readings`` fusion reproduces the oracle bit for
    bit. A robot believes a teammate alive while it has heard from it within ``comms.timeout``
    seconds, directly or (``readings`` fusion) through a relayed reading of it; a teammate cut
    off from the whole team looks failed too: the robot cannot tell (``comms.liveness:
    heard``, the default). With ``comms.liveness: in_range`` only the silent steps spent
    within reach (range, and walls with ``line_of_sight``) of the place the teammate was last
    heard of count towards the timeout: a failed robot stays where it failed, so a teammate
    that comes within reach of it and hears nothing finds out, while a working teammate that
    has moved out of range is not taken for failed (and DWAA keeps dividing among it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from acp_env.belief import ParticleFilter
from acp_env.comms import COUNTERS, Message, Network, steps_of
from acp_env.config import ScenarioConfig
from acp_env.fusion import FusionStrategy, ReadingsFusion, clone_filter, make_fusion
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

__all__ = ["BeliefSource", "DecentralisedBeliefs", "SharedBeliefs", "make_belief_source"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class BeliefSource(ABC):
    """What the env needs from a belief mode; the defaults are the shared mode's answers.

    ``filters[i]`` is the filter robot i plans and is rewarded on; ``shared`` is True when every
    entry of ``filters`` is the oracle ``oracle`` (the env's ``belief``).
    """

    shared: bool

    def __init__(self, oracle: ParticleFilter, sensor: RFIDSensor, n_robots: int) -> None:
        self.oracle = oracle
        self.sensor = sensor
        self.filters: list[ParticleFilter] = [oracle] * n_robots
        self._alive = np.ones(n_robots, dtype=bool)

    @abstractmethod
    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> None:
        """One filter iteration of step ``step`` (0-based) with the live robots' readings
        (``readings``, ``alive`` (m,) bool; ``positions`` (m, 2) [m])."""

    def believed_alive(self, i: int) -> BoolArray:
        """(m,) bool: the teammates robot i believes are working (itself included)."""
        return self._alive.copy()

    def same_as_oracle(self) -> BoolArray:
        """(m,) bool: whose filter is known to equal the oracle's now, bit for bit (the env
        then reuses the oracle's summaries and raster instead of recomputing them)."""
        return np.ones(len(self.filters), dtype=bool)

    def agreed_belief(
        self, i: int, every_s: float = 1.0, lag_s: float | None = None
    ) -> ParticleFilter:
        """A belief robot i expects its teammates to hold too (for allocation)."""
        return self.filters[i]

    def agent_info(self, i: int) -> dict[str, int]:
        """Extra per-step infos of robot i (numbers only; a fixed key set per mode)."""
        return {}

    def metrics(self) -> dict[str, int]:
        """Extra episode metrics (numbers only)."""
        return {}


class SharedBeliefs(BeliefSource):
    """The paper's shared filter; teammates' failures are known at once."""

    shared = True

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> None:
        self._alive = alive.copy()
        if alive.all():
            self.oracle.step(positions, readings, self.sensor, rng)
        else:
            self.oracle.step(positions[alive], readings[alive], self.sensor, rng)


class DecentralisedBeliefs(BeliefSource):
    """One filter per robot over the simulated network, beside the oracle (see module doc)."""

    shared = False

    def __init__(
        self,
        config: ScenarioConfig,
        floorplan: FloorPlan,
        sensor: RFIDSensor,
        oracle: ParticleFilter,
        rng: np.random.Generator,
    ) -> None:
        m, dt = config.robots.count, config.episode.dt
        comms = config.comms
        super().__init__(oracle, sensor, m)
        self.dt = dt  # [s]
        seed = int(rng.integers(2**63))  # the only draw at reset: the filters' noise stream
        self.oracle_rng = np.random.default_rng(seed)
        self.rngs = [np.random.default_rng(seed) for _ in range(m)]
        self.filters = [clone_filter(oracle) for _ in range(m)]
        self.network = Network(comms, floorplan, m, dt)
        self.fusion: FusionStrategy = make_fusion(
            comms.fusion,
            self.filters,
            self.rngs,
            sensor,
            self.network,
            steps_of(comms.window, dt),
            comms.bandwidth,
            comms.cell,
        )
        if isinstance(self.fusion, ReadingsFusion):
            self.fusion.attach_oracle(oracle, self.oracle_rng)
        self.timeout_steps = steps_of(comms.timeout, dt)
        self._heard = np.zeros((m, m), dtype=np.int64)  # [j, i]: last step j heard from i
        self._step = -1  # the last step run (-1: none yet, the filters hold the prior)
        # liveness "in_range": per [j, k], the step and place of j's latest news of k (the
        # starts at first), and the steps since then that j spent within reach of that place
        self.liveness = comms.liveness
        self._news_step = np.full((m, m), -1, dtype=np.int64)
        self._news_xy = np.broadcast_to(np.array(config.robots.starts[:m], float), (m, m, 2)).copy()
        self._silent = np.zeros((m, m), dtype=np.int64)
        self.m = m
        self._believed: tuple[int, BoolArray] | None = None  # (step, (m, m)) of believed_alive

    def step(
        self,
        step: int,
        positions: FloatArray,
        readings: BoolArray,
        alive: BoolArray,
        rng: np.random.Generator,
    ) -> None:
        self._alive = alive.copy()
        self._step = step
        self._believed = None
        self.network.new_step()
        if isinstance(self.fusion, ReadingsFusion):
            self.fusion.before_oracle_step()
        self.oracle.step(positions[alive], readings[alive], self.sensor, self.oracle_rng)
        delivered = self.fusion.step(step, positions, readings, alive, rng)
        for msg in delivered:
            self._heard[msg.receiver, msg.sender] = step
        if self.liveness == "in_range":
            self._count_silence(step, positions, delivered)

    def _count_silence(self, step: int, positions: FloatArray, delivered: list[Message]) -> None:
        """Liveness ``in_range``: move each robot's latest news of each teammate (messages,
        and with ``readings`` the relayed readings, which carry where the teammate was), then
        count a silent step for every pair whose teammate's last known place is within reach
        of the robot now (range and walls as the network's links)."""
        news_step, news_xy = self._news_step.copy(), self._news_xy
        for msg in delivered:
            if msg.sent_step >= news_step[msg.receiver, msg.sender]:
                news_step[msg.receiver, msg.sender] = msg.sent_step
                news_xy[msg.receiver, msg.sender] = msg.sender_xy
        if isinstance(self.fusion, ReadingsFusion):
            for j in range(len(self.filters)):
                latest, xy = self.fusion.latest_known_xy(j, step)
                newer = latest > news_step[j]
                news_step[j, newer] = latest[newer]
                news_xy[j, newer] = xy[newer]
        fresh = news_step > self._news_step
        self._news_step = news_step
        m = len(positions)
        here = np.broadcast_to(positions[:, None, :], (m, m, 2)).reshape(-1, 2)
        reach = self.network.in_reach(here, news_xy.reshape(-1, 2)).reshape(m, m)
        self._silent = np.where(fresh, 0, self._silent + reach)

    def same_as_oracle(self) -> BoolArray:
        if isinstance(self.fusion, ReadingsFusion):
            return self.fusion.in_sync.copy()
        return np.zeros(len(self.filters), dtype=bool)

    def believed_alive(self, i: int) -> BoolArray:
        if self._believed is None or self._believed[0] != self._step:  # once per step
            self._believed = (self._step, np.stack([self._believes(j) for j in range(self.m)]))
        row: BoolArray = self._believed[1][i].copy()
        return row

    def _believes(self, i: int) -> BoolArray:
        """:meth:`believed_alive` computed afresh."""
        if self._step < 0:
            return self._alive.copy()
        if self.liveness == "in_range":
            believed_in_range: NDArray[np.bool_] = self._silent[i] <= self.timeout_steps
            believed_in_range[i] = self._alive[i]
            return believed_in_range
        last = self._heard[i]
        if isinstance(self.fusion, ReadingsFusion):  # relayed readings prove life too
            last = np.maximum(last, self.fusion.latest_known(i, self._step))
        believed: NDArray[np.bool_] = self._step - last <= self.timeout_steps
        believed[i] = self._alive[i]
        return believed

    def agreed_belief(
        self, i: int, every_s: float = 1.0, lag_s: float | None = None
    ) -> ParticleFilter:
        """The belief robot i can expect its teammates to hold too, to allocate on.

        With the ``readings`` fusion: a copy of robot i's filter after step ``s*``, the last
        step of a grid of ``every_s`` seconds at least ``lag_s`` old (default: the latency plus
        three broadcast periods). ``s*`` depends on the clock only, so every robot picks the same
        one; robots holding the same readings through ``s*`` hold the same filter there, bit
        for bit (the replay makes it so), so they divide the same coordination variables.
        Before the first grid step, ``s*`` is the common prior of the reset.
        Its own current filter instead when it does not hold every reading of the teammates it
        believes alive through ``s*``, when ``s*`` is older than the replay window, and with the
        ``particles`` fusion.
        """
        fusion = self.fusion
        if not isinstance(fusion, ReadingsFusion):
            return self.filters[i]
        comms = self.network.config
        lag = comms.latency + 3 * comms.period if lag_s is None else lag_s
        every = max(1, round(every_s / self.dt))
        step = self._step
        # after step `agreed`; -1: the prior every robot starts from, before the first step
        agreed = max(-1, (step - steps_of(lag, self.dt) + 1) // every * every - 1)
        if agreed + 1 < step - fusion.window:
            return self.filters[i]
        if agreed >= 0 and fusion.complete_through(i, self.believed_alive(i), step) < agreed:
            return self.filters[i]
        return fusion.state_after(i, agreed, step)

    def agent_info(self, i: int) -> dict[str, int]:
        counts = self.network.step_counts
        return {
            "msgs_delivered": counts["delivered"],
            "msgs_dropped": counts["dropped"],
            "msgs_late": counts["late"],
            "msgs_relayed": counts["relayed"],
            "teammates_believed_alive": int(self.believed_alive(i).sum()) - 1,
        }

    def metrics(self) -> dict[str, int]:
        out = {f"msgs_{key}": self.network.totals[key] for key in COUNTERS}
        out.update(self.fusion.metrics())
        for i, pf in enumerate(self.filters):
            out[f"robot{i}_pf_collapses"] = pf.n_collapses
        return out


def make_belief_source(
    config: ScenarioConfig,
    floorplan: FloorPlan,
    sensor: RFIDSensor,
    oracle: ParticleFilter,
    rng: np.random.Generator,
) -> SharedBeliefs | DecentralisedBeliefs:
    """The source of ``belief.mode``; ``oracle`` is the env's shared filter."""
    if config.belief.mode == "shared":
        return SharedBeliefs(oracle, sensor, config.robots.count)
    return DecentralisedBeliefs(config, floorplan, sensor, oracle, rng)
