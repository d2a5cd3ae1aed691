"""The target: a child who stays in a room, wanders inside it, and now and then changes room.

Inside a room the child does a random walk (N(0, σ²) per axis per env step), kept ``margin``
clear of the walls (a step that would leave that zone is rejected). At a rate of
``room_change_rate`` per second the child picks one of the room's doors and walks at ``speed``
to the next room: to the doorway, through it, and a little way in. The child can be in rooms the
robots cannot enter, and is never inside a wall.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from acp_env.config import TargetConfig
from acp_env.maps import FloorPlan, Rect

__all__ = ["Target"]


def _shrink(r: Rect, margin: float) -> Rect:
    m_x = min(margin, 0.49 * (r.x1 - r.x0))
    m_y = min(margin, 0.49 * (r.y1 - r.y0))
    return Rect(r.x0 + m_x, r.x1 - m_x, r.y0 + m_y, r.y1 - m_y)


class Target:
    """State of the true target; privileged (evaluation and rendering only)."""

    def __init__(
        self,
        floorplan: FloorPlan,
        config: TargetConfig,
        rng: np.random.Generator,
    ) -> None:
        self.floorplan = floorplan
        self.config = config
        self.sigma = config.sigma  # [m] per step
        self.speed = config.speed  # [m/s]
        self.rate = config.room_change_rate  # [1/s]
        self.zones = [_shrink(r, config.margin) for r in floorplan.rooms]
        name = config.start_rooms[int(rng.integers(len(config.start_rooms)))]
        self.room = floorplan.room_names.index(name)
        z = self.zones[self.room]
        self.position = np.array([rng.uniform(z.x0, z.x1), rng.uniform(z.y0, z.y1)])
        self.waypoints: list[NDArray[np.float64]] = []
        self.room_changes = 0

    def _route(self, door_index: int) -> tuple[int, list[NDArray[np.float64]]]:
        door = self.floorplan.doors[door_index]
        nxt = door.b if door.a == self.room else door.a
        cx, cy = door.rect.center
        points = []
        for room in (self.room, nxt):
            z = self.zones[room]
            # the point of the room's zone straight in front of the door
            points.append(np.array([min(max(cx, z.x0), z.x1), min(max(cy, z.y0), z.y1)]))
        # slide inside the room to the front of the door, cross it, step into the next room
        return nxt, [points[0], np.array([cx, cy]), points[1]]

    def step(self, dt: float, rng: np.random.Generator) -> None:
        """Advance the target by ``dt`` seconds."""
        if self.waypoints:
            self._walk(self.speed * dt)
            return
        doors = self.floorplan.room_doors[self.room]
        if doors and self.rate > 0 and rng.random() < -math.expm1(-self.rate * dt):
            self.room, self.waypoints = self._route(doors[int(rng.integers(len(doors)))])
            self.room_changes += 1
            self._walk(self.speed * dt)
            return
        if self.sigma > 0:
            proposal = self.position + rng.normal(0.0, self.sigma, 2)
            z = self.zones[self.room]
            if z.x0 <= proposal[0] <= z.x1 and z.y0 <= proposal[1] <= z.y1:
                self.position = proposal

    def _walk(self, distance: float) -> None:
        while self.waypoints and distance > 0:
            goal = self.waypoints[0]
            gap = float(np.hypot(*(goal - self.position)))
            if gap <= distance:
                self.position = goal.copy()
                self.waypoints.pop(0)
                distance -= gap
            else:
                self.position = self.position + (goal - self.position) * (distance / gap)
                distance = 0.0
