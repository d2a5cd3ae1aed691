"""Experiment files: typed, frozen, validated models loaded from YAML (``configs/experiments/``).

An experiment is methods × scenarios × a parameter grid × seeds. Only ``scenarios``, ``methods``
and ``seeds`` are required::

    scenarios: [{name: two_rooms}]
    methods: [{name: pf_dwaa, horizon: 20}, {name: random}]
    seeds: 2

The full schema (every other key has the default shown)::

    name: fig5_horizon               # default: the file's stem
    description: ""
    scenarios:                       # >= 1
      - name: two_rooms              # a shipped scenario, or a .yaml path (relative to this file)
        label: two_rooms             # default: the name (the file stem for a path); unique
        overrides: {robots.count: 4} # dotted scenario paths, as in ``acp_env.load_scenario``
    methods:                         # >= 1
      - name: pf_dwaa                # a registered policy (``acp_env.policies`` entry point)
        label: pf_dwaa               # default: the name; unique
        horizon: 20                  # every other key is a keyword option of the policy
    grid:                            # a Cartesian product over every key; default: no grid
      robots.count: [1, 2, 3]        # dotted key of a scenario block -> scenario override
      horizon: [5, 10, 15]           # plain key -> method option (given to every method)
    seeds: 10                        # a count (seeds 0 … 9) or a list of distinct ints >= 0
    episode:                         # applied to every scenario, before its own overrides
      mode: null                     # clear | find | track, or a list of them (an extra axis)
      max_time: null                 # [s] truncation; null keeps each scenario's own
    traces: false                    # per-step entropy / accessible mass / detections (.npz)
    guard_radius_m: 3.0              # [m] for the ``guards_distinct_doors`` metric
    episode_wall_time_s: null        # [s] of wall clock per episode: one past it is recorded
                                     # as an error (--episode-timeout); null: no limit
    snapshot:                        # one partial run drawn with particles coloured by owner
      enabled: true
      scenario: null                 # a scenario label; default the first
      method: null                   # a method label; default the first
      seed: null                     # default the first seed
      time_s: 20.0                   # [s] of simulated time at which to draw
      params: {}                     # grid values to use; default each grid key's first value

**Size.** An experiment has at most :data:`MAX_EPISODES` episodes (scenarios × modes × grid
points × methods × seeds) and :data:`MAX_SCENARIO_VARIANTS` distinct scenario variants (each is
validated before anything runs); the counts are multiplied out before anything is expanded, so
an oversized grid is one clear error, not a MemoryError.

**Grid keys.** A key is a *scenario override* when it is dotted and its first part names a
scenario block (``map``, ``robots``, ``target``, ``sensor``, ``filter``, ``coordination``,
``episode``, ``reward``, ``observation``), e.g. ``robots.count`` or ``sensor.fn``; a key without
a dot is a *method option* (e.g. ``horizon``), given to every method of the experiment. A dotted key
whose first part is not a scenario block is an error. Precedence, lowest first: the scenario file,
the experiment's ``episode`` block, the scenario entry's ``overrides``, the method entry's options,
the grid.

Every error names the field path (``methods[1].label: ...``), as scenario errors do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictInt,
    ValidationError,
    field_validator,
    model_validator,
)

from acp_env.config import (
    FrozenConfig,
    ScenarioConfig,
    format_validation_error,
    read_config_file,
)

__all__ = [
    "MAX_EPISODES",
    "MAX_SCENARIO_VARIANTS",
    "SCENARIO_BLOCKS",
    "EpisodeSettings",
    "ExperimentConfig",
    "ExperimentError",
    "LoadedExperiment",
    "MethodEntry",
    "ScenarioEntry",
    "SnapshotConfig",
    "experiment_dir",
    "is_scenario_key",
    "list_experiments",
    "load_experiment",
]

Mode = Literal["clear", "find", "track"]

SCENARIO_BLOCKS: frozenset[str] = frozenset(
    name
    for name, field in ScenarioConfig.model_fields.items()
    if isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)
)
"""Top-level scenario blocks: a dotted grid key starting with one of these is a scenario path."""

SPEC_COLUMNS: tuple[str, ...] = (
    "episode_id",
    "status",
    "scenario",
    "method",
    "policy",
    "mode",
    "seed",
    "n_robots",
    "n_particles",
    "horizon",
    "sigma",
)
"""The first columns of ``episodes.csv``: what identifies an episode."""

TAIL_COLUMNS: tuple[str, ...] = ("message", "overrides", "options", "extra_metrics")
"""The last columns of ``episodes.csv``."""

RESERVED_COLUMNS: frozenset[str] = (frozenset(SPEC_COLUMNS) - {"horizon"}) | frozenset(TAIL_COLUMNS)
"""Column names a grid key may not take (``horizon`` may: its column is the method option)."""


MAX_EPISODES = 100_000
"""The most episodes one experiment may have (split a larger study into several)."""
MAX_SCENARIO_VARIANTS = 10_000
"""The most scenario variants (scenarios × modes × scenario-grid points) of one experiment."""


class ExperimentError(ValueError):
    """An experiment file (or one of its scenarios or methods) is invalid; names the field."""


class _Frozen(FrozenConfig):
    """Frozen, unknown keys forbidden, numbers not coerced (as every scenario block)."""


def is_scenario_key(key: str) -> bool:
    """True for a dotted scenario path (``robots.count``), False for a method option."""
    return "." in key and key.split(".", 1)[0] in SCENARIO_BLOCKS


class ScenarioEntry(_Frozen):
    """One scenario of the experiment: a shipped name or a YAML path, with dotted overrides."""

    name: str = Field(min_length=1)
    label: str | None = Field(default=None, min_length=1)
    overrides: dict[str, Any] = Field(default_factory=dict)

    @property
    def key(self) -> str:
        """The label used in tables and plots (the name, or a path's file stem)."""
        if self.label is not None:
            return self.label
        path = Path(self.name)
        return path.stem if path.suffix in {".yaml", ".yml"} else self.name

    @field_validator("overrides")
    @classmethod
    def _dotted(cls, value: dict[str, Any]) -> dict[str, Any]:
        bad = [k for k in value if not is_scenario_key(k.replace("__", "."))]
        if bad:
            raise ValueError(
                f"override keys must be dotted scenario paths starting with one of "
                f"{sorted(SCENARIO_BLOCKS)}, e.g. robots.count; got {bad}"
            )
        return value


class MethodEntry(BaseModel):
    """A registered policy and its keyword options (every key but ``name`` and ``label``)."""

    model_config = ConfigDict(frozen=True, extra="allow")

    name: str = Field(min_length=1)
    label: str | None = Field(default=None, min_length=1)

    @property
    def key(self) -> str:
        """The label used in tables and plots (default: the policy name)."""
        return self.label if self.label is not None else self.name

    @property
    def options(self) -> dict[str, Any]:
        """Keyword options for ``make_policy(name, env, **options)``."""
        return dict(self.model_extra or {})

    @model_validator(mode="after")
    def _option_names(self) -> MethodEntry:
        bad = [k for k in self.options if not k.isidentifier()]
        if bad:
            raise ValueError(f"method options must be keyword names, got {bad}")
        return self


class EpisodeSettings(_Frozen):
    """Episode settings applied to every scenario (``null`` keeps the scenario's own)."""

    mode: Mode | list[Mode] | None = None
    max_time: float | None = Field(default=None, gt=0.0, le=1e6)  # [s]

    @property
    def modes(self) -> list[Mode] | None:
        """The modes as a list (an experiment axis when more than one), or None."""
        if self.mode is None:
            return None
        modes = [self.mode] if isinstance(self.mode, str) else list(self.mode)
        return modes

    @field_validator("mode")
    @classmethod
    def _distinct(cls, value: Mode | list[Mode] | None) -> Mode | list[Mode] | None:
        if isinstance(value, list) and (not value or len(set(value)) != len(value)):
            raise ValueError(
                f"mode must be one mode or a non-empty list of distinct modes, got {value}"
            )
        return value


class SnapshotConfig(_Frozen):
    """A partial run drawn like the paper's Fig. 2 (particles coloured by owning robot)."""

    enabled: bool = True
    scenario: str | None = None  # a scenario label
    method: str | None = None  # a method label
    seed: int | None = Field(default=None, ge=0)
    time_s: float = Field(default=20.0, gt=0.0, le=1e6)  # [s] of simulated time
    params: dict[str, Any] = Field(default_factory=dict)  # grid values (default: first of each)


GridValues = Annotated[list[Any], Field(min_length=1)]


class ExperimentConfig(_Frozen):
    """An experiment: scenarios × methods × grid × seeds (see the module docstring)."""

    name: str = ""
    description: str = ""
    scenarios: list[ScenarioEntry] = Field(min_length=1)
    methods: list[MethodEntry] = Field(min_length=1)
    grid: dict[str, GridValues] = Field(default_factory=dict)
    seeds: StrictInt | list[StrictInt]
    episode: EpisodeSettings = EpisodeSettings()
    traces: bool = False
    guard_radius_m: float = Field(default=3.0, gt=0.0, le=100.0)  # [m]
    episode_wall_time_s: float | None = Field(default=None, gt=0.0, le=1e6)  # [s] per episode
    snapshot: SnapshotConfig = SnapshotConfig()

    @property
    def seed_list(self) -> list[int]:
        """The episode seeds: ``range(seeds)`` for a count, else the list as given."""
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    @property
    def scenario_grid(self) -> dict[str, list[Any]]:
        """Grid keys that are scenario overrides, in file order."""
        return {k: v for k, v in self.grid.items() if is_scenario_key(k)}

    @property
    def method_grid(self) -> dict[str, list[Any]]:
        """Grid keys that are method options, in file order."""
        return {k: v for k, v in self.grid.items() if not is_scenario_key(k)}

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, value: int | list[int]) -> int | list[int]:
        if isinstance(value, int):
            if not 1 <= value <= 1_000_000:
                raise ValueError(f"a seed count must be between 1 and 1000000, got {value}")
            return value
        if not value:
            raise ValueError("the seed list is empty: give a count (seeds: 10) or seeds")
        if any(s < 0 for s in value) or len(set(value)) != len(value):
            raise ValueError(f"seeds must be distinct integers >= 0, got {value}")
        return value

    @field_validator("grid")
    @classmethod
    def _grid(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in value.items():
            if "." in key and not is_scenario_key(key):
                raise ValueError(
                    f"grid key '{key}': a dotted key must start with a scenario "
                    f"block ({', '.join(sorted(SCENARIO_BLOCKS))}); a method "
                    f"option has no dot (e.g. horizon)"
                )
            if "." not in key and not key.isidentifier():
                raise ValueError(
                    f"grid key '{key}' is neither a dotted scenario path nor a method option name"
                )
            if key in RESERVED_COLUMNS:
                raise ValueError(
                    f"grid key '{key}' would clash with the results column of that "
                    f"name; reserved: {sorted(RESERVED_COLUMNS)}"
                )
            if len({_hashable(v) for v in values}) != len(values):
                raise ValueError(f"grid key '{key}': values must be distinct, got {values}")
        return value

    @model_validator(mode="after")
    def _cross_checks(self) -> ExperimentConfig:
        for what, keys in (
            ("scenarios", [s.key for s in self.scenarios]),
            ("methods", [m.key for m in self.methods]),
        ):
            for k, key in enumerate(keys):
                if key in keys[:k]:
                    raise ValueError(
                        f"{what}[{k}]: label '{key}' repeats {what}"
                        f"[{keys.index(key)}]; give each entry a distinct label"
                    )
        if "episode.mode" in self.grid and self.episode.mode is not None:
            raise ValueError("episode.mode is set both in episode.mode and in grid; use one")
        self._check_size()
        snap = self.snapshot
        if snap.scenario is not None and snap.scenario not in [s.key for s in self.scenarios]:
            raise ValueError(
                f"snapshot.scenario: unknown label '{snap.scenario}', scenarios are "
                f"{[s.key for s in self.scenarios]}"
            )
        if snap.method is not None and snap.method not in [m.key for m in self.methods]:
            raise ValueError(
                f"snapshot.method: unknown label '{snap.method}', methods are "
                f"{[m.key for m in self.methods]}"
            )
        unknown = sorted(set(snap.params) - set(self.grid))
        if unknown:
            raise ValueError(
                f"snapshot.params: {unknown} are not grid keys (grid keys: {sorted(self.grid)})"
            )
        return self

    def _check_size(self) -> None:
        """Refuse an experiment above :data:`MAX_EPISODES` / :data:`MAX_SCENARIO_VARIANTS`
        from the counts alone (nothing is expanded)."""
        modes = len(self.episode.modes or [None])
        scenario_points = math.prod(len(v) for v in self.scenario_grid.values())
        method_points = math.prod(len(v) for v in self.method_grid.values())
        variants = len(self.scenarios) * modes * scenario_points
        n_seeds = self.seeds if isinstance(self.seeds, int) else len(self.seeds)
        episodes = variants * method_points * len(self.methods) * n_seeds
        sizes = " x ".join(f"{len(v)} ({k})" for k, v in self.grid.items()) or "no grid"
        if variants > MAX_SCENARIO_VARIANTS:
            raise ValueError(
                f"the experiment has {variants:,} scenario variants ({len(self.scenarios)} "
                f"scenario(s) x {modes} mode(s) x grid {sizes}); at most "
                f"{MAX_SCENARIO_VARIANTS:,}: split it into several experiments"
            )
        if episodes > MAX_EPISODES:
            raise ValueError(
                f"the experiment has {episodes:,} episodes ({variants:,} scenario variant(s) "
                f"x {method_points * len(self.methods):,} method setting(s) x {n_seeds} "
                f"seed(s); grid {sizes}); at most {MAX_EPISODES:,}: split it into several "
                "experiments"
            )


def _hashable(value: Any) -> str:
    return yaml.safe_dump(value, sort_keys=True)


# --------------------------------------------------------------------------- loading


def experiment_dir() -> Path:
    """The shipped ``configs/experiments`` folder (inside the wheel or at the repository root)."""
    from acp_env.config import config_dir

    return config_dir() / "experiments"


def list_experiments() -> list[str]:
    """Names of the shipped experiments."""
    return sorted(p.stem for p in experiment_dir().glob("*.yaml"))


class LoadedExperiment(NamedTuple):
    """An experiment as loaded: the config, the folder relative scenario paths start from, and
    the source text (the file's text, or a YAML dump of a mapping) to save with the results."""

    config: ExperimentConfig
    base_dir: Path
    text: str


def load_experiment(source: str | Path | Mapping[str, Any]) -> LoadedExperiment:
    """Load and validate an experiment from a YAML path, a shipped name or a mapping.

    Relative scenario paths are resolved against the file's folder (the working directory for a
    mapping). Raises :class:`ExperimentError` naming every bad field.
    """
    if isinstance(source, Mapping):
        data: Any = dict(source)
        base, label = Path.cwd(), "experiment"
        text = yaml.safe_dump(data, sort_keys=False)
    else:
        path, text, raw = read_config_file(source, "experiments", "experiment", ExperimentError)
        data = dict(raw)
        data.setdefault("name", path.stem)
        base, label = path.resolve().parent, f"experiment '{data['name']}'"
    try:
        return LoadedExperiment(ExperimentConfig.model_validate(data), base, text)
    except ValidationError as err:
        raise ExperimentError(format_validation_error(err, label)) from None
