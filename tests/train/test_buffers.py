"""``ChannelsLastDictRolloutBuffer``: SB3's samples, the images channels-last without a copy,
and PPO training bit for bit as with SB3's own buffer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer
from stable_baselines3.common.utils import set_random_seed

from acp_env.config import ScenarioConfig
from train import buffers
from train.buffers import ChannelsLastDictRolloutBuffer
from train.config import load_train_config
from train.policy import load_model
from train.trainer import train

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SPACE = spaces.Dict(
    {
        "belief": spaces.Box(0.0, 1.0, (3, 5, 7), np.float32),
        "state": spaces.Box(-1.0, 1.0, (4,), np.float32),
    }
)
ACTIONS = spaces.Box(-1.0, 1.0, (2,), np.float32)


def _filled(
    cls: type[DictRolloutBuffer], steps: int = 6, envs: int = 3, rollouts: int = 1
) -> DictRolloutBuffer:
    """A full buffer of ``cls`` after ``rollouts`` random rollouts (seed 0), reset between."""
    rng = np.random.default_rng(0)
    buffer = cls(steps, SPACE, ACTIONS, device="cpu", n_envs=envs)
    for rollout in range(rollouts):
        if rollout:
            next(buffer.get(batch_size=None))  # as PPO's update: the arrays are reordered
            buffer.reset()
        for _ in range(steps):
            obs = {key: rng.random((envs, *s.shape), dtype=np.float32) for key, s in SPACE.items()}
            buffer.add(
                obs,
                rng.random((envs, 2), dtype=np.float32),
                rng.random(envs),
                np.zeros(envs),
                torch.as_tensor(rng.random(envs)),
                torch.as_tensor(rng.random(envs)),
            )
        buffer.compute_returns_and_advantage(torch.as_tensor(rng.random(envs)), np.zeros(envs))
    return buffer


@pytest.mark.parametrize("rollouts", [1, 3])
def test_minibatches_are_sb3s_with_channels_last_images(rollouts: int) -> None:
    """The same minibatches as SB3's buffer, also after resets (the kept arrays refilled)."""
    ours = _filled(ChannelsLastDictRolloutBuffer, rollouts=rollouts)
    theirs = _filled(DictRolloutBuffer, rollouts=rollouts)
    set_random_seed(3)  # SB3 shuffles with numpy's global generator, seeded so
    got = list(ours.get(batch_size=5))
    set_random_seed(3)
    expected = list(theirs.get(batch_size=5))
    assert len(got) == len(expected) == 4  # 18 samples: 5, 5, 5, 3
    for a, b in zip(got, expected, strict=True):
        belief = a.observations["belief"]
        assert belief.shape == b.observations["belief"].shape
        assert belief.is_contiguous(memory_format=torch.channels_last)
        assert torch.equal(belief, b.observations["belief"])
        assert torch.equal(a.observations["state"], b.observations["state"])
        for field in ("actions", "old_values", "old_log_prob", "advantages", "returns"):
            assert torch.equal(getattr(a, field), getattr(b, field)), field


def test_a_second_pass_and_a_reset_keep_the_samples_and_the_arrays() -> None:
    """``get`` again (PPO's next epoch) reuses the reordered rows; ``reset`` goes back to SB3's
    layout in the same array (no fresh 223 MB per rollout)."""
    buffer = _filled(ChannelsLastDictRolloutBuffer)
    rows = buffer.observations["belief"]
    first = next(buffer.get(batch_size=None)).observations["belief"]
    again = next(buffer.get(batch_size=None)).observations["belief"]
    assert sorted(first.flatten().tolist()) == sorted(again.flatten().tolist())
    buffer.reset()
    assert buffer.observations["belief"] is rows
    assert rows.shape == (6, 3, 3, 5, 7)  # SB3's layout while filling


def test_ppo_trains_bit_for_bit_as_with_sb3s_buffer(
    small_scenario: ScenarioConfig, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = tmp_path / "small.yaml"
    scenario.write_text(yaml.safe_dump(small_scenario.model_dump(mode="json")))
    raw = {
        "name": "tiny",
        "total_steps": 256,
        "seed": 5,
        "env": {"copies": 2, "teammates": "random", "scenario": str(scenario)},
        "policy": {"channels": [2, 4], "pool": [2, 2], "features_dim": 8, "state_features": 4},
        "ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 2},
        "eval": {"at_end": False, "reference": None},
        "progress_bar": False,
    }
    ours = train(load_train_config(raw), tmp_path / "ours")
    assert load_model(ours.model_path, "ppo").rollout_buffer_class is ChannelsLastDictRolloutBuffer
    monkeypatch.setattr(buffers, "ChannelsLastDictRolloutBuffer", DictRolloutBuffer)
    theirs = train(load_train_config(raw), tmp_path / "theirs")
    a = load_model(ours.model_path, "ppo").policy.state_dict()
    b = load_model(theirs.model_path, "ppo").policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_consumer_that_stops_early_or_an_error_leaves_no_thread_behind(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The next minibatch is gathered in a helper thread: PPO's early stop (target_kl) closes
    the generator, and an error while gathering reaches the consumer; neither hangs."""
    import threading

    buffer = _filled(ChannelsLastDictRolloutBuffer)
    for _ in buffer.get(batch_size=5):
        break  # PPO's target_kl early stop
    assert len(list(buffer.get(batch_size=5))) == 4  # the next epoch: every minibatch
    calls = []
    gather = buffer._get_samples

    def failing(batch_inds: np.ndarray, env: object = None) -> object:
        calls.append(len(batch_inds))
        if len(calls) == 2:
            raise MemoryError("gather failed")
        return gather(batch_inds)

    monkeypatch.setattr(buffer, "_get_samples", failing)
    got = []
    with pytest.raises(MemoryError, match="gather failed"):
        got.extend(buffer.get(batch_size=5))
    assert len(got) == 1  # the first minibatch, then the error of the second
    assert not [t for t in threading.enumerate() if t.name.startswith("acp-minibatch")]
