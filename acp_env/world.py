"""Robot physics with pymunk 7: static walls and barriers, velocity-driven robots, contact events.

Robots are dynamic circles pulled towards a velocity command by force-limited joints to a
kinematic control body (pymunk's "tank" pattern): a pivot joint with ``max_bias = 0`` acts as a
drive that matches velocities with at most ``max_force``, a gear joint turns the robot to its
heading. Walls push back through the contact solver, so a robot never tunnels through a wall, as
it would if ``body.velocity`` were overwritten. Each env step runs a fixed number of sub-steps.

Contact events (begin of contact) are counted per robot: robot–robot and robot–wall (walls and
the robot-only barriers at the doors of inaccessible rooms).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray

from acp_env.config import RobotsConfig
from acp_env.maps import FloorPlan, Rect

__all__ = ["World"]

ROBOT, WALL = 1, 2  # pymunk collision types
TURN_RATE = 6.0  # [rad/s] gear joint correction speed towards the commanded heading
COLLISION_SLOP = 0.01  # [m] overlap the contact solver tolerates (pymunk's 0.1 suits pixels)


def _on_robot_robot(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    for shape in arbiter.shapes:
        world.robot_robot_events[shape.robot_index] += 1


def _on_robot_wall(arbiter: pymunk.Arbiter, space: pymunk.Space, world: World) -> None:
    for shape in arbiter.shapes:
        if shape.collision_type == ROBOT:
            world.robot_wall_events[shape.robot_index] += 1


def _box(body: pymunk.Body, r: Rect) -> pymunk.Poly:
    return pymunk.Poly(body, [(r.x0, r.y0), (r.x1, r.y0), (r.x1, r.y1), (r.x0, r.y1)])


class World:
    """The pymunk space of one episode: walls, barriers and ``m`` robots."""

    def __init__(
        self,
        floorplan: FloorPlan,
        robots: RobotsConfig,
        dt: float,
        substeps: int,
    ) -> None:
        self.n_robots = robots.count
        self.radius = robots.radius  # [m]
        self.max_speed = robots.max_speed  # [m/s]
        self.dt = dt  # env step [s]
        self.substeps = substeps
        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = COLLISION_SLOP
        for rect in floorplan.walls + floorplan.barriers:
            wall = _box(space.static_body, rect)
            wall.collision_type = WALL
            wall.friction = 0.0
            wall.elasticity = 0.0
            space.add(wall)
        self.bodies: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        moment = pymunk.moment_for_circle(robots.mass, 0.0, robots.radius)
        for i, (x, y) in enumerate(robots.starts[: robots.count]):
            body = pymunk.Body(robots.mass, moment)
            body.position = (x, y)
            shape = pymunk.Circle(body, robots.radius)
            shape.collision_type = ROBOT
            shape.robot_index = i
            shape.friction = 0.0
            shape.elasticity = 0.0
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = (x, y)
            pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
            pivot.max_bias = 0.0  # no positional correction: a pure velocity drive
            pivot.max_force = robots.max_force
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.error_bias = 0.0
            gear.max_bias = TURN_RATE
            gear.max_force = 50.0 * robots.max_force
            space.add(body, shape, control, pivot, gear)
            self.bodies.append(body)
            self.controls.append(control)
        self.robot_robot_events = np.zeros(self.n_robots, dtype=np.int64)
        self.robot_wall_events = np.zeros(self.n_robots, dtype=np.int64)
        space.on_collision(ROBOT, ROBOT, begin=_on_robot_robot, data=self)
        space.on_collision(ROBOT, WALL, begin=_on_robot_wall, data=self)
        self.positions: NDArray[np.float64]  # (m, 2) [m]
        self.velocities: NDArray[np.float64]  # (m, 2) [m/s]
        self.headings: NDArray[np.float64]  # (m,) [rad]
        self._read_bodies()

    def _read_bodies(self) -> None:
        bodies = self.bodies
        self.positions = np.array([b.position for b in bodies], dtype=np.float64)
        self.velocities = np.array([b.velocity for b in bodies], dtype=np.float64)
        self.headings = np.array([b.angle for b in bodies], dtype=np.float64)

    def step(self, velocities: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Drive every robot at ``velocities`` (m, 2) [m/s] for one env step.

        Returns the new robot–robot and robot–wall contact events per robot, (m,) each.
        """
        self.robot_robot_events[:] = 0
        self.robot_wall_events[:] = 0
        for control, body, (vx, vy) in zip(self.controls, self.bodies, velocities, strict=True):
            control.velocity = (float(vx), float(vy))
            if vx * vx + vy * vy > 1e-6:
                # turn the short way: the gear joint drives body.angle to control.angle
                target = math.atan2(vy, vx)
                delta = (target - body.angle + math.pi) % (2.0 * math.pi) - math.pi
                control.angle = body.angle + delta
            else:
                control.angle = body.angle
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            self.space.step(h)
        self._read_bodies()
        return self.robot_robot_events.copy(), self.robot_wall_events.copy()
