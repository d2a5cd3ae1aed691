"""Robot physics with pymunk 7: static walls and barriers, velocity-driven robots, contact events.

Robots are dynamic circles pulled towards a velocity command by force-limited joints to a
kinematic control body (pymunk's "tank" pattern): a pivot joint with ``max_bias = 0`` acts as a
drive that matches velocities with at most ``max_force``, a gear joint turns the robot to its
heading. Walls push back through the contact solver, so a robot never tunnels through a wall, as
it would if ``body.velocity`` were overwritten.

Sub-steps. A contact is only found once shapes overlap, and a circle whose centre has crossed
the middle of a wall is pushed out on the far side. Each env step therefore runs at least
``episode.physics_substeps`` sub-steps, and as many more as keep a robot at full speed from
moving more than ``min(radius, wall_thickness) / 2`` in one
(:func:`acp_env.config.physics_substeps`), so that a robot's centre never reaches a wall; the
drive's force is capped so that it cannot overpower a wall (:func:`drive_force_limit`). The
scenario validator refuses combinations that would need more than :data:`MAX_SUBSTEPS`. Should
a robot still leave the region robots may be in, the step raises :class:`PhysicsError`, naming
it; positions are never clipped back.

Contact events (begin of contact) are counted per robot: robot–robot and robot–wall (walls and
the robot-only barriers at the doors of inaccessible rooms).

Speed. Each step reads and writes the bodies and steps the space through chipmunk's C functions
(pymunk's own ``pymunk._chipmunk.lib``, the calls its properties and ``Space.step`` make): the
properties build a ``Vec2d`` per read and ``Space.step`` manages deferred additions, removals and
post-step callbacks this world never uses, which together cost more than the physics.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from numpy.typing import NDArray
from pymunk._chipmunk import lib as chipmunk

from acp_env.backend import env_kernels
from acp_env.config import MAX_SUBSTEPS, RobotsConfig, physics_substeps
from acp_env.maps import FloorPlan, Rect

__all__ = ["MAX_SUBSTEPS", "PhysicsError", "World", "drive_force_limit", "physics_substeps"]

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


class PhysicsError(RuntimeError):
    """A robot left the region robots may be in: a physics bug, never a silent clip."""


DRIVE_BUDGET = 4.0  # the drive's impulse per sub-step is at most this x mass x max_speed


def drive_force_limit(max_force: float, mass: float, max_speed: float, h: float) -> float:
    """The drive's force limit [N]: ``max_force``, but at most ``DRIVE_BUDGET · m · v / h``,
    enough to change the velocity by ``4 v`` in one sub-step of ``h`` [s] (a command changes
    it by at most ``2 v``).

    pymunk solves the drive after the contacts in each solver iteration, so a drive with a
    budget to spare re-applies its full command after every contact has stopped the robot and
    pushes it into the wall by ``v h`` per sub-step (robots sank through walls with
    ``max_force = 1e5 N`` or a light ``mass``). With a budget of a few ``m v`` the drive spends
    it in the first iterations and the contacts have the last word. The cap changes nothing
    else: a drive that strong reaches any command within one sub-step either way, and no
    shipped scenario reaches it.
    """
    return min(max_force, DRIVE_BUDGET * mass * max_speed / h)


def _box(body: pymunk.Body, r: Rect) -> pymunk.Poly:
    return pymunk.Poly(body, [(r.x0, r.y0), (r.x1, r.y0), (r.x1, r.y1), (r.x0, r.y1)])


def _add_walls(space: pymunk.Space, rects: list[Rect]) -> None:
    """Static frictionless, inelastic boxes for ``rects`` (walls and robot-only barriers)."""
    for rect in rects:
        wall = _box(space.static_body, rect)
        wall.collision_type = WALL
        wall.friction = 0.0
        wall.elasticity = 0.0
        space.add(wall)


class World:
    """The pymunk space of one episode: walls, barriers and ``m`` robots."""

    def __init__(
        self,
        floorplan: FloorPlan,
        robots: RobotsConfig,
        dt: float,
        substeps: int,
    ) -> None:
        """``substeps``: the fewest pymunk steps per env step (:func:`physics_substeps` may
        run more)."""
        self.n_robots = robots.count
        self.radius = robots.radius  # [m]
        self.max_speed = robots.max_speed  # [m/s]
        self.dt = dt  # env step [s]
        self.substeps = physics_substeps(
            substeps, robots.max_speed, dt, robots.radius, floorplan.wall_thickness
        )
        self.floorplan = floorplan
        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = COLLISION_SLOP
        _add_walls(space, floorplan.walls + floorplan.barriers)
        self.bodies: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        drive_force = drive_force_limit(
            robots.max_force, robots.mass, robots.max_speed, self.dt / self.substeps
        )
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
            pivot.max_force = drive_force
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.error_bias = 0.0
            gear.max_bias = TURN_RATE
            gear.max_force = 50.0 * robots.max_force
            space.add(body, shape, control, pivot, gear)
            self.bodies.append(body)
            self.controls.append(control)
        self._rect_accessible = floorplan._free_accessible  # per free rectangle
        self.robot_robot_events = [0] * self.n_robots  # contact events of the current step
        self.robot_wall_events = [0] * self.n_robots
        space.on_collision(ROBOT, ROBOT, begin=_on_robot_robot, data=self)
        space.on_collision(ROBOT, WALL, begin=_on_robot_wall, data=self)
        self.positions: NDArray[np.float64]  # (m, 2) [m]
        self.velocities: NDArray[np.float64]  # (m, 2) [m/s]
        self.headings: NDArray[np.float64]  # (m,) [rad]
        self._read_bodies()

    def _read_bodies(self) -> None:
        """Positions, velocities and headings of every body, read in one pass (one array)."""
        rows = []
        for body in self.bodies:
            handle = body._body
            p, v = chipmunk.cpBodyGetPosition(handle), chipmunk.cpBodyGetVelocity(handle)
            rows.append((p.x, p.y, v.x, v.y, chipmunk.cpBodyGetAngle(handle)))
        state = np.array(rows, dtype=np.float64).reshape(-1, 5)
        self.positions = state[:, 0:2].copy()
        self.velocities = state[:, 2:4].copy()
        self.headings = state[:, 4].copy()

    def _check_inside(self) -> None:
        """Raise :class:`PhysicsError` if a robot's centre is outside the accessible region."""
        kernels = env_kernels()
        if kernels is not None:
            geometry = self.floorplan.kernel_geometry()
            i = kernels.first_outside(self.positions, self._rect_accessible, *geometry)
        else:
            rects = self.floorplan.free_rect_index(self.positions).tolist()
            accessible = self._rect_accessible.tolist()
            i = next((i for i, k in enumerate(rects) if k < 0 or not accessible[k]), -1)
        if i < 0:
            return
        x, y = self.positions[i]
        raise PhysicsError(
            f"robot_{i} left the accessible region: it is at ({x:.3f}, {y:.3f}) m after "
            f"{self.substeps} physics sub-steps of {self.dt / self.substeps:.3g} s "
            f"(max_speed {self.max_speed} m/s, radius {self.radius} m); please report "
            "this scenario"
        )

    def step(self, velocities: NDArray[np.float64]) -> tuple[list[int], list[int]]:
        """Drive every robot at ``velocities`` (m, 2) [m/s] for one env step.

        Returns the new robot–robot and robot–wall contact events per robot, m ints each.
        """
        self.robot_robot_events = [0] * self.n_robots
        self.robot_wall_events = [0] * self.n_robots
        commands = np.asarray(velocities, dtype=np.float64).tolist()  # Python floats: fast
        for control, body, (vx, vy) in zip(self.controls, self.bodies, commands, strict=True):
            handle = control._body
            chipmunk.cpBodySetVelocity(handle, (vx, vy))
            angle = chipmunk.cpBodyGetAngle(body._body)
            if vx * vx + vy * vy > 1e-6:
                # turn the short way: the gear joint drives body.angle to control.angle
                target = math.atan2(vy, vx)
                angle += (target - angle + math.pi) % (2.0 * math.pi) - math.pi
            chipmunk.cpBodySetAngle(handle, angle)
        h = self.dt / self.substeps
        space = self.space._space
        for _ in range(self.substeps):
            chipmunk.cpSpaceStep(space, h)
        self._read_bodies()
        self._check_inside()
        return self.robot_robot_events, self.robot_wall_events
