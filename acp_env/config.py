"""Scenario configuration: typed, frozen, validated models loaded from YAML.

A scenario is one YAML file in ``configs/scenarios/`` (or any path). Every block is a frozen
pydantic model with ``extra="forbid"`` and bounds on every number, so a typo, a wrong type or an
out-of-range value fails at load time with a message that names the field path::

    >>> load_scenario("two_rooms", overrides={"filter.n_particles": 0})
    Traceback (most recent call last):
    acp_env.config.ScenarioError: scenario 'two_rooms' is invalid:
      filter.n_particles: Input should be greater than or equal to 1 (got 0)

Variants are made by copying with changes (``load_scenario(name, overrides={...})`` or
``cfg.model_copy(update=...)``), never by mutation. Units: metres, seconds, radians.
"""

from __future__ import annotations

import copy
import math
import re
import types
from collections.abc import Mapping
from importlib import resources
from numbers import Integral, Real
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from acp_env.yaml_io import safe_load_yaml, short_repr

__all__ = [
    "MAX_GRID_CELLS",
    "MAX_RASTER_CELLS",
    "MAX_SUBSTEPS",
    "SENSOR_PRESETS",
    "BeliefConfig",
    "CommsConfig",
    "CoordinationConfig",
    "DoorConfig",
    "EpisodeConfig",
    "FailureConfig",
    "FilterConfig",
    "FrozenConfig",
    "MapConfig",
    "ObservationConfig",
    "RewardConfig",
    "RobotsConfig",
    "RoomConfig",
    "ScenarioConfig",
    "ScenarioError",
    "SensorConfig",
    "TargetConfig",
    "apply_overrides",
    "config_dir",
    "format_validation_error",
    "list_scenarios",
    "load_scenario",
    "physics_substeps",
    "raster_shape",
    "read_config_file",
    "safe_load_yaml",
    "validate_scenario",
]


class ScenarioError(ValueError):
    """A scenario (or override) is invalid; the message names each bad field and what it expects."""


def _numbers_only(annotation: Any, value: Any, where: str) -> None:
    """Refuse what pydantic's lax mode would coerce into a number: ``true`` for a count,
    ``"3"`` for 3, ``2.5`` (or ``3.0``) for an integer; recurses into tuples and lists of
    numbers. NumPy scalars are numbers (``np.int64(3)`` is a count), NumPy booleans are not."""
    origin = get_origin(annotation)
    if origin in (tuple, list) and isinstance(value, list | tuple):
        args = [a for a in get_args(annotation) if a is not Ellipsis]
        for k, item in enumerate(value):
            if args:
                _numbers_only(args[min(k, len(args) - 1)], item, f"{where}item {k}: ")
        return
    if origin is Annotated:
        _numbers_only(get_args(annotation)[0], value, where)
        return
    if origin in (Union, types.UnionType):  # e.g. ``int | None``: check against the number
        numbers = [a for a in get_args(annotation) if a in (int, float)]
        others = [a for a in get_args(annotation) if a not in (int, float, type(None))]
        if value is not None and len(numbers) == 1 and not others:
            _numbers_only(numbers[0], value, where)
        return
    if annotation is int and (isinstance(value, bool) or not isinstance(value, Integral)):
        raise ValueError(
            f"{where}expected an integer, got {type(value).__name__} {short_repr(value)}"
        )
    if annotation is float and (isinstance(value, bool) or not isinstance(value, Real)):
        raise ValueError(
            f"{where}expected a number, got {type(value).__name__} {short_repr(value)}"
        )


class FrozenConfig(BaseModel):
    """Base of every config block (scenario, experiment, training): frozen, unknown keys
    forbidden, and numeric fields take numbers only (:func:`_numbers_only`)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @field_validator("*", mode="before")
    @classmethod
    def _strict_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        """Numeric fields take numbers only (YAML ``true`` or ``"3"`` are errors, not 1 and 3)."""
        if info.field_name is not None:
            _numbers_only(cls.model_fields[info.field_name].annotation, value, "")
        return value


_Frozen = FrozenConfig


Metres = Annotated[float, Field(allow_inf_nan=False)]
Point = tuple[Metres, Metres]
Interval = tuple[Metres, Metres]


class RoomConfig(_Frozen):
    """An axis-aligned rectangular room; ``x`` and ``y`` are the interior extents [m]."""

    name: str = Field(min_length=1)
    x: Interval
    y: Interval
    accessible: bool = True  # False: robots cannot enter (its doors get robot-only barriers)

    @model_validator(mode="after")
    def _extent(self) -> RoomConfig:
        for axis, (lo, hi) in (("x", self.x), ("y", self.y)):
            if not hi - lo >= 0.5:
                raise ValueError(
                    f"room '{self.name}': {axis} must be [low, high] with high - low "
                    f">= 0.5 m, got {list((lo, hi))}"
                )
        return self


class DoorConfig(_Frozen):
    """A gap in the wall between two rooms.

    ``at`` is the door centre along the shared wall (the y coordinate for rooms side by side in x,
    the x coordinate for rooms above one another) [m]; ``width`` is the opening [m].
    """

    rooms: tuple[str, str]
    at: Metres
    width: float = Field(default=1.0, ge=0.4, le=10.0)


MAX_RASTER_CELLS = 2048 * 2048
"""The most cells of the map raster (``map.cell_size``; the hospital's is 405 x 1812 = 0.73 M):
a 100 x 100 m floor at 5 cm, or 300 x 300 m at 15 cm, fits. An env with PF-DWAA peaks at ~70
bytes per cell (peak RSS of building the env, reset, PF-DWAA for 5 steps): two_rooms at 1 cm
(3.7 M cells) 341 MB, the hospital at 5 cm 128 MB."""
MAX_GRID_CELLS = 1_000_000
"""The most cells of the belief raster of the observation (``observation.cell``; float32 per
robot per step) and of the histogram of the spatial entropy (``reward.entropy_cell``)."""


def raster_shape(extent_x: float, extent_y: float, cell: float) -> tuple[int, int]:
    """(rows, cols) of a raster of ``cell`` [m] over ``extent_x`` x ``extent_y`` [m]."""
    return math.ceil(extent_y / cell), math.ceil(extent_x / cell)


class MapConfig(_Frozen):
    rooms: list[RoomConfig] = Field(min_length=1)
    doors: list[DoorConfig] = Field(default_factory=list)
    wall_thickness: float = Field(default=0.3, ge=0.3, le=2.0)  # [m]
    cell_size: float = Field(default=0.05, ge=0.01, le=0.5)  # raster cell [m]

    @model_validator(mode="after")
    def _names(self) -> MapConfig:
        names = [r.name for r in self.rooms]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"room names must be unique, repeated: {dupes}")
        for k, door in enumerate(self.doors):
            for name in door.rooms:
                if name not in names:
                    raise ValueError(f"doors[{k}].rooms: unknown room '{name}', rooms are {names}")
            if door.rooms[0] == door.rooms[1]:
                raise ValueError(f"doors[{k}].rooms: a door joins two different rooms")
            for j, other in enumerate(self.doors[:k]):
                if set(other.rooms) == set(door.rooms) and (
                    abs(other.at - door.at) < 0.5 * (other.width + door.width)
                ):
                    raise ValueError(
                        f"doors[{k}] overlaps doors[{j}]: both join {sorted(door.rooms)} at "
                        f"{door.at} and {other.at} (widths {door.width}, {other.width}); "
                        "merge them into one door or move one"
                    )
        rows, cols = raster_shape(*self.extent, self.cell_size)
        if rows * cols > MAX_RASTER_CELLS:
            raise ValueError(
                f"the map raster would have {rows} x {cols} = {rows * cols:,} cells "
                f"({self.extent[0]:.4g} x {self.extent[1]:.4g} m of rooms and walls at "
                f"cell_size {self.cell_size} m); at most {MAX_RASTER_CELLS:,}: use a larger "
                "map.cell_size or a smaller map"
            )
        return self

    @property
    def extent(self) -> tuple[float, float]:
        """Width and height [m] of the rooms and their walls: what the rasters cover."""
        t = self.wall_thickness
        x0 = min(r.x[0] for r in self.rooms) - t
        x1 = max(r.x[1] for r in self.rooms) + t
        y0 = min(r.y[0] for r in self.rooms) - t
        y1 = max(r.y[1] for r in self.rooms) + t
        return x1 - x0, y1 - y0


class FailureConfig(_Frozen):
    """A robot that stops working at a given time: it stops acting, sensing and sending."""

    robot: int = Field(ge=0, le=15)  # 0-based robot index
    at_s: float = Field(ge=0.0, allow_inf_nan=False)  # simulated time of the failure [s]


class RobotsConfig(_Frozen):
    count: int = Field(default=4, ge=1, le=16)
    radius: float = Field(default=0.3, ge=0.05, le=1.0)  # [m]
    max_speed: float = Field(default=2.0, gt=0.0, le=10.0)  # [m/s]
    mass: float = Field(default=10.0, gt=0.0, le=1000.0)  # [kg]
    max_force: float = Field(default=400.0, gt=0.0, le=1e5)  # [N] drive force limit
    starts: list[Point] = Field(min_length=1)  # [m]; the first `count` are used
    failures: list[FailureConfig] = Field(default_factory=list)  # scheduled failures
    failure_rate: float = Field(default=0.0, ge=0.0, le=1.0)  # random failures per robot [1/s]


class TargetConfig(_Frozen):
    start_rooms: list[str] = Field(min_length=1)  # the child starts uniformly in one of these
    sigma: float = Field(default=0.05, ge=0.0, le=5.0)  # random-walk step std per env step [m]
    speed: float = Field(default=0.5, gt=0.0, le=5.0)  # walking speed when changing room [m/s]
    room_change_rate: float = Field(default=0.0, ge=0.0, le=1.0)  # room changes per second [1/s]
    margin: float = Field(default=0.2, ge=0.0, le=1.0)  # keeps this far from walls [m]


SENSOR_PRESETS: dict[str, dict[str, float]] = {
    # The paper's Fig. 4 reading: the detection image "is 2 x 2 meters" (this project's erfc fit).
    "paper": {"r50": 0.64, "spread": 0.197, "max_range": 1.2},
    # The authors' code (jmisrbackup/monarch_active_perception @ 610bc33): the same 65 x 65 image,
    # config/sensormodel.png, read at 0.06 m per pixel by the particle filter
    # (simulation_coop_4.launch, rfid_map_resolution), i.e. 3.9 x 3.9 m; least-squares erfc fit
    # over the inscribed disc (rms 0.016); max_range is the code's getMaximumSensorRange(),
    # half the image diagonal, hypot(65, 65) * 0.06 / 2 = 2.758 m. (The planner reads the image
    # at 0.05 m per pixel: r50 = 1.04 m, spread = 0.321 m, range 2.30 m.)
    "authors_code": {"r50": 1.248, "spread": 0.386, "max_range": 2.758},
}
"""Named reader models: values of ``r50``, ``spread`` and ``max_range`` [m]."""

SensorPreset = Literal["paper", "authors_code"]


class SensorConfig(_Frozen):
    """RFID reader: P(z=True | d) = fp + (1 - fp - fn) · ½ erfc((d - r50) / (√2 spread)).

    ``preset`` names the reader's shape (:data:`SENSOR_PRESETS`): it supplies ``r50``,
    ``spread`` and ``max_range``; any of the three given explicitly replaces the preset's value.
    A dump leaves out the values equal to the preset's, so that changing the preset of a dumped
    configuration (``load_scenario(cfg, {"sensor.preset": ...})``) changes them too.
    """

    preset: SensorPreset = "paper"
    r50: float = Field(default=0.64, gt=0.0, le=20.0)  # range of 50 % detection [m]
    spread: float = Field(default=0.197, gt=0.0, le=10.0)  # erfc width [m]
    max_range: float = Field(default=1.2, gt=0.0, le=50.0)  # p is 0 beyond this [m]
    fn: float = Field(default=0.0, ge=0.0, lt=1.0)  # false-negative rate
    fp: float = Field(default=0.0, ge=0.0, lt=1.0)  # false-positive rate
    occlusion: bool = False  # walls block the reader (p falls to fp behind a wall)

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            preset = data.get("preset", "paper")
            if isinstance(preset, str) and preset in SENSOR_PRESETS:
                return {**SENSOR_PRESETS[preset], **data}
        return data  # an unknown preset is reported by the field's own validation

    @model_validator(mode="after")
    def _rates(self) -> SensorConfig:
        if self.fn + self.fp >= 1.0:
            raise ValueError(f"fn + fp must be < 1 (got {self.fn} + {self.fp})")
        if self.max_range <= self.r50:
            raise ValueError(f"max_range ({self.max_range}) must exceed r50 ({self.r50})")
        return self

    @model_serializer(mode="wrap")
    def _drop_preset_values(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        out: dict[str, Any] = handler(self)
        for key, value in SENSOR_PRESETS[self.preset].items():
            if key in out and out[key] == value:
                del out[key]
        return out


class FilterConfig(_Frozen):
    n_particles: int = Field(default=1000, ge=1, le=1_000_000)
    sigma: float = Field(default=0.15, gt=0.0, le=5.0)  # random-walk std per PF step [m]
    resample: Literal["always", "ess"] = "always"  # the paper resamples at every iteration
    ess_threshold: float = Field(default=0.5, gt=0.0, le=1.0)  # fraction of N, for "ess"


class CoordinationConfig(_Frozen):
    p_ini: Point = (-25.0, 0.0)  # DWAA reference positions [m]
    p_end: Point = (25.0, 0.0)

    @model_validator(mode="after")
    def _distinct(self) -> CoordinationConfig:
        if math.dist(self.p_ini, self.p_end) < 1e-9:
            raise ValueError(f"p_ini and p_end must differ (both are {list(self.p_ini)})")
        return self


MAX_SUBSTEPS = 3000
"""The most physics sub-steps per env step :func:`physics_substeps` may choose; a scenario that
would need more is refused, naming the fields."""


def physics_substeps(
    requested: int, max_speed: float, dt: float, radius: float, wall_thickness: float
) -> int:
    """Sub-steps per env step: ``requested`` or more, so that a robot at ``max_speed`` [m/s]
    (the env scales commands to at most that speed, and robots push one another no faster)
    covers at most ``min(radius, wall_thickness) / 2`` [m] in one sub-step of ``dt`` [s]. A
    contact is found only once shapes overlap, so a robot sinks into a wall by up to one
    sub-step of travel before it is pushed back: this keeps its centre out of every wall (and
    robot-only barrier).

    Raises ``ValueError`` naming the fields when that takes more than :data:`MAX_SUBSTEPS`.
    """
    step_m = 0.5 * min(radius, wall_thickness)
    travel_m = max_speed * dt
    needed = math.ceil(travel_m / step_m * (1.0 - 1e-9))
    if needed > MAX_SUBSTEPS:
        raise ValueError(
            f"robots.max_speed = {max_speed} m/s over episode.dt = {dt} s moves a robot up to "
            f"{travel_m:.3g} m per env step, which needs {needed} physics sub-steps to keep it "
            f"out of walls (one may cover min(robots.radius, map.wall_thickness) / 2 = "
            f"{step_m:.3g} m); at most {MAX_SUBSTEPS}: lower robots.max_speed or episode.dt, "
            "or give the robots a larger robots.radius"
        )
    return max(requested, needed)


class EpisodeConfig(_Frozen):
    mode: Literal["clear", "find", "track"] = "clear"
    dt: float = Field(default=0.2, gt=0.0, le=5.0)  # env step = PF period [s]
    physics_substeps: int = Field(default=4, ge=1, le=100)  # the fewest; see physics_substeps()
    max_time: float = Field(default=600.0, gt=0.0, le=1e6)  # truncation [s]
    clear_threshold: float = Field(
        default=0.01, gt=0.0, lt=1.0
    )  # belief mass left in access. region


class RewardConfig(_Frozen):
    """Team reward = sum of weighted terms, each per env step."""

    entropy: float = Field(
        default=1.0, ge=-1e6, le=1e6
    )  # x decrease of spatial belief entropy [nats]
    accessible_mass: float = Field(default=10.0, ge=-1e6, le=1e6)  # x decrease of mass in reach
    detection: float = Field(default=10.0, ge=-1e6, le=1e6)  # per true detection
    collision: float = Field(default=1.0, ge=-1e6, le=1e6)  # subtracted per contact event
    time: float = Field(default=0.01, ge=-1e6, le=1e6)  # subtracted per second
    entropy_cell: float = Field(default=1.0, gt=0.0, le=10.0)  # histogram cell of the entropy [m]


class ObservationConfig(_Frozen):
    cell: float = Field(default=0.5, ge=0.05, le=5.0)  # belief raster cell [m]


class BeliefConfig(_Frozen):
    """Who holds the belief: one filter fed by every reading at once (``shared``, the paper's
    central server) or one filter per robot fed over the simulated network (``decentralised``)."""

    mode: Literal["shared", "decentralised"] = "shared"


class CommsConfig(_Frozen):
    """The simulated network of the ``decentralised`` belief (see :mod:`acp_env.comms`)."""

    range: float = Field(default=math.inf, gt=0.0)  # link range [m]; inf = no limit
    line_of_sight: bool = False  # walls block links
    period: float = Field(default=0.2, gt=0.0, le=3600.0)  # between broadcasts [s]
    latency: float = Field(default=0.0, ge=0.0, le=3600.0)  # send to delivery [s]
    drop: float = Field(default=0.0, ge=0.0, le=1.0)  # probability a message is lost
    bandwidth: int = Field(default=100, ge=1, le=1_000_000)  # readings or particles per message
    fusion: Literal["readings", "particles", "geometric"] = "readings"
    cell: float = Field(default=2.0, gt=0.0, le=1000.0)  # grid of the geometric fusion [m]
    window: float = Field(default=4.0, ge=0.0, le=3600.0)  # replay window of late readings [s]
    timeout: float = Field(default=3.0, gt=0.0, le=3600.0)  # unheard this long = failed [s]
    # heard: unheard for `timeout` = failed; in_range: only the silence while the teammate's
    # last known position is within reach counts (out of range is not taken for failed)
    liveness: Literal["heard", "in_range"] = "heard"
    hops: int = Field(default=1, ge=1, le=64)  # links a message may travel (relayed by teammates)


class ScenarioConfig(_Frozen):
    name: str = "custom"
    description: str = ""
    map: MapConfig
    robots: RobotsConfig
    target: TargetConfig
    sensor: SensorConfig = SensorConfig()
    filter: FilterConfig = FilterConfig()
    coordination: CoordinationConfig = CoordinationConfig()
    episode: EpisodeConfig = EpisodeConfig()
    reward: RewardConfig = RewardConfig()
    observation: ObservationConfig = ObservationConfig()
    belief: BeliefConfig = BeliefConfig()
    comms: CommsConfig = CommsConfig()

    @model_validator(mode="after")
    def _network_checks(self) -> ScenarioConfig:
        _check_failures(self.robots)
        if self.belief.mode == "decentralised":
            _check_comms_timing(self.comms, self.episode.dt)
        return self

    @model_validator(mode="after")
    def _cross_checks(self) -> ScenarioConfig:
        rooms = {r.name: r for r in self.map.rooms}
        if len(self.robots.starts) < self.robots.count:
            raise ValueError(
                f"robots.starts has {len(self.robots.starts)} entries but robots.count is "
                f"{self.robots.count}: give at least one start per robot"
            )
        for name in self.target.start_rooms:
            if name not in rooms:
                raise ValueError(
                    f"target.start_rooms: unknown room '{name}', rooms are {sorted(rooms)}"
                )
        for field, cell in (
            ("observation.cell", self.observation.cell),
            ("reward.entropy_cell", self.reward.entropy_cell),
            ("comms.cell", self.comms.cell),
        ):
            rows, cols = raster_shape(*self.map.extent, cell)
            if rows * cols > MAX_GRID_CELLS:
                raise ValueError(
                    f"{field} = {cell} m makes a {rows} x {cols} = {rows * cols:,} cell grid "
                    f"over the {self.map.extent[0]:.4g} x {self.map.extent[1]:.4g} m map; at "
                    f"most {MAX_GRID_CELLS:,}: use a larger {field}"
                )
        physics_substeps(
            self.episode.physics_substeps,
            self.robots.max_speed,
            self.episode.dt,
            self.robots.radius,
            self.map.wall_thickness,
        )
        r = self.robots.radius
        accessible = [room for room in self.map.rooms if room.accessible]
        starts = self.robots.starts[: self.robots.count]
        for k, (x, y) in enumerate(starts):
            if not any(
                rm.x[0] + r <= x <= rm.x[1] - r and rm.y[0] + r <= y <= rm.y[1] - r
                for rm in accessible
            ):
                raise ValueError(
                    f"robots.starts[{k}] = {[x, y]} is not inside an accessible room with "
                    f"{r} m (the robot radius) clear of its walls; accessible rooms: "
                    + ", ".join(f"{rm.name} x={list(rm.x)} y={list(rm.y)}" for rm in accessible)
                )
            for j in range(k):
                if math.dist((x, y), starts[j]) < 2 * r:
                    raise ValueError(
                        f"robots.starts[{k}] overlaps robots.starts[{j}] "
                        f"(centres closer than 2 x radius = {2 * r} m)"
                    )
        return self


def _check_failures(robots: RobotsConfig) -> None:
    seen: set[int] = set()
    for k, failure in enumerate(robots.failures):
        if failure.robot >= robots.count:
            raise ValueError(
                f"robots.failures[{k}].robot = {failure.robot} but robots.count is "
                f"{robots.count}: robots are numbered 0 to {robots.count - 1}"
            )
        if failure.robot in seen:
            raise ValueError(
                f"robots.failures[{k}]: robot {failure.robot} is listed twice (a robot fails once)"
            )
        seen.add(failure.robot)


def _check_comms_timing(comms: CommsConfig, dt: float) -> None:
    """Broadcasts happen on env steps: ``period`` must be a whole number of steps."""
    steps = comms.period / dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps) or round(steps) < 1:
        raise ValueError(
            f"comms.period = {comms.period} s must be a whole multiple of episode.dt = {dt} s "
            "(robots broadcast on env steps)"
        )


# --------------------------------------------------------------------------- loading


def config_dir() -> Path:
    """The shipped ``configs/`` folder: inside the wheel, or at the repository root."""
    packaged = Path(str(resources.files("acp_env"))) / "configs"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "configs"


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))


def _set_dotted(data: dict[str, Any], path: str, value: Any) -> None:
    keys = path.replace("__", ".").split(".")
    node: Any = data
    for depth, key in enumerate(keys):
        last = depth == len(keys) - 1
        where = ".".join(keys[:depth]) or "<root>"
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ScenarioError(
                    f"override '{path}': '{key}' is not an index of {where} (a list of {len(node)})"
                )
            if last:
                node[int(key)] = value
            else:
                node = node[int(key)]
        elif isinstance(node, dict):
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})
        else:
            raise ScenarioError(f"override '{path}': {where} is a value, not a block")


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """A deep copy of raw scenario data with dotted-path overrides applied (``robots.count``)."""
    out = copy.deepcopy(dict(data))
    for path, value in (overrides or {}).items():
        _set_dotted(out, path, value)
    return out


def _block_keys(model: type[BaseModel], loc: tuple[int | str, ...]) -> list[str] | None:
    """Field names of the block at ``loc`` (a validation error location) inside ``model``."""
    node: Any = model
    for key in loc:
        if isinstance(key, int):
            continue  # a list item: the list's item type was unwrapped below
        if (
            not (isinstance(node, type) and issubclass(node, BaseModel))
            or key not in node.model_fields
        ):
            return None
        node = node.model_fields[key].annotation
        while get_origin(node) in (list, tuple):
            node = get_args(node)[0]
    if isinstance(node, type) and issubclass(node, BaseModel):
        return list(node.model_fields)
    return None


def format_validation_error(
    err: ValidationError, label: str, model: type[BaseModel] | None = None
) -> str:
    """One line per error, ``path: what is wrong (got value)``.

    With ``model`` (the validated class), an unknown key also lists the keys its block accepts.
    """
    lines = [f"{label} is invalid:"]
    for e in err.errors():
        loc = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in e["loc"]).lstrip(".")
        msg = e["msg"].removeprefix("Value error, ")
        shown = short_repr(e.get("input"))
        got = "" if e["type"] in {"value_error", "missing"} else f" (got {shown})"
        keys = (
            _block_keys(model, e["loc"][:-1]) if model and e["type"] == "extra_forbidden" else None
        )
        if keys is not None:
            msg, got = "unknown key", f"{got}; expected one of: {', '.join(keys)}"
        lines.append(f"  {loc or '<root>'}: {msg}{got}")
    return "\n".join(lines)


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def read_config_file(
    source: str | Path, folder: str, kind: str, error: type[ValueError]
) -> tuple[Path, str, Mapping[str, Any]]:
    """Find a config by shipped name (``configs/<folder>/<name>.yaml``) or ``.yaml`` path and
    parse it; returns ``(path, text, data)``. Every failure is an ``error`` naming the file:
    an unknown name (listing the shipped ones; a name is letters, digits, ``_ . -``, so
    ``../x`` is no way out of ``configs/``), a missing or unreadable file, text that is not
    UTF-8, bad YAML, an alias bomb (:func:`safe_load_yaml`), not a mapping.
    ``kind`` names the config in messages ("scenario", "experiment", "train config").
    """
    path = Path(source)
    if path.suffix not in {".yaml", ".yml"}:
        path = config_dir() / folder / f"{source}.yaml"
        if not _NAME.fullmatch(str(source)) or not path.is_file():
            shipped = sorted(p.stem for p in (config_dir() / folder).glob("*.yaml"))
            raise error(
                f"unknown {kind} '{source}': shipped {kind}s are {shipped}, or give a "
                "path to a .yaml file"
            )
    elif not path.is_file():
        folder_note = " (it is a folder)" if path.is_dir() else ""
        raise error(f"{kind} file not found: {path}{folder_note}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{kind} file {path} is not UTF-8 text (byte {exc.start}: {exc.reason})"
        ) from None
    except OSError as exc:
        raise error(f"{kind} file {path} cannot be read: {exc.strerror or exc}") from None
    try:
        data = safe_load_yaml(text)
    except yaml.YAMLError as exc:
        raise error(f"{kind} file {path} is not valid YAML: {exc}") from None
    except ValueError as exc:
        raise error(f"{kind} file {path} is refused: {exc}") from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise error(f"{kind} file {path} must hold a mapping of blocks, got {type(data).__name__}")
    return path, text, data


def load_scenario(
    scenario: str | Path | Mapping[str, Any] | ScenarioConfig,
    overrides: Mapping[str, Any] | None = None,
) -> ScenarioConfig:
    """Load and validate a scenario by shipped name, YAML path or raw mapping.

    ``overrides`` maps dotted paths to values (``{"robots.count": 3}``; ``__`` also separates).
    Raises :class:`ScenarioError` naming every bad field.
    """
    if isinstance(scenario, ScenarioConfig):
        if not overrides:
            return scenario
        data: Mapping[str, Any] = scenario.model_dump(mode="python")
        label = f"scenario '{scenario.name}'"
    elif isinstance(scenario, Mapping):
        data, label = scenario, "scenario"
    else:
        path, _, data = read_config_file(scenario, "scenarios", "scenario", ScenarioError)
        label = f"scenario '{data.get('name', path.stem)}'"
    return validate_scenario(data, overrides, label)


def validate_scenario(
    data: Mapping[str, Any], overrides: Mapping[str, Any] | None = None, label: str = "scenario"
) -> ScenarioConfig:
    """Validate raw scenario data (as read from a file) with dotted ``overrides`` applied;
    :class:`ScenarioError` messages start with ``label``."""
    raw = apply_overrides(data, overrides)
    try:
        return ScenarioConfig.model_validate(raw)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err, label, ScenarioConfig)) from None
