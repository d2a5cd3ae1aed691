"""The data of a Fig. 2-style snapshot: one run stopped at ``snapshot.time_s``, saved as ``.npz``.

The run is the experiment's episode for the snapshot's scenario, method, grid point and seed,
made with ``render_mode="rgb_array"`` so that policies annotate the env (particle owners, planned
paths) — nothing is drawn here. After the last step the policy acts once more, unstepped, so that
the owners it annotates refer to the particles as they are now (resampling reorders them).

``snapshots/SCENARIO__METHOD.npz`` holds (lengths: N particles, m robots, R rooms, W walls,
D doors, P path points): ``particles`` (N, 2) [m], ``weights`` (N,), ``owners`` (N,) int (robot
index, -1 for none), ``robots`` (m, 2) [m], ``target`` (2,) [m], ``paths`` (P, 2) [m] and
``path_offsets`` (m + 1,) (robot i's path is ``paths[off[i]:off[i+1]]``), ``rooms`` (R, 4)
``x0, x1, y0, y1`` [m], ``room_accessible`` (R,), ``room_names`` (R,), ``walls`` (W, 4),
``doors`` (D, 4), ``door_passable`` (D,), ``robot_radius`` [m], ``time_s`` [s], ``scenario``,
``method``, ``seed``, ``accessible_mass``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from acp_eval.config import ExperimentConfig, ExperimentError
from acp_eval.specs import EpisodeSpec

__all__ = ["SNAPSHOT_DIR", "capture_snapshot", "safe_name", "snapshot_spec"]

SNAPSHOT_DIR = "snapshots"


def safe_name(text: str) -> str:
    """``text`` with every character but letters, digits, ``_ . -`` replaced by ``_``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", text)


def _same(a: Any, b: Any) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


def snapshot_spec(config: ExperimentConfig, specs: list[EpisodeSpec]) -> EpisodeSpec:
    """The episode the snapshot replays (its seed may be one the experiment does not run)."""
    import dataclasses

    snap = config.snapshot
    scenario = snap.scenario or config.scenarios[0].key
    method = snap.method or config.methods[0].key
    params = {k: snap.params.get(k, values[0]) for k, values in config.grid.items()}
    seed = snap.seed if snap.seed is not None else config.seed_list[0]
    for spec in specs:
        if spec.scenario == scenario and spec.method == method and _same(spec.params, params):
            return (
                spec if spec.seed == seed else dataclasses.replace(spec, seed=seed, episode_id="")
            )
    raise ExperimentError(
        f"snapshot: no episode of scenario '{scenario}', method '{method}' at "
        f"{params}; check snapshot.params"
    )


def _rects(rects: list[Any]) -> np.ndarray:
    return np.array([[r.x0, r.x1, r.y0, r.y1] for r in rects], dtype=np.float64).reshape(-1, 4)


def capture_snapshot(config: ExperimentConfig, specs: list[EpisodeSpec], out_dir: Path) -> Path:
    """Run the snapshot episode to ``snapshot.time_s`` [s] and save its state; return the path."""
    from acp_env.env import ACPParallelEnv
    from acp_env.policies import make_policy

    spec = snapshot_spec(config, specs)
    env = ACPParallelEnv(spec.config, render_mode="rgb_array")
    policy = make_policy(spec.policy, env, **spec.options)
    observations, infos = env.reset(seed=spec.seed)
    policy.reset(seed=spec.seed)
    while env.agents and env.sim_time < config.snapshot.time_s - 1e-9:
        live = env.agents  # a robot that failed got its final observation: it acts no more
        actions = policy.act({a: observations[a] for a in live}, {a: infos[a] for a in live})
        observations, _, _, _, infos = env.step(actions)
    policy.act(observations, infos)  # annotate against the particles as they are now
    pf, fp = env.belief, env.floorplan
    owners = env.annotations.get("particle_owners")
    if owners is None or np.shape(owners) != (pf.n_particles,):
        owners = np.full(pf.n_particles, -1, dtype=np.int64)
    paths = env.annotations.get("paths") or {}
    pieces = [
        np.asarray(paths.get(a, np.zeros((0, 2))), dtype=np.float64).reshape(-1, 2)
        for a in env.possible_agents
    ]
    offsets = np.cumsum([0] + [len(p) for p in pieces])
    folder = out_dir / SNAPSHOT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{safe_name(spec.scenario)}__{safe_name(spec.method)}.npz"
    np.savez_compressed(
        path,
        particles=pf.positions,
        weights=pf.weights,
        owners=np.asarray(owners, dtype=np.int64),
        robots=env.robot_positions,
        target=env.target_position,
        paths=np.concatenate(pieces) if pieces else np.zeros((0, 2)),
        path_offsets=offsets,
        rooms=_rects(fp.rooms),
        room_accessible=fp.room_accessible,
        room_names=np.array(fp.room_names),
        walls=_rects(fp.walls),
        doors=_rects([d.rect for d in fp.doors]),
        door_passable=np.array([d.robot_passable for d in fp.doors], dtype=bool),
        robot_radius=env.config.robots.radius,
        time_s=env.sim_time,
        scenario=spec.scenario,
        method=spec.method,
        seed=spec.seed,
        accessible_mass=pf.accessible_mass(),
    )
    env.close()
    return path
