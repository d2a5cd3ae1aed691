"""A simulated radio network between the robots: per-link queues, range, walls, loss, latency.

Contract (all times are env steps of ``dt`` seconds; the config gives seconds):

* A robot broadcasts every ``period`` seconds (``period_steps`` env steps, from step 0). A
  broadcast is one message per other robot (unicast copies over per-link FIFO queues), each
  carrying a payload the fusion strategy builds for that receiver.
* A copy is **unreachable** (counted as dropped) when the receiver is farther than ``range`` [m]
  or, with ``line_of_sight``, a wall stands between the two robots at send time (the floor
  plan's segment test, the same one the particle filter uses for moves); a reachable copy is
  lost with probability ``drop``.
* A copy that survives is delivered ``latency_steps = ceil(latency / dt)`` steps after it was
  sent (0: the same step, before the filters update).
* Multi-hop relaying (``hops`` > 1): a copy that cannot reach its receiver directly is relayed
  by working teammates, over the fewest links, if some route of at most ``hops`` links exists
  among the links that carry this broadcast (in reach, and not lost in its draw: a link's
  draw ``[a, b]`` decides every copy it carries now). Each link of the route adds the latency;
  every retransmission by a relay is counted (``relayed``), and carries the same payload, at
  most ``bandwidth`` items, like the first. ``hops = 1`` is direct links only.
* Randomness: one ``rng.random((m, m))`` draw per broadcast step, made whether or not a link is
  in range, so the stream of the episode's generator advances the same way whatever the robots'
  positions (episodes are reproducible bit for bit).

Counters (episode totals, and the current step's in :attr:`Network.step_counts`): ``sent``,
``delivered``, ``dropped`` (unreachable or lost), ``late`` (delivered but too old for the
fusion strategy to use; the strategy reports those through :meth:`Network.count_late`), and
``relayed`` (retransmissions by relays: the bandwidth that multi-hop routes cost).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from acp_env.config import CommsConfig
from acp_env.maps import FloorPlan

__all__ = ["COUNTERS", "Message", "Network", "hop_counts", "steps_of"]

COUNTERS = ("sent", "delivered", "dropped", "late", "relayed")


def steps_of(seconds: float, dt: float) -> int:
    """Whole env steps covering ``seconds`` (rounded up, with a tolerance for float error)."""
    return max(0, math.ceil(seconds / dt - 1e-9))


def hop_counts(
    up: NDArray[np.bool_], relays: NDArray[np.bool_], max_hops: int
) -> NDArray[np.int64]:
    """(m, m) fewest links from robot i to robot j over the links ``up`` (m, m) bool, passing
    only through robots with ``relays`` (m,) bool; 0 where no route of at most ``max_hops``
    links exists (and on the diagonal)."""
    m = len(up)
    hops = np.where(up, 1, 0).astype(np.int64)
    through = (up & relays[:, None]).astype(np.int64)  # only working robots forward
    for h in range(2, max_hops + 1):
        reached = (hops > 0).astype(np.int64) @ through > 0
        new = reached & (hops == 0)
        new[np.arange(m), np.arange(m)] = False
        if not new.any():
            break
        hops[new] = h
    np.fill_diagonal(hops, 0)
    return hops


@dataclass(frozen=True)
class Message:
    """One copy of a broadcast on the link ``sender → receiver``."""

    sender: int
    receiver: int
    sent_step: int
    deliver_step: int
    payload: Any = field(compare=False)
    sender_xy: tuple[float, float] = (math.nan, math.nan)  # where the sender was [m]
    hops: int = 1  # links travelled


class Network:
    """Per-link message queues among ``n_robots`` robots, with the loss model of ``config``."""

    def __init__(self, config: CommsConfig, floorplan: FloorPlan, n_robots: int, dt: float) -> None:
        self.config = config
        self.floorplan = floorplan
        self.n_robots = n_robots
        self.dt = dt  # [s]
        self.period_steps = max(1, round(config.period / dt))
        self.latency_steps = steps_of(config.latency, dt)
        self.range = config.range  # [m]
        self.queues: list[list[deque[Message]]] = [
            [deque() for _ in range(n_robots)] for _ in range(n_robots)
        ]
        self.totals = dict.fromkeys(COUNTERS, 0)
        self.step_counts = dict.fromkeys(COUNTERS, 0)
        self.received = np.zeros(n_robots, dtype=np.int64)  # messages delivered to each robot

    def is_broadcast_step(self, step: int) -> bool:
        return step % self.period_steps == 0

    def new_step(self) -> None:
        """Zero the per-step counters (called once at the start of every env step)."""
        self.step_counts = dict.fromkeys(COUNTERS, 0)

    def _count(self, key: str, n: int = 1) -> None:
        self.totals[key] += n
        self.step_counts[key] += n

    def count_late(self, n: int = 1) -> None:
        """The fusion strategy found ``n`` delivered messages too old to use."""
        self._count("late", n)

    def reachable(self, positions: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(m, m) bool: ``[i, j]`` where a message from robot i can reach robot j now.

        ``positions`` (m, 2) [m]. The diagonal is False. Symmetric.
        """
        m = len(positions)
        if self.range == math.inf and not self.config.line_of_sight:
            return ~np.eye(m, dtype=bool)
        diff = positions[:, None, :] - positions[None, :, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        links = dist <= self.range
        np.fill_diagonal(links, False)
        if self.config.line_of_sight:
            i, j = np.nonzero(np.triu(links))
            if len(i):
                free = self.floorplan.segments_free(positions[i], positions[j])
                blocked = np.zeros((m, m), dtype=bool)
                blocked[i[~free], j[~free]] = True
                links &= ~(blocked | blocked.T)
        return links

    def in_reach(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(n,) bool: whether a link from each of ``a`` (n, 2) [m] to ``b`` (n, 2) [m] would
        be in reach (within ``range``; with ``line_of_sight``, no wall between)."""
        d = a - b
        ok: NDArray[np.bool_] = np.hypot(d[:, 0], d[:, 1]) <= self.range
        if self.config.line_of_sight and ok.any():
            ok[ok] = self.floorplan.segments_free(a[ok], b[ok])
        return ok

    def send(
        self,
        step: int,
        positions: NDArray[np.float64],
        senders: NDArray[np.bool_],
        payloads: dict[tuple[int, int], Any],
        rng: np.random.Generator,
    ) -> None:
        """Broadcast at ``step``: ``payloads[(i, j)]`` from every robot i with ``senders[i]``.

        Receivers that failed still get queued copies (the sender cannot know); they are counted
        as dropped when due. One ``(m, m)`` uniform draw decides losses (see the module
        docstring).
        """
        losses = rng.random((self.n_robots, self.n_robots)) < self.config.drop
        up = self.reachable(positions) & ~losses
        hops = hop_counts(up, senders, self.config.hops) if self.config.hops > 1 else up
        for (i, j), payload in payloads.items():
            if not senders[i]:
                continue
            self._count("sent")
            n_hops = int(hops[i, j])
            if not n_hops:
                self._count("dropped")
                continue
            self._count("relayed", n_hops - 1)
            xy = (float(positions[i, 0]), float(positions[i, 1]))
            due = step + n_hops * self.latency_steps
            self._enqueue(Message(i, j, step, due, payload, xy, n_hops))

    def _enqueue(self, msg: Message) -> None:
        """Queue ``msg`` on its link in delivery order (a relayed copy may be due after a
        later direct one; among equals, the order of sending)."""
        queue = self.queues[msg.sender][msg.receiver]
        k = len(queue)
        while k and queue[k - 1].deliver_step > msg.deliver_step:
            k -= 1
        queue.insert(k, msg)

    def deliver(self, step: int, receivers: NDArray[np.bool_]) -> list[Message]:
        """Every message due by ``step`` to a live receiver, in (receiver, sender, send) order
        (those due to a failed receiver are counted as dropped)."""
        out: list[Message] = []
        for j in range(self.n_robots):
            for i in range(self.n_robots):
                queue = self.queues[i][j]
                while queue and queue[0].deliver_step <= step:
                    msg = queue.popleft()
                    if receivers[j]:
                        out.append(msg)
                        self._count("delivered")
                        self.received[j] += 1
                    else:
                        self._count("dropped")  # the receiver has failed
        return out
