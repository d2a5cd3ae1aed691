"""Expanding an experiment into episode specs, each with a stable id.

An :class:`EpisodeSpec` is everything one episode needs, as data that pickles to a process pool
or a Ray cluster (a worker needs no file of ours): the resolved, validated scenario config (a
frozen :class:`~acp_env.config.ScenarioConfig`, after every override), the policy name and
options, and the seed. The episode is seeded by its own seed
only (``env.reset(seed)``, ``policy.reset(seed)``), so its result does not depend on the worker or
the order; seeds are shared across methods and parameters (common random numbers: seed 3 places
the child the same way for every method).

The episode id is a hash of the spec's identity (labels, the resolved scenario as its JSON dump
``model_dump(mode="json")``, policy, options, seed, guard radius, and the contents of the files
options name): ``--resume`` matches rows by it, so a changed scenario file or option is a new
episode, a model retrained at the same path (``{name: sb3, model: runs/ppo/model.zip}``) too,
and a changed seed count only adds or drops episodes.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from acp_env.config import (
    ScenarioConfig,
    ScenarioError,
    load_scenario,
    read_config_file,
    validate_scenario,
)
from acp_eval.config import ExperimentConfig, ExperimentError, MethodEntry, ScenarioEntry

__all__ = [
    "EpisodeSpec",
    "episode_id",
    "expand",
    "option_files",
    "resolve_scenario",
    "scenario_source",
]


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of an experiment.

    ``scenario`` and ``method`` are labels; ``config`` is the resolved scenario (frozen and
    validated); ``overrides`` the scenario overrides that made it from the file (for the results
    table); ``params`` this episode's grid values.
    """

    scenario: str
    method: str
    policy: str
    seed: int
    config: ScenarioConfig
    overrides: dict[str, Any]
    options: dict[str, Any]
    params: dict[str, Any]
    guard_radius_m: float = 3.0  # [m]
    traces: bool = False
    files: dict[str, str] = field(default_factory=dict)  # option -> SHA-256 of the file it names
    wall_time_limit_s: float | None = None  # [s] of wall clock; past it the episode is an error
    episode_id: str = field(default="")

    def __post_init__(self) -> None:
        if not isinstance(self.config, ScenarioConfig):
            raise TypeError(
                "EpisodeSpec.config must be a ScenarioConfig (e.g. from acp_env.load_scenario), "
                f"got {type(self.config).__name__}"
            )
        if not self.episode_id:
            object.__setattr__(self, "episode_id", episode_id(self))


def episode_id(spec: EpisodeSpec) -> str:
    """16 hex digits of SHA-256 over the spec's identity (not its traces flag nor its wall-time
    limit: neither changes the episode).

    The scenario enters as its JSON dump, the form specs carried it in before they held the
    typed config: the ids of existing results folders stay valid (``--resume``).
    """
    identity = {
        "scenario": spec.scenario,
        "method": spec.method,
        "policy": spec.policy,
        "seed": spec.seed,
        "config": spec.config.model_dump(mode="json"),
        "options": spec.options,
        "guard_radius_m": spec.guard_radius_m,
    }
    if spec.files:  # absent otherwise: ids of file-free methods stay what they were
        identity["files"] = spec.files
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def scenario_source(entry: ScenarioEntry, base_dir: Path) -> str | Path:
    """A shipped name as is; a ``.yaml`` path resolved against the experiment's folder."""
    path = Path(entry.name)
    if path.suffix in {".yaml", ".yml"}:
        return path if path.is_absolute() else base_dir / path
    return entry.name


def resolve_scenario(
    entry: ScenarioEntry,
    overrides: dict[str, Any],
    base_dir: Path,
    where: str,
    cache: dict[str, tuple[Mapping[str, Any], str]] | None = None,
) -> ScenarioConfig:
    """Load ``entry`` with ``overrides``; a bad field becomes an :class:`ExperimentError`.

    ``cache`` (one per expansion) keeps each scenario file's parsed data, so the file is read
    and parsed once however many grid points vary it.
    """
    source = scenario_source(entry, base_dir)
    try:
        if cache is None:
            return load_scenario(source, overrides=overrides)
        key = str(source)
        if key not in cache:
            path, _, data = read_config_file(source, "scenarios", "scenario", ScenarioError)
            cache[key] = (data, f"scenario '{data.get('name', path.stem)}'")
        data, label = cache[key]
        return validate_scenario(data, overrides, label)
    except ScenarioError as exc:
        raise ExperimentError(f"{where}: {exc}") from None


def _grid_points(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    keys = list(grid)
    return [
        dict(zip(keys, values, strict=True))
        for values in itertools.product(*(grid[k] for k in keys))
    ]


def _episode_overrides(
    experiment: ExperimentConfig, entry: ScenarioEntry, mode: str | None, point: dict[str, Any]
) -> dict[str, Any]:
    """Scenario overrides by precedence: episode block < entry overrides < grid."""
    out: dict[str, Any] = {}
    if experiment.episode.max_time is not None:
        out["episode.max_time"] = experiment.episode.max_time
    if mode is not None:
        out["episode.mode"] = mode
    out.update({k.replace("__", "."): v for k, v in entry.overrides.items()})
    out.update({k: v for k, v in point.items() if k in experiment.scenario_grid})
    return out


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def option_files(options: dict[str, Any]) -> dict[str, str]:
    """SHA-256 of what the string options name, for the options that name an existing file or
    folder (relative to the working directory, as policies open them); a folder counts by the
    names and contents of the files directly in it."""
    out: dict[str, str] = {}
    for key, value in sorted(options.items()):
        if not isinstance(value, str) or not value:
            continue
        path = Path(value)
        if path.is_file():
            out[key] = _sha256(path)
        elif path.is_dir():
            files = sorted(p for p in path.iterdir() if p.is_file())
            listing = "\n".join(f"{p.name} {_sha256(p)}" for p in files)
            out[key] = hashlib.sha256(listing.encode("utf-8")).hexdigest()
    return out


def _options(
    method: MethodEntry, point: dict[str, Any], method_keys: dict[str, list[Any]]
) -> dict[str, Any]:
    options = method.options
    options.update({k: v for k, v in point.items() if k in method_keys})
    return options


def expand(experiment: ExperimentConfig, base_dir: Path | str = ".") -> list[EpisodeSpec]:
    """Every episode of ``experiment`` in a fixed order: scenario, grid point, method, seed.

    Each distinct (scenario, overrides) is loaded and validated once; a bad override raises
    :class:`ExperimentError` naming the scenario entry and the grid point.
    """
    base = Path(base_dir)
    modes: list[str | None] = list(experiment.episode.modes or []) or [None]
    method_keys = experiment.method_grid
    grid = dict(experiment.grid)
    specs: list[EpisodeSpec] = []
    cache: dict[str, tuple[Mapping[str, Any], str]] = {}
    for k, entry in enumerate(experiment.scenarios):
        for mode in modes:
            for point in _grid_points(grid):
                overrides = _episode_overrides(experiment, entry, mode, point)
                where = f"scenarios[{k}] ({entry.key})" + (f" at {point}" if point else "")
                config = resolve_scenario(entry, overrides, base, where, cache)
                params = dict(point)
                for method in experiment.methods:
                    options = _options(method, point, method_keys)
                    files = option_files(options)
                    for seed in experiment.seed_list:
                        specs.append(
                            EpisodeSpec(
                                scenario=entry.key,
                                method=method.key,
                                policy=method.name,
                                seed=seed,
                                config=config,
                                overrides=overrides,
                                options=options,
                                params=params,
                                guard_radius_m=experiment.guard_radius_m,
                                traces=experiment.traces,
                                files=files,
                                wall_time_limit_s=experiment.episode_wall_time_s,
                            )
                        )
    ids = [s.episode_id for s in specs]
    if len(set(ids)) != len(ids):  # only if two entries resolve to the very same episode
        raise ExperimentError(
            "two episodes of the experiment are identical (same labels, "
            "scenario, options and seed); check the scenarios and methods"
        )
    return specs
