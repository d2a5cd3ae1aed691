"""``acp train`` configuration: a frozen, validated model of ``configs/train/NAME.yaml``.

Every block is a frozen pydantic model with ``extra="forbid"`` and bounds on every number; the
scenario (with its overrides) and the policy names are checked at load time too, so a typo fails
before any training starts, with one line naming each bad field::

    >>> load_train_config("smoke", overrides={"ppo.n_steps": 0})
    Traceback (most recent call last):
    train.config.TrainConfigError: train config 'smoke' is invalid: ppo.n_steps: Input should be
    greater than or equal to 1 (got 0)

Step counts (``total_steps``, ``eval.every``, ``checkpoint.every``) are **agent-steps**, SB3's
timesteps: one env step of K copies with m learning robots is K·m agent-steps.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, model_validator

from acp_env.config import (
    FrozenConfig,
    ScenarioConfig,
    ScenarioError,
    apply_overrides,
    config_dir,
    format_validation_error,
    load_scenario,
    read_config_file,
)
from acp_env.policies import available_policies

__all__ = [
    "CheckpointConfig",
    "EnvConfig",
    "EvalConfig",
    "MacroConfig",
    "NormalizeConfig",
    "PPOConfig",
    "PolicyConfig",
    "SACConfig",
    "TrainConfig",
    "TrainConfigError",
    "list_train_configs",
    "load_train_config",
]


class TrainConfigError(ValueError):
    """A training config is invalid; the one-line message names each bad field."""


class _Frozen(FrozenConfig):
    """Frozen, unknown keys forbidden, numbers not coerced (as every scenario block)."""


def _one_line(message: str) -> str:
    head, *rest = message.splitlines()
    return " ".join([head, "; ".join(line.strip() for line in rest)]).strip()


def _check_policy(name: str, field: str) -> None:
    known = available_policies()
    if name not in known:
        raise ValueError(f"{field}: unknown policy '{name}'; registered policies are {known}")


class MacroConfig(_Frozen):
    """Macro actions (:mod:`train.macro`): each decision picks a goal cell, routed to for one
    period. ``ppo.gamma`` then discounts *decisions*; inside a period the env's rewards are
    discounted by ``ppo.gamma ** (1 / k)`` per env step (k = period_s / dt)."""

    period_s: float = Field(default=2.0, gt=0.0, le=600.0)  # [s] between team decisions
    cell: float = Field(default=2.0, gt=0.0, le=100.0)  # [m] goal cell size
    candidates: int | None = Field(default=8, ge=1, le=100_000)  # K (None: every goal cell)
    allocation: bool = True  # rank and describe cells by the robot's DWAA share
    distance_scale: float = Field(default=10.0, gt=0.0, le=1e4)  # [m] in the ranking score
    # per-robot credit for the accessible-mass reward term (train.macro, 0: the team's)
    credit: float = Field(default=0.0, ge=0.0, le=1.0)
    # a 'team' observation key for a centralised critic (train.central; policy.critic: central)
    critic_state: bool = False
    # a 'goals_extra' observation key: more per-candidate features (train.macro, "Extra
    # candidate features"), e.g. for the candidate scorer (policy.extractor: scorer)
    extra_features: bool = False


class EnvConfig(_Frozen):
    """What the learners play in: scenario, copies, processes, team make-up, observation extra."""

    scenario: str = Field(default="two_rooms", min_length=1)  # shipped name or YAML path
    overrides: dict[str, Any] = Field(default_factory=dict)  # dotted paths, as `--set`
    copies: int = Field(default=8, ge=1, le=256)  # env copies K (VecEnv slots = K x learners)
    workers: int = Field(default=0, ge=0, le=64)  # 0: copies in this process; N: N processes
    controlled: list[str] | None = None  # robots that learn (None: every robot)
    teammates: str = Field(default="pf_dwaa", min_length=1)  # scripted policy of the others
    teammate_options: dict[str, Any] = Field(default_factory=dict)
    allocation_channel: bool = False  # add the robot's DWAA particles as a belief channel
    allocation_variant: Literal["paper", "consistent"] = "consistent"
    macro: MacroConfig | None = None  # goal actions instead of velocity commands

    @model_validator(mode="after")
    def _check(self) -> EnvConfig:
        if self.workers > self.copies:
            raise ValueError(f"workers ({self.workers}) must not exceed copies ({self.copies})")
        if self.macro is not None:
            self._check_macro(self.macro)
        robots = [f"robot_{i}" for i in range(self.scenario_config.robots.count)]
        if self.controlled is not None:
            unknown = [a for a in self.controlled if a not in robots]
            if unknown or not self.controlled or len(set(self.controlled)) < len(self.controlled):
                raise ValueError(
                    f"controlled must list distinct robots of the scenario, "
                    f"{robots}; got {self.controlled}"
                )
        if self.scripted:
            _check_policy(self.teammates, "teammates")
        return self

    def _check_macro(self, macro: MacroConfig) -> None:
        dt = self.scenario_config.episode.dt
        k = round(macro.period_s / dt)
        if k < 1 or abs(k * dt - macro.period_s) > 1e-6 * macro.period_s:
            raise ValueError(
                f"macro.period_s must be a multiple of the scenario's episode.dt = {dt} s, "
                f"got {macro.period_s}"
            )
        if self.allocation_channel:
            raise ValueError(
                "macro: allocation_channel is a raster channel; the macro observation has the "
                "allocation in its goal features (macro.allocation)"
            )

    @property
    def macro_steps(self) -> int:
        """Env steps per decision (1 without macro actions)."""
        if self.macro is None:
            return 1
        return round(self.macro.period_s / self.scenario_config.episode.dt)

    @functools.cached_property
    def scenario_config(self) -> ScenarioConfig:
        """The validated scenario with ``overrides`` applied (raises naming the bad field)."""
        try:
            return load_scenario(self.scenario, overrides=self.overrides)
        except ScenarioError as exc:
            raise ValueError(_one_line(str(exc))) from None

    @property
    def scripted(self) -> tuple[str, ...]:
        """The robots driven by ``teammates``: every robot not in ``controlled``."""
        if self.controlled is None:
            return ()
        n = self.scenario_config.robots.count
        return tuple(f"robot_{i}" for i in range(n) if f"robot_{i}" not in self.controlled)


class PolicyConfig(_Frozen):
    """The network: SB3 ``MultiInputPolicy`` with a feature extractor and MLP heads."""

    # combined: SB3's (flattens); scorer: train.scorer's permutation-equivariant candidate scorer
    # (ranked macro candidates, PPO; net_arch: its per-candidate layers)
    extractor: Literal["belief_cnn", "combined", "scorer"] = "belief_cnn"
    channels: tuple[int, int] = (6, 12)  # BeliefCNN conv channels
    pool: tuple[int, int] = (4, 8)  # BeliefCNN pooled grid (rows, cols)
    features_dim: int = Field(default=64, ge=1, le=4096)  # BeliefCNN belief branch width
    state_features: int = Field(default=32, ge=1, le=1024)  # BeliefCNN state branch width
    net_arch: list[int] = Field(default_factory=lambda: [64, 64])  # pi and vf (or qf) layers
    activation: Literal["tanh", "relu"] = "tanh"
    log_std_init: float = Field(default=0.0, ge=-10.0, le=2.0)  # PPO's initial action log-std
    # macro actions with ranked candidates (PPO): the initial probability of candidate 0, the
    # top-ranked goal (the other K - 1 share the rest equally); None: SB3's near-uniform start
    top_candidate_prior: float | None = Field(default=None, gt=0.0, lt=1.0)
    # the value function: 'shared' (SB3's, on the actor's observation) or 'central' (train.central:
    # also on the macro observation's critic-only 'team' key, env.macro.critic_state: true)
    critic: Literal["shared", "central"] = "shared"

    @model_validator(mode="after")
    def _check(self) -> PolicyConfig:
        for name, values in (
            ("channels", self.channels),
            ("pool", self.pool),
            ("net_arch", self.net_arch),
        ):
            if any(not 1 <= v <= 4096 for v in values):
                raise ValueError(f"{name}: every entry must be in [1, 4096], got {values}")
        return self


class PPOConfig(_Frozen):
    """SB3 PPO hyperparameters (same names; ``n_steps`` is per VecEnv slot)."""

    learning_rate: float = Field(default=3e-4, gt=0.0, le=1.0)
    # linear decay from learning_rate to this at the end of the run (None: constant)
    learning_rate_end: float | None = Field(default=None, ge=0.0, le=1.0)
    n_steps: int = Field(default=128, ge=1, le=100_000)  # rollout = n_steps x slots samples
    batch_size: int = Field(default=1024, ge=2, le=1_000_000)
    n_epochs: int = Field(default=2, ge=1, le=100)
    gamma: float = Field(default=0.99, gt=0.0, le=1.0)
    gae_lambda: float = Field(default=0.95, ge=0.0, le=1.0)
    clip_range: float = Field(default=0.2, gt=0.0, le=10.0)
    ent_coef: float = Field(default=0.0, ge=0.0, le=1.0)
    vf_coef: float = Field(default=0.5, ge=0.0, le=10.0)
    max_grad_norm: float = Field(default=0.5, gt=0.0, le=1e3)
    target_kl: float | None = Field(default=None, gt=0.0, le=10.0)


class SACConfig(_Frozen):
    """SB3 SAC hyperparameters. A transition holds two belief rasters (~50 kB on two_rooms), so
    the default buffer of 20 000 transitions takes about 1 GB."""

    learning_rate: float = Field(default=3e-4, gt=0.0, le=1.0)
    buffer_size: int = Field(default=20_000, ge=1, le=2_000_000)
    learning_starts: int = Field(default=1_000, ge=0, le=10_000_000)
    batch_size: int = Field(default=256, ge=1, le=100_000)
    tau: float = Field(default=0.005, gt=0.0, le=1.0)
    gamma: float = Field(default=0.99, gt=0.0, le=1.0)
    train_freq: int = Field(default=1, ge=1, le=100_000)  # VecEnv steps between updates
    gradient_steps: int = Field(default=1, ge=-1, le=10_000)
    ent_coef: float | Literal["auto"] = "auto"


class NormalizeConfig(_Frozen):
    """SB3 ``VecNormalize``: the belief raster is already in [0, 1], so only rewards by default."""

    obs: bool = False  # normalise the ``state`` vector (the raster is left alone)
    reward: bool = True
    clip_obs: float = Field(default=10.0, gt=0.0, le=1e6)
    clip_reward: float = Field(default=10.0, gt=0.0, le=1e6)


class EvalConfig(_Frozen):
    """Periodic evaluation of the learned team on held-out seeds, beside a scripted reference."""

    every: int = Field(default=0, ge=0, le=10**10)  # agent-steps between evaluations (0: none)
    episodes: int = Field(default=5, ge=1, le=10_000)
    first_seed: int = Field(default=1_000_000, ge=0, le=2**31 - 1)  # seeds first_seed, +1, ...
    reference: str | None = "pf_dwaa"  # scripted policy run on the same seeds (None: none)
    reference_options: dict[str, Any] = Field(default_factory=dict)
    # action modes evaluated: the policy's mean action ("mean", method sb3 in eval.csv) and
    # actions sampled from its distribution with a generator seeded by the episode ("sampled",
    # method sb3_sampled)
    modes: tuple[Literal["mean", "sampled"], ...] = ("mean", "sampled")
    at_end: bool = True  # also evaluate the final model
    save_best: bool = True  # keep the model of the best evaluation in OUT/best/
    # what "best" means (train.evaluation.score): "clearing" (default) ranks by the mean time
    # to clear, an episode not cleared counting max_time x (1 + its accessible mass left /
    # clear_threshold); "completion_time" the same without the mass term; "accessible_mass"
    # the mean mass left; "team_return" the mean team return (higher is better)
    best_metric: Literal["clearing", "completion_time", "accessible_mass", "team_return"] = (
        "clearing"
    )
    best_mode: Literal["mean", "sampled"] = "mean"  # the mode whose result picks best/

    @model_validator(mode="before")
    @classmethod
    def _deterministic(cls, data: Any) -> Any:
        """The former ``deterministic: true|false`` (one mode) still reads, as that mode."""
        if isinstance(data, Mapping) and "deterministic" in data:
            data = dict(data)
            deterministic = data.pop("deterministic")
            if "modes" in data:
                raise ValueError("give modes or the former deterministic, not both")
            if not isinstance(deterministic, bool):
                raise ValueError(f"deterministic must be true or false, got {deterministic!r}")
            mode = "mean" if deterministic else "sampled"
            data["modes"] = [mode]
            data.setdefault("best_mode", mode)
        return data

    @model_validator(mode="after")
    def _check(self) -> EvalConfig:
        if not self.modes or len(set(self.modes)) < len(self.modes):
            raise ValueError(f"modes: give distinct modes of ['mean', 'sampled'], got {self.modes}")
        if self.save_best and self.best_mode not in self.modes:
            raise ValueError(f"best_mode: '{self.best_mode}' is not evaluated (modes {self.modes})")
        if self.reference is not None and (self.every or self.at_end):
            _check_policy(self.reference, "reference")
        return self


class CheckpointConfig(_Frozen):
    every: int = Field(default=0, ge=0, le=10**10)  # agent-steps between checkpoints (0: none)
    keep: int = Field(default=0, ge=0, le=10_000)  # most recent checkpoints kept (0: all)


class TrainConfig(_Frozen):
    """One training run: ``acp train TRAIN.yaml``. See ``configs/train/*.yaml`` for examples."""

    name: str = Field(default="custom", min_length=1)
    description: str = ""
    algorithm: Literal["ppo", "sac"] = "ppo"
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    total_steps: int = Field(ge=1, le=10**11)  # agent-steps (SB3 timesteps over all slots)
    env: EnvConfig = Field(default_factory=EnvConfig)
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    ppo: PPOConfig | None = None  # default PPOConfig() when algorithm is ppo
    sac: SACConfig | None = None  # default SACConfig() when algorithm is sac
    normalize: NormalizeConfig = Field(default_factory=NormalizeConfig)
    eval: EvalConfig = Field(default_factory=EvalConfig)
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig)
    device: Literal["cpu", "cuda", "auto"] = "cpu"
    # warm start: the network weights of a trained model (its folder or model.zip; the same
    # algorithm, spaces and net_arch), e.g. a team policy fine-tuned beside scripted teammates
    init_from: str | None = Field(default=None, min_length=1)
    torch_threads: int = Field(default=1, ge=1, le=256)  # intra-op threads while training
    progress_bar: bool = True

    @model_validator(mode="after")
    def _check(self) -> TrainConfig:
        other = "sac" if self.algorithm == "ppo" else "ppo"
        if getattr(self, other) is not None:
            raise ValueError(
                f"{other}: hyperparameters of {other} given but algorithm is '{self.algorithm}'"
            )
        first, last = self.eval.first_seed, self.eval.first_seed + self.eval.episodes
        if first < self.seed + self.env.copies and self.seed < last:
            raise ValueError(
                f"eval.first_seed: the held-out seeds [{first}, {last}) overlap the "
                f"training seeds [{self.seed}, {self.seed + self.env.copies})"
            )
        if self.policy.top_candidate_prior is not None and (
            self.algorithm != "ppo" or self.env.macro is None or self.env.macro.candidates is None
        ):
            raise ValueError(
                "policy.top_candidate_prior needs PPO over ranked macro candidates "
                "(env.macro.candidates: an integer)"
            )
        if self.policy.critic == "central" and (
            self.algorithm != "ppo"
            or self.env.macro is None
            or not self.env.macro.critic_state
            or self.policy.extractor == "belief_cnn"
        ):
            raise ValueError(
                "policy.critic: central needs PPO over macro actions with env.macro.critic_state: "
                "true and policy.extractor: combined or scorer"
            )
        if self.policy.extractor == "scorer":
            self._check_scorer()
        if self.algorithm == "ppo" and self.hyperparameters.n_steps * self.n_slots < 2:
            raise ValueError("ppo.n_steps x slots must be > 1 (SB3 needs 2 samples per rollout)")
        return self

    def _check_scorer(self) -> None:
        macro = self.env.macro
        if self.algorithm != "ppo" or macro is None or macro.candidates is None:
            raise ValueError(
                "policy.extractor: scorer needs PPO over ranked macro candidates "
                "(env.macro.candidates: an integer)"
            )
        if self.policy.top_candidate_prior is not None:
            raise ValueError(
                "policy.top_candidate_prior: the scorer has no action bias to set (it scores "
                "each candidate from its own features); leave it null"
            )
        if macro.critic_state != (self.policy.critic == "central"):
            raise ValueError(
                "policy.extractor: scorer reads the 'team' key in its critic only with "
                "policy.critic: central and env.macro.critic_state: true (give both or neither)"
            )

    @property
    def hyperparameters(self) -> Any:
        """The algorithm's block (``PPOConfig`` or ``SACConfig``), defaults filled in."""
        if self.algorithm == "ppo":
            return self.ppo or PPOConfig()
        return self.sac or SACConfig()

    def macro_options(self) -> dict[str, Any] | None:
        """:class:`train.macro.MacroActionEnv` keywords of ``env.macro`` (None: no macro).

        Rewards inside a period are discounted at the per-step rate of the decision ``gamma``
        (``gamma ** (1 / k)``), so the semi-MDP's returns are the env's discounted returns."""
        if self.env.macro is None:
            return None
        gamma_step = float(self.hyperparameters.gamma) ** (1.0 / self.env.macro_steps)
        return {**self.env.macro.model_dump(), "gamma_step": gamma_step}

    @property
    def n_slots(self) -> int:
        """VecEnv slots: env copies x learning robots per copy."""
        n = self.env.scenario_config.robots.count
        return self.env.copies * (n - len(self.env.scripted))


def list_train_configs() -> list[str]:
    """Names of the shipped training configs (``configs/train/*.yaml``)."""
    return sorted(p.stem for p in (config_dir() / "train").glob("*.yaml"))


def load_train_config(
    source: str | Path | Mapping[str, Any], overrides: Mapping[str, Any] | None = None
) -> TrainConfig:
    """Load and validate a training config by shipped name, YAML path or mapping.

    ``overrides`` maps dotted paths to values (``{"ppo.n_steps": 64}``). Raises
    :class:`TrainConfigError` with a one-line message naming every bad field.
    """
    if isinstance(source, Mapping):
        data: Any = source
        label = "train config"
    else:
        try:
            path, _, data = read_config_file(source, "train", "train config", TrainConfigError)
        except TrainConfigError as exc:  # one line, as every train config error
            raise TrainConfigError(_one_line(str(exc))) from None
        label = f"train config '{path.stem}'"
    if not isinstance(data, Mapping):
        raise TrainConfigError(f"{label} must hold a mapping, got {type(data).__name__}")
    try:
        raw = apply_overrides(data, overrides)
        return TrainConfig.model_validate(raw)
    except ScenarioError as exc:  # a bad override path
        raise TrainConfigError(f"{label}: {_one_line(str(exc))}") from None
    except ValidationError as err:
        raise TrainConfigError(
            _one_line(format_validation_error(err, label)).replace("<root>: ", "")
        ) from None
