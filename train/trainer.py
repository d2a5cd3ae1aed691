"""``train(config, out_dir)``: one training run from a :class:`train.config.TrainConfig`.

Reads top to bottom: env copies → VecMonitor → VecNormalize → model (PPO or SAC with the
default :class:`train.features.BeliefCNN`) → callbacks → ``learn`` → final model. The output
folder::

    OUT/config.yaml                      the resolved config (a resumed run must match it)
    OUT/tb/                              TensorBoard logs (SB3's train/*, rollout/*; episode/*,
                                         eval/*, eval_reference/*)
    OUT/eval.csv                         one row per evaluation episode (learned and reference)
    OUT/checkpoints/step_<N>/            model.zip, vecnormalize.pkl, policy.json every
                                         checkpoint.every agent-steps
    OUT/best/                            the same three files for the best evaluation so far
                                         by eval.best_metric (default: clearing; eval.save_best)
    OUT/model.zip, vecnormalize.pkl, policy.json   the final model

Determinism: SB3 is seeded through its ``seed`` argument (which also seeds env copy k with
``seed + k`` through the adapter's ``seed()``); torch runs ``torch_threads`` intra-op threads
(restored afterwards). The same config gives bit-identical weights, with or without worker
processes. A resumed run continues from the last checkpoint's ``num_timesteps`` (no step lost or
repeated) and reseeds with ``seed + num_timesteps``, so it is reproducible too, but it is not
bit-identical to an uninterrupted run (env episodes restart at the resume point). SAC's replay
buffer is not checkpointed (it is ~1 GB at the default size): a resumed SAC run refills it.
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize
from torch import nn

from train.callbacks import (
    EpisodeMetricsCallback,
    PeriodicCallback,
    ProgressBarCallback,
    TimingCallback,
)
from train.config import TrainConfig
from train.copies import TeamSpec
from train.evaluation import Evaluator
from train.features import BeliefCNN
from train.policy import (
    MODEL_FILE,
    NORMALIZER_FILE,
    load_model,
    torch_threads,
    write_policy_file,
)
from train.vec_env import SharedPolicyVecEnv, SubprocSharedPolicyVecEnv

__all__ = [
    "ResumeError",
    "TrainResult",
    "build_model",
    "checkpoints_newest_first",
    "latest_checkpoint",
    "make_vec_env",
    "train",
]

CONFIG_FILE = "config.yaml"
BEST_DIR = "best"
# fields a resumed run may change: they do not change what is learned
RESUMABLE_CHANGES = {"total_steps", "eval", "checkpoint", "progress_bar", "description"}


@dataclass
class TrainResult:
    """What a run produced: the final model and how fast it went."""

    out_dir: Path
    model_path: Path
    num_timesteps: int
    wall_time_s: float
    agent_steps_per_s: float  # agent-steps of this session over the time in learn()
    rollout_s: float = 0.0  # of which collecting rollouts (env steps + forward passes)
    update_s: float = 0.0  # and updating the network
    evaluation: dict[str, float] = field(default_factory=dict)  # last evaluation's means


# ---------------------------------------------------------------------- building blocks


def make_vec_env(config: TrainConfig) -> VecEnv:
    """The parameter-sharing VecEnv of ``config.env`` under ``VecMonitor`` (not normalised)."""
    env = config.env
    spec = TeamSpec(
        env.scenario_config,
        env.scripted,
        env.teammates,
        env.teammate_options,
        env.allocation_channel,
        env.allocation_variant,
        macro=config.macro_options(),
    )
    venv: VecEnv = (
        SubprocSharedPolicyVecEnv(spec, env.copies, env.workers)
        if env.workers
        else SharedPolicyVecEnv(spec, env.copies)
    )
    return VecMonitor(venv)


def _normalize(config: TrainConfig, venv: VecEnv) -> VecNormalize:
    n = config.normalize
    gamma = config.hyperparameters.gamma
    return VecNormalize(
        venv,
        norm_obs=n.obs,
        norm_reward=n.reward,
        clip_obs=n.clip_obs,
        clip_reward=n.clip_reward,
        gamma=gamma,
        norm_obs_keys=["state"] if n.obs else None,
    )


def policy_kwargs(config: TrainConfig) -> dict[str, Any]:
    p = config.policy
    kwargs: dict[str, Any] = {
        "net_arch": {
            "pi": list(p.net_arch),
            ("vf" if config.algorithm == "ppo" else "qf"): list(p.net_arch),
        },
        "activation_fn": {"tanh": nn.Tanh, "relu": nn.ReLU}[p.activation],
    }
    if p.extractor == "belief_cnn":
        kwargs["features_extractor_class"] = BeliefCNN
        kwargs["features_extractor_kwargs"] = {
            "channels": tuple(p.channels),
            "pool": tuple(p.pool),
            "features_dim": p.features_dim,
            "state_features": p.state_features,
        }
    if config.algorithm == "ppo" and p.extractor != "scorer":
        kwargs["log_std_init"] = p.log_std_init
    if p.extractor == "scorer":
        kwargs["central"] = p.critic == "central"
    return kwargs


def build_model(config: TrainConfig, venv: VecEnv) -> BaseAlgorithm:
    """A fresh PPO or SAC with SB3's ``MultiInputPolicy``, seeded with ``config.seed``."""
    from stable_baselines3 import PPO, SAC

    algorithm = {"ppo": PPO, "sac": SAC}[config.algorithm]
    hyperparameters: dict[str, Any] = config.hyperparameters.model_dump()
    end = hyperparameters.pop("learning_rate_end", None)
    if end is not None:  # SB3 calls it with the remaining progress, 1 -> 0 (also on resume)
        hyperparameters["learning_rate"] = LinearSchedule(
            hyperparameters["learning_rate"], end, 1.0
        )
    policy: Any = "MultiInputPolicy"
    if config.policy.extractor == "scorer":
        from train.scorer import CandidateScorerPolicy

        policy = CandidateScorerPolicy
    elif config.policy.critic == "central":
        from train.central import CentralCriticPolicy

        policy = CentralCriticPolicy
    if config.algorithm == "ppo" and config.policy.extractor == "belief_cnn":
        from train.buffers import ChannelsLastDictRolloutBuffer  # BeliefCNN's layout, no copies

        hyperparameters["rollout_buffer_class"] = ChannelsLastDictRolloutBuffer
    model: BaseAlgorithm = algorithm(
        policy,
        venv,
        seed=config.seed,
        device=config.device,
        policy_kwargs=policy_kwargs(config),
        verbose=0,
        **hyperparameters,
    )
    if config.policy.top_candidate_prior is not None:
        set_top_candidate_prior(model, config.policy.top_candidate_prior)
    return model


def set_top_candidate_prior(model: BaseAlgorithm, p: float) -> None:
    """Start a ``Discrete(K)`` PPO policy at P(action 0) = ``p``, (1 - p) / (K - 1) for the rest.

    The action head's bias becomes those log-probabilities; SB3 initialises its weights with an
    orthogonal gain of 0.01, so the initial logits are the bias up to ~1e-2 whatever the input.
    With ranked macro candidates action 0 is the top-ranked goal: the policy starts as the
    untrained rule ``macro_greedy`` (its most probable action) and learns when to deviate.
    """
    import torch

    head = model.policy.action_net
    if not isinstance(head, nn.Linear):
        raise ValueError("top_candidate_prior needs a policy with a linear action head (PPO's)")
    k = head.out_features
    if k < 2:
        raise ValueError(f"top_candidate_prior needs at least 2 actions, the policy has {k}")
    logits = torch.full((k,), math.log((1.0 - p) / (k - 1)))
    logits[0] = math.log(p)
    with torch.no_grad():
        head.bias.copy_(logits)


def _write_model(model: BaseAlgorithm, config: TrainConfig, folder: Path) -> None:
    """Write model.zip, vecnormalize.pkl and policy.json into the existing ``folder``."""
    # the last observation batch (~1.6 MB on two_rooms) is not needed: a resumed run resets
    model.save(folder / MODEL_FILE, exclude=["_last_obs", "_last_original_obs"])
    normalizer = model.get_vec_normalize_env()
    if normalizer is not None:
        normalizer.save(str(folder / NORMALIZER_FILE))
    env = config.env
    write_policy_file(
        folder,
        algorithm=config.algorithm,
        controlled=env.controlled,
        teammates=env.teammates,
        teammate_options=env.teammate_options,
        allocation_channel=env.allocation_channel,
        allocation_variant=env.allocation_variant,
        normalize_obs=config.normalize.obs,
        num_timesteps=model.num_timesteps,
        scenario=env.scenario,
        scenario_overrides=env.overrides,
        train_config=config.name,
        train_seed=config.seed,
        macro=config.macro_options(),
    )


def _save(
    model: BaseAlgorithm,
    config: TrainConfig,
    folder: Path,
    replace_folder: bool,
) -> Path:
    """Save the model into ``folder`` without leaving a half-written model behind.

    ``replace_folder``: write a sibling ``.tmp`` folder, then swap it in: the old folder is
    renamed to ``.old`` before the new one takes its name and removed after, so a kill at any
    point leaves a complete model under ``folder`` or ``folder.old`` (:func:`_recover` puts it
    back); otherwise write into ``folder/.saving`` and move the files up one by one (the run
    folder). A failed write (a full disk) removes its ``.tmp`` and raises.
    """
    tmp = folder.with_name(folder.name + ".tmp") if replace_folder else folder / ".saving"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir(parents=True)
        _write_model(model, config, tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if replace_folder:
        old = folder.with_name(folder.name + ".old")
        shutil.rmtree(old, ignore_errors=True)
        if folder.exists():
            folder.rename(old)
        tmp.rename(folder)
        shutil.rmtree(old, ignore_errors=True)
    else:
        for path in tmp.iterdir():
            path.replace(folder / path.name)
        tmp.rmdir()
    return folder / MODEL_FILE


def _recover(folder: Path) -> None:
    """Undo a swap of :func:`_save` that a kill interrupted: ``folder.old`` back to ``folder``."""
    old = folder.with_name(folder.name + ".old")
    if old.is_dir() and not folder.exists():
        old.rename(folder)


def latest_checkpoint(out_dir: Path) -> Path | None:
    """The complete checkpoint folder with the most agent-steps, or None."""
    return next(iter(checkpoints_newest_first(out_dir)), None)


def checkpoints_newest_first(out_dir: Path) -> list[Path]:
    """Every complete checkpoint folder, the most agent-steps first."""
    folders = [
        p
        for p in (Path(out_dir) / "checkpoints").glob("step_*")
        if p.is_dir() and p.name.removeprefix("step_").isdigit() and (p / MODEL_FILE).is_file()
    ]
    return sorted(folders, key=lambda p: int(p.name.removeprefix("step_")), reverse=True)


def _prune(out_dir: Path, keep: int) -> None:
    if keep <= 0:
        return
    folders = sorted(
        (
            p
            for p in (out_dir / "checkpoints").glob("step_*")
            if p.is_dir() and p.name.removeprefix("step_").isdigit()
        ),
        key=lambda p: int(p.name.removeprefix("step_")),
    )
    for old in folders[:-keep]:
        shutil.rmtree(old)


# ---------------------------------------------------------------------- the run


class ResumeError(ValueError):
    """``--resume`` cannot continue this run folder (no run, another config, no usable model)."""


def _check_resume(config: TrainConfig, out_dir: Path) -> None:
    saved_path = out_dir / CONFIG_FILE
    if not saved_path.is_file():
        raise FileNotFoundError(f"--resume: {out_dir} holds no run ({CONFIG_FILE} is missing)")
    try:
        saved = yaml.safe_load(saved_path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ResumeError(
            f"--resume: {saved_path} is damaged ({type(exc).__name__}); it is the run's "
            "resolved config: restore it, or start the run again in another --out"
        ) from None
    if not isinstance(saved, dict):
        raise ResumeError(
            f"--resume: {saved_path} is damaged (it holds a {type(saved).__name__}, not the "
            "run's config): restore it, or start the run again in another --out"
        )
    now = config.model_dump(mode="json")
    changed = sorted(
        k
        for k in set(saved) | set(now)
        if k not in RESUMABLE_CHANGES and saved.get(k) != now.get(k)
    )
    if changed:
        raise ResumeError(
            f"--resume: the config differs from the run's {saved_path} in "
            f"{changed}; only {sorted(RESUMABLE_CHANGES)} may change on resume"
        )


def _discard_unsaved_run(out_dir: Path) -> bool:
    """Empty ``out_dir`` of a run that saved no model (stopped before its first checkpoint).

    Such a folder holds ``config.yaml`` and perhaps logs (``tb/``, ``eval.csv``) of a model that
    no longer exists: they are removed, so that a rerun, with or without ``--resume``, starts the
    run afresh instead of refusing the folder. Returns whether it did.
    """
    saved = [out_dir / MODEL_FILE, out_dir / BEST_DIR / MODEL_FILE]
    if not (out_dir / CONFIG_FILE).is_file() or latest_checkpoint(out_dir) is not None:
        return False
    if any(path.is_file() for path in saved):
        return False
    for name in ("tb", "checkpoints", BEST_DIR):
        shutil.rmtree(out_dir / name, ignore_errors=True)
    for name in ("eval.csv", CONFIG_FILE):
        (out_dir / name).unlink(missing_ok=True)
    return True


def train(config: TrainConfig, out_dir: str | Path, resume: bool = False) -> TrainResult:
    """Train as ``config`` says, writing into ``out_dir`` (see the module docstring).

    ``resume=True`` continues the run in ``out_dir`` from its newest intact checkpoint (a
    damaged one, e.g. a truncated ``vecnormalize.pkl``, is reported and the next older used).
    A folder whose run was stopped before it saved any model (e.g. Ctrl-C before the first
    checkpoint) is started afresh, with or without ``resume``.
    """
    out = Path(out_dir)
    if _discard_unsaved_run(out):
        resume = False
    if resume:
        _check_resume(config, out)
        _recover(out / BEST_DIR)
        checkpoints = checkpoints_newest_first(out)
        if not checkpoints:
            raise FileNotFoundError(f"--resume: no checkpoint in {out / 'checkpoints'}")
    else:
        if (out / CONFIG_FILE).exists():
            raise ValueError(
                f"{out} already holds a run; pass --resume to continue it or choose another --out"
            )
        checkpoints = []
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        (out / CONFIG_FILE).write_text(
            yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False), encoding="utf-8"
        )
    start = time.perf_counter()
    with torch_threads(config.torch_threads):
        venv = make_vec_env(config)
        try:
            model = _start(config, venv, checkpoints) if resume else _fresh(config, venv)
            if resume:  # only the resumable fields changed: record them once the model loads
                (out / CONFIG_FILE).write_text(
                    yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False),
                    encoding="utf-8",
                )
            result = _learn(config, model, out, start)
        finally:
            venv.close()
    return result


def _fresh(config: TrainConfig, venv: VecEnv) -> BaseAlgorithm:
    """A new model on the normalised ``venv``, with the weights of ``init_from`` if given."""
    model = build_model(config, _normalize(config, venv))
    if config.init_from is not None:
        _warm_start(model, Path(config.init_from))
    return model


def _warm_start(model: BaseAlgorithm, source: Path) -> None:
    """Load the policy (and optimiser) weights of the model at ``source`` into ``model``."""
    path = source / MODEL_FILE if source.is_dir() else source
    if not path.is_file():
        raise FileNotFoundError(
            f"init_from: {source} is neither a model folder holding {MODEL_FILE} nor a model file"
        )
    try:
        model.set_parameters(str(path), exact_match=True, device=model.device)
    except (ValueError, RuntimeError, KeyError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(
            f"init_from: the weights of {path} do not fit this config's network (the same "
            f"algorithm, observation and action spaces and policy.net_arch are needed): {first}"
        ) from None


def _load_checkpoint(config: TrainConfig, venv: VecEnv, checkpoint: Path) -> BaseAlgorithm:
    """The checkpoint's model on ``venv`` with its VecNormalize statistics and step count."""
    normalizer_path = checkpoint / NORMALIZER_FILE
    normalized = (
        VecNormalize.load(str(normalizer_path), venv)
        if normalizer_path.is_file()
        else _normalize(config, venv)
    )
    normalized.training = True
    model: BaseAlgorithm = load_model(checkpoint / MODEL_FILE, config.algorithm, config.device)
    model.set_env(normalized)
    model.set_random_seed(config.seed + model.num_timesteps)
    return model


def _start(config: TrainConfig, venv: VecEnv, checkpoints: list[Path]) -> BaseAlgorithm:
    """The newest of ``checkpoints`` that loads; each damaged one is reported and skipped."""
    damaged: list[str] = []
    for checkpoint in checkpoints:
        try:
            model = _load_checkpoint(config, venv, checkpoint)
        except Exception as exc:  # a truncated pickle, a zip without SB3 data, ...
            reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            damaged.append(f"{checkpoint.name} ({reason[:200]})")
            print(
                f"acp train: checkpoint {checkpoint} is damaged ({reason[:200]}); "
                "trying the next older one",
                file=sys.stderr,
            )
            continue
        if damaged:
            print(f"acp train: resuming from {checkpoint}", file=sys.stderr)
        return model
    raise ResumeError(
        f"--resume: no checkpoint of {checkpoints[0].parent} loads: " + "; ".join(damaged)
    )


def _learn(config: TrainConfig, model: BaseAlgorithm, out: Path, start: float) -> TrainResult:
    model.set_logger(configure(str(out / "tb"), ["tensorboard"]))

    def save_best(num_timesteps: int) -> None:
        _save(model, config, out / BEST_DIR, True)

    evaluator = Evaluator(config, model, out, save_best if config.eval.save_best else None)
    timing = TimingCallback()
    callbacks: list[BaseCallback] = [timing, EpisodeMetricsCallback(_n_agents(model))]
    if config.checkpoint.every:

        def checkpoint(num_timesteps: int) -> None:
            _save(model, config, out / "checkpoints" / f"step_{num_timesteps:012d}", True)
            _prune(out, config.checkpoint.keep)

        callbacks.append(PeriodicCallback(config.checkpoint.every, checkpoint))
    if config.eval.every:
        callbacks.append(PeriodicCallback(config.eval.every, evaluator))
    if config.progress_bar:
        callbacks.append(ProgressBarCallback(config.total_steps))
    first_step = model.num_timesteps
    if config.eval.every and first_step >= config.eval.every:
        # a run killed between a checkpoint and the evaluation due at the same rollout start
        # lost that evaluation: the schedule goes on from the next multiple, so run it now
        due = first_step // config.eval.every * config.eval.every
        if not evaluator.evaluated_between(due, first_step):
            evaluator(first_step)
    remaining = config.total_steps - first_step
    t0 = time.perf_counter()
    if remaining > 0:
        model.learn(
            remaining,
            callback=CallbackList(callbacks),
            log_interval=1,
            reset_num_timesteps=first_step == 0,
            progress_bar=False,
        )
    learn_s = time.perf_counter() - t0
    model_path = _save(model, config, out, False)
    if config.checkpoint.every and remaining > 0:  # --resume continues from the newest state
        _save(model, config, out / "checkpoints" / f"step_{model.num_timesteps:012d}", True)
        _prune(out, config.checkpoint.keep)
    if config.eval.at_end and not evaluator.evaluated_between(
        model.num_timesteps, model.num_timesteps
    ):
        evaluator(model.num_timesteps)
    steps = model.num_timesteps - first_step
    return TrainResult(
        out,
        model_path,
        model.num_timesteps,
        time.perf_counter() - start,
        steps / learn_s if steps else math.nan,
        timing.rollout_s,
        timing.update_s,
        evaluator.last,
    )


def _n_agents(model: BaseAlgorithm) -> int:
    env = model.get_env()
    base = env.unwrapped if env is not None else None
    return int(getattr(base, "n_agents", 1))
