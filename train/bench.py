"""``acp bench`` suite ``train``: PPO training speed on two_rooms with the default policy.

=====================================  ======  ===================================================
name                                   unit    what
=====================================  ======  ===================================================
train_agent_steps_per_s                1/s     ``PPO.learn`` agent-steps per second (rollouts and
                                               updates), ``configs/train/ppo_two_rooms.yaml``
                                               hyperparameters, ``workers`` = 0 (copies in the
                                               main process), 1 or 2 worker processes
train_rollout_agent_steps_per_s        1/s     the same, collection only (env steps + forward)
train_update_fraction                  ratio   share of the learn time spent in PPO updates
train_vecenv_agent_steps_per_s         1/s     the VecEnv adapter alone (random actions, no
                                               policy): the env-side ceiling
=====================================  ======  ===================================================

How it is measured: one rollout + update as warm-up (off the clock), then ``learn`` over
``n_rollouts`` iterations (rollout + update), each timed with ``time.perf_counter``; the
median iteration is reported (robust to other load on a shared machine); torch runs on
``torch_threads`` threads as in training. Issue 9's target: ``train_agent_steps_per_s`` >=
3,500 on 2 cores (from 2,705). The rate is absolute, so it moves with the CPU: compare two
checkouts by measuring them alternately on one machine (``docs/bench/train_ab.py``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

__all__ = ["BENCH_CONFIG", "measure", "run"]

BENCH_CONFIG = "ppo_two_rooms"
WORKERS = (0, 1, 2)


def _record(name: str, value: float, unit: str, **params: Any) -> dict[str, Any]:
    return {"name": name, "value": float(value), "unit": unit, "params": params}


def measure(
    workers: int, n_rollouts: int = 3, n_steps: int | None = None, config: str = BENCH_CONFIG
) -> dict[str, float]:
    """Agent-steps/s of PPO learning (and its parts) with ``workers`` env worker processes."""
    from train.callbacks import TimingCallback
    from train.config import load_train_config
    from train.policy import torch_threads
    from train.trainer import _normalize, build_model, make_vec_env

    overrides: dict[str, Any] = {
        "env.workers": workers,
        "eval.every": 0,
        "eval.at_end": False,
        "checkpoint.every": 0,
        "progress_bar": False,
    }
    if n_steps is not None:
        overrides["ppo.n_steps"] = n_steps
    cfg = load_train_config(config, overrides)
    rollout = cfg.hyperparameters.n_steps * cfg.n_slots
    with torch_threads(cfg.torch_threads):
        venv = make_vec_env(cfg)
        try:
            model = build_model(cfg, _normalize(cfg, venv))
            model.learn(rollout)  # warm-up
            timing = TimingCallback()
            model.learn(n_rollouts * rollout, callback=timing, reset_num_timesteps=False)
            env_rate = _vecenv_rate(venv, cfg.n_slots, steps=max(10, rollout // cfg.n_slots // 4))
        finally:
            venv.close()
    rollout_s, update_s, steps = (
        np.array(x, dtype=float) for x in zip(*timing.iterations, strict=True)
    )
    median = int(np.argsort(rollout_s + update_s)[len(steps) // 2])
    total = rollout_s[median] + update_s[median]
    return {
        "agent_steps_per_s": float(steps[median] / total),
        "rollout_agent_steps_per_s": float(steps[median] / rollout_s[median]),
        "update_fraction": float(update_s[median] / total),
        "vecenv_agent_steps_per_s": env_rate,
        "copies": cfg.env.copies,
        "slots": cfg.n_slots,
        "n_steps": cfg.hyperparameters.n_steps,
        "n_epochs": cfg.hyperparameters.n_epochs,
        "batch_size": cfg.hyperparameters.batch_size,
    }


def _vecenv_rate(venv: Any, n_slots: int, steps: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (16, n_slots, 2)).astype(np.float32)
    venv.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        venv.step(actions[k % 16])
    return steps * n_slots / (time.perf_counter() - t0)


def run(quick: bool) -> list[dict[str, Any]]:
    """The ``train`` suite of ``acp bench`` (entry point ``acp_env.benchmarks``)."""
    out = []
    for workers in WORKERS:
        m = measure(workers, n_rollouts=1 if quick else 5, n_steps=16 if quick else None)
        params = {
            "scenario": "two_rooms",
            "algorithm": "ppo",
            "policy": "belief_cnn",
            "workers": workers,
            "copies": m["copies"],
            "n_robots": m["slots"] // m["copies"],
            "n_steps": m["n_steps"],
            "n_epochs": m["n_epochs"],
            "batch_size": m["batch_size"],
        }
        out.append(_record("train_agent_steps_per_s", m["agent_steps_per_s"], "1/s", **params))
        out.append(
            _record(
                "train_rollout_agent_steps_per_s", m["rollout_agent_steps_per_s"], "1/s", **params
            )
        )
        out.append(_record("train_update_fraction", m["update_fraction"], "ratio", **params))
        out.append(
            _record(
                "train_vecenv_agent_steps_per_s",
                m["vecenv_agent_steps_per_s"],
                "1/s",
                scenario="two_rooms",
                workers=workers,
                copies=m["copies"],
                n_robots=params["n_robots"],
            )
        )
    return out
