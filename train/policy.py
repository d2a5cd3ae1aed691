"""A trained stable-baselines3 model as an ``acp_env`` policy: the evaluation method ``sb3``.

    policy = acp_env.policies.make_policy("sb3", env, model="runs/ppo_two_rooms/model.zip")
    result = acp_env.rollout.run_episode(env, policy, seed=1_000_000)

The model acts for every robot (parameter sharing: one batched forward pass per step), or only
for the ``controlled`` robots while ``teammates`` (a scripted policy) drive the others — so
``acp eval`` compares learned and scripted policies on the same seeds.

A saved model folder (``acp train`` writes one per checkpoint and one at the end) holds
``model.zip`` (SB3), ``vecnormalize.pkl`` (SB3 ``VecNormalize`` statistics) and ``policy.json``:
what is needed to act as in training — algorithm, controlled robots, teammates, whether the
observation has the allocation channel, whether observations are normalised. Options given to
:func:`make_sb3_policy` override ``policy.json``.
"""

from __future__ import annotations

import contextlib
import json
import pickle
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch as th
from numpy.typing import NDArray

from acp_env.policies import Policy, make_policy
from train.wrappers import AllocationRaster

__all__ = [
    "POLICY_FILE",
    "SB3Policy",
    "check_pickle",
    "load_model",
    "make_sb3_policy",
    "model_algorithm",
    "write_policy_file",
]

POLICY_FILE = "policy.json"
MODEL_FILE = "model.zip"
NORMALIZER_FILE = "vecnormalize.pkl"
FORMAT = "acp-sb3-policy/1"

Actions = dict[str, NDArray[np.float32]]


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads, then restore the previous count."""
    if n is None:
        yield
        return
    previous = th.get_num_threads()
    th.set_num_threads(n)
    try:
        yield
    finally:
        th.set_num_threads(previous)


def _algorithms() -> dict[str, Any]:
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}


def model_algorithm(path: str | Path) -> str | None:
    """The algorithm (``"ppo"`` / ``"sac"``) of the SB3 zip at ``path``, read from its ``data``
    entry (JSON, nothing is unpickled); None if it is neither. A file that is not an SB3 model
    zip is a ``ValueError`` naming it."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            if "data" not in z.namelist():
                raise ValueError(f"{path} is a zip without SB3's 'data' entry: not an SB3 model")
            data = json.loads(z.read("data"))
    except zipfile.BadZipFile:
        raise ValueError(f"{path} is not a zip file: not an SB3 model") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ValueError(f"{path}: its 'data' entry is not JSON: a damaged SB3 model") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: its 'data' entry is not SB3's: a damaged SB3 model")
    if "clip_range" in data:
        return "ppo"
    if "buffer_size" in data and "tau" in data:
        return "sac"
    return None


def load_model(path: str | Path, algorithm: str, device: str = "cpu") -> Any:
    """Load an SB3 model zip saved by ``acp train`` (``algorithm``: ``"ppo"`` or ``"sac"``).

    A file that is not such a model, or a model of the other algorithm, is a ``ValueError``
    naming the file (not an assertion from inside SB3).
    """
    algorithms = _algorithms()
    if algorithm not in algorithms:
        raise ValueError(f"algorithm must be one of {sorted(algorithms)}, got {algorithm!r}")
    found = model_algorithm(path)
    if found is not None and found != algorithm:
        raise ValueError(
            f"{path} is a {found.upper()} model, not {algorithm.upper()}: drop the "
            f"algorithm option (policy.json says which) or give algorithm={found}"
        )
    try:
        return algorithms[algorithm].load(str(path), device=device)
    except Exception as exc:  # SB3 raises KeyError, RuntimeError, pickle errors, ...
        raise ValueError(
            f"{path} could not be loaded as an SB3 {algorithm.upper()} model "
            f"({type(exc).__name__}: {str(exc)[:200]})"
        ) from None


def check_pickle(path: Path) -> None:
    """Raise ``ValueError`` naming ``path`` unless it holds one complete pickle.

    The opcodes are scanned (``pickletools``), nothing is executed: a truncated or garbled
    ``vecnormalize.pkl`` is found when an experiment is validated, while the file itself is
    unpickled only when an episode runs.
    """
    import pickletools

    try:
        with path.open("rb") as f:
            for _ in pickletools.genops(f):
                pass
    except (ValueError, EOFError, OSError) as exc:
        raise ValueError(f"{path} is not a complete pickle ({exc}): a damaged file") from None


def write_policy_file(
    folder: Path,
    *,
    algorithm: str,
    controlled: Sequence[str] | None,
    teammates: str,
    teammate_options: Mapping[str, Any],
    allocation_channel: bool,
    allocation_variant: str,
    normalize_obs: bool,
    **extra: Any,
) -> Path:
    """Write ``folder/policy.json`` describing how the model in ``folder`` acts."""
    data = {
        "format": FORMAT,
        "algorithm": algorithm,
        "model": MODEL_FILE,
        "normalizer": NORMALIZER_FILE if normalize_obs else None,
        "controlled": list(controlled) if controlled is not None else None,
        "teammates": teammates,
        "teammate_options": dict(teammate_options),
        "allocation_channel": allocation_channel,
        "allocation_variant": allocation_variant,
        **extra,
    }
    path = folder / POLICY_FILE
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return path


class SB3Policy:
    """Acts with an SB3 model for the ``controlled`` robots and ``teammates`` for the others.

    Args:
        env: the ``acp_env`` env (or a wrapper of it) the policy acts in.
        model: a loaded SB3 model (``PPO``/``SAC``) whose observation space matches the env's
            (plus the allocation channel when ``allocation_channel``).
        controlled: the robots the model drives (None: every robot).
        teammates, teammate_options: the scripted policy of the other robots.
        normalizer: an SB3 ``VecNormalize`` whose observation statistics are applied (or None).
        normalizer_file: or a ``vecnormalize.pkl`` to unpickle into ``normalizer`` when the
            first episode starts (not when the policy is built: an experiment is validated by
            building its policies, and a pickle runs code).
        allocation_channel, allocation_variant: build the observation as in training
            (:class:`train.wrappers.AllocationRaster`).
        deterministic: act with the mean action (True) or sample from the policy's action
            distribution with this policy's own generator (seeded by ``seed`` and ``reset``;
            SB3's ``predict`` would draw from torch's global one).
        torch_threads: torch intra-op threads during the forward pass (restored after; one
            thread is fastest for a few robots and does not compete with env workers).
        seed: default seed of the sampling and of the teammates, as for the scripted policies.
    """

    def __init__(
        self,
        env: Any,
        model: Any,
        *,
        controlled: Sequence[str] | None = None,
        teammates: str = "pf_dwaa",
        teammate_options: Mapping[str, Any] | None = None,
        normalizer: Any = None,
        normalizer_file: Path | None = None,
        allocation_channel: bool = False,
        allocation_variant: Literal["paper", "consistent"] = "consistent",
        deterministic: bool = True,
        torch_threads: int | None = 1,
        seed: int | None = None,
    ) -> None:
        self.env = env.unwrapped
        robots = list(self.env.possible_agents)
        self.controlled = list(robots if controlled is None else controlled)
        unknown = [a for a in self.controlled if a not in robots]
        if unknown:
            raise ValueError(f"controlled: unknown robot(s) {unknown}; robots are {robots}")
        self.model = model
        self.normalizer = normalizer
        self.normalizer_file = normalizer_file
        self.deterministic = deterministic
        self.torch_threads = torch_threads
        self.raster = AllocationRaster(self.env, allocation_variant) if allocation_channel else None
        self._check_spaces()
        scripted = [a for a in robots if a not in self.controlled]
        self.teammate: Policy | None = (
            make_policy(teammates, env, seed=seed, **dict(teammate_options or {}))
            if scripted
            else None
        )
        self.forward_ms: list[float] = []
        self._rng = np.random.default_rng(seed)

    def _check_spaces(self) -> None:
        expected = self.model.observation_space["belief"].shape
        space = self.env.observation_space(self.env.possible_agents[0])
        got = space["belief"].shape
        if self.raster is not None:
            got = (got[0] + 1, *got[1:])
        if tuple(expected) != tuple(got):
            raise ValueError(
                f"the model expects belief rasters of shape {tuple(expected)}, this "
                f"env gives {tuple(got)}"
                f"{' with the allocation channel' if self.raster else ''}: evaluate "
                "on the scenario (observation.cell, map) the model was trained on"
            )

    def _load_normalizer(self) -> None:
        """Unpickle ``normalizer_file`` (once) into ``normalizer``."""
        if self.normalizer_file is None or self.normalizer is not None:
            return
        try:
            with self.normalizer_file.open("rb") as f:
                normalizer = pickle.load(f)  # SB3's own format (VecNormalize.save); trusted
        except Exception as exc:
            raise ValueError(
                f"{self.normalizer_file} could not be unpickled "
                f"({type(exc).__name__}: {str(exc)[:200]})"
            ) from None
        normalizer.training = False
        self.normalizer = normalizer

    def reset(self, seed: int | None = None) -> None:
        self._load_normalizer()
        self.forward_ms = []
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        if self.teammate is not None:
            self.teammate.reset(seed=seed)

    def act(self, observations: dict[str, Any], infos: dict[str, dict[str, Any]]) -> Actions:
        self._load_normalizer()
        learners = [a for a in observations if a in self.controlled]
        actions: Actions = {}
        if learners:
            t0 = time.perf_counter()
            obs = {a: observations[a] for a in learners}
            if self.raster is not None:
                obs = self.raster.add(obs)
            batch = {key: np.stack([obs[a][key] for a in learners]) for key in ("belief", "state")}
            if self.normalizer is not None:
                batch = self.normalizer.normalize_obs(batch)
            with torch_threads(self.torch_threads):
                if self.deterministic:
                    out, _ = self.model.predict(batch, deterministic=True)
                else:
                    out = self._sample(batch)
            actions.update(
                {a: np.asarray(out[j], dtype=np.float32) for j, a in enumerate(learners)}
            )
            self.forward_ms.append(1e3 * (time.perf_counter() - t0))
        others = [a for a in observations if a not in self.controlled]
        if others and self.teammate is not None:
            actions.update(self.teammate.act({a: observations[a] for a in others}, infos))
        return actions

    def _sample(self, batch: dict[str, NDArray[np.float32]]) -> NDArray[np.float32]:
        """Actions (k, 2) drawn from the model's Gaussian with ``self._rng``, post-processed as
        SB3's ``predict`` does (PPO: clipped to the action box; SAC: tanh-squashed, rescaled)."""
        policy = self.model.policy
        obs, _ = policy.obs_to_tensor(batch)
        with th.no_grad():
            actor = getattr(policy, "actor", None)
            if actor is not None:  # SAC: a squashed Gaussian
                mean, log_std, _ = actor.get_action_dist_params(obs)
                std = log_std.exp()
            else:
                dist = policy.get_distribution(obs).distribution
                mean, std = dist.mean, dist.stddev
        mu, sd = mean.cpu().numpy(), std.cpu().numpy()
        raw = mu + sd * self._rng.standard_normal(mu.shape)
        space = self.model.action_space
        if actor is not None:
            out = space.low + 0.5 * (np.tanh(raw) + 1.0) * (space.high - space.low)
        else:
            out = np.clip(raw, space.low, space.high)
        return np.asarray(out, dtype=np.float32)

    def metrics(self) -> dict[str, Any]:
        """``mean_policy_ms``/``p95_policy_ms`` (observation + forward), then the teammates'."""
        times = np.asarray(self.forward_ms)
        out: dict[str, Any] = {
            "mean_policy_ms": float(times.mean()) if len(times) else float("nan"),
            "p95_policy_ms": float(np.percentile(times, 95)) if len(times) else float("nan"),
        }
        teammate_metrics = getattr(self.teammate, "metrics", None)
        if callable(teammate_metrics):
            out.update(teammate_metrics())
        return out


def _model_folder(model: str | Path) -> tuple[Path, Path]:
    path = Path(model)
    if path.is_dir():
        path = path / MODEL_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"model=PATH: no SB3 model at {path} (give a model.zip or the "
            "folder acp train wrote it to)"
        )
    return path.parent, path


def make_sb3_policy(env: Any, model: str | Path | None = None, **options: Any) -> SB3Policy:
    """Entry point of the ``sb3`` method: ``make_policy("sb3", env, model=PATH, **options)``.

    ``model`` is a ``model.zip`` written by ``acp train`` (or its folder). ``options`` override
    the folder's ``policy.json``: ``algorithm``, ``controlled``, ``teammates``,
    ``teammate_options``, ``allocation_channel``, ``allocation_variant``, and the keyword
    arguments of :class:`SB3Policy` (``deterministic``, ``torch_threads``, ``seed``);
    ``device`` (default ``"cpu"``) places the network.
    """
    if model is None:
        raise ValueError("the sb3 method needs model=PATH (a model.zip written by acp train)")
    folder, zip_path = _model_folder(model)
    info = _policy_info(folder / POLICY_FILE)
    keys = {
        "algorithm",
        "controlled",
        "teammates",
        "teammate_options",
        "allocation_channel",
        "allocation_variant",
        "deterministic",
        "torch_threads",
        "seed",
        "device",
    }
    unknown = sorted(set(options) - keys)
    if unknown:
        raise ValueError(f"sb3: unknown option(s) {unknown}; options are {sorted(keys)}")
    settings = {k: info[k] for k in keys & set(info)} | options
    device = settings.pop("device", "cpu")
    algorithm = settings.pop("algorithm", "ppo")
    normalizer_file = None
    if info.get("normalizer"):
        normalizer_file = folder / str(info["normalizer"])
        if not normalizer_file.is_file():
            raise FileNotFoundError(
                f"{folder / POLICY_FILE} names the normaliser {info['normalizer']}, which is "
                f"not in {folder}"
            )
        check_pickle(normalizer_file)
    loaded = load_model(zip_path, algorithm, device)
    if info.get("macro"):  # trained on goal actions (train.macro)
        from train.macro_sb3 import make_macro_sb3_policy

        return make_macro_sb3_policy(  # type: ignore[return-value]
            env,
            loaded,
            info["macro"],
            deterministic=settings.get("deterministic", True),
            seed=settings.get("seed"),
            normalizer=_unpickle_normalizer(normalizer_file),
            torch_threads=settings.get("torch_threads", 1),
            controlled=settings.get("controlled"),
            teammates=settings.get("teammates", "pf_dwaa"),
            teammate_options=settings.get("teammate_options"),
        )
    return SB3Policy(env, loaded, normalizer_file=normalizer_file, **settings)


def _unpickle_normalizer(path: Path | None) -> Any:
    """The ``VecNormalize`` saved at ``path`` (None without one), ready to apply: trusted code."""
    if path is None:
        return None
    with path.open("rb") as f:
        normalizer = pickle.load(
            f
        )  # SB3's own format (VecNormalize.save); model folders are trusted
    normalizer.training = False
    return normalizer


def _policy_info(path: Path) -> dict[str, Any]:
    """``policy.json`` of a model folder ({} if there is none); a damaged one names itself."""
    if not path.is_file():
        return {}
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not valid JSON ({exc}): a damaged model folder") from None
    if not isinstance(info, dict):
        raise ValueError(f"{path} must hold a JSON object, got {type(info).__name__}")
    return info
