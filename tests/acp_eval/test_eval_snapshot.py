"""The Fig. 2 snapshot: which episode it replays, the data it saves, the figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acp_eval.config import ExperimentError, load_experiment
from acp_eval.plots import plot_snapshot
from acp_eval.snapshot import capture_snapshot, snapshot_spec
from acp_eval.specs import expand


def experiment(**snapshot: object) -> dict[str, object]:
    return {
        "scenarios": [{"name": "two_rooms", "overrides": {"filter.n_particles": 300}}],
        "methods": [{"name": "random"}, {"name": "pf_dwaa", "horizon": 5}],
        "grid": {"robots.count": [2, 3]},
        "seeds": [4, 5],
        "snapshot": {"time_s": 1.0, **snapshot},
    }


def test_the_snapshot_episode_defaults_to_the_first_of_everything() -> None:
    config = load_experiment(experiment()).config
    spec = snapshot_spec(config, expand(config, "."))
    assert (spec.scenario, spec.method, spec.seed) == ("two_rooms", "random", 4)
    assert spec.params == {"robots.count": 2}


def test_the_snapshot_episode_can_be_chosen() -> None:
    config = load_experiment(
        experiment(method="pf_dwaa", seed=11, params={"robots.count": 3})
    ).config
    spec = snapshot_spec(config, expand(config, "."))
    assert (spec.method, spec.seed, spec.params) == ("pf_dwaa", 11, {"robots.count": 3})
    with pytest.raises(ExperimentError, match=r"snapshot\.params"):
        load_experiment(experiment(params={"horizon": 3}))


def test_capture_and_draw_with_particle_owners(tmp_path: Path) -> None:
    config = load_experiment(experiment(method="pf_dwaa", params={"robots.count": 3})).config
    path = capture_snapshot(config, expand(config, "."), tmp_path)
    assert path.name == "two_rooms__pf_dwaa.npz"
    with np.load(path) as d:
        assert d["particles"].shape == (300, 2) and d["robots"].shape == (3, 2)
        assert float(d["time_s"]) == pytest.approx(1.0)
        owners = d["owners"]
        assert owners.shape == (300,) and set(np.unique(owners)) <= {-1, 0, 1, 2}
        assert (owners >= 0).any()  # pf_dwaa annotates who owns which particle
        assert d["path_offsets"].shape == (4,)
    png = plot_snapshot(path, tmp_path / "snap.png")
    assert png.stat().st_size > 10_000
