"""Expansion of an experiment into episode specs: the product, precedence, stable ids."""

from __future__ import annotations

import dataclasses

import pytest

from acp_env.config import ScenarioConfig, load_scenario
from acp_eval.config import ExperimentConfig, load_experiment
from acp_eval.specs import EpisodeSpec, episode_id, expand


def experiment(**changes: object) -> ExperimentConfig:
    data: dict[str, object] = {
        "scenarios": [{"name": "two_rooms", "overrides": {"robots.count": 3}}],
        "methods": [{"name": "random", "hold_s": 0.4}, {"name": "lawnmower"}],
        "seeds": 2,
    }
    data.update(changes)
    return load_experiment(data).config


def test_expansion_is_the_product_in_a_fixed_order() -> None:
    specs = expand(experiment(grid={"robots.count": [1, 2], "hold_s": [0.2, 1.0]}), ".")
    assert len(specs) == 1 * 4 * 2 * 2  # scenarios x grid points x methods x seeds
    first = specs[0]
    assert (first.scenario, first.method, first.seed) == ("two_rooms", "random", 0)
    assert first.params == {"robots.count": 1, "hold_s": 0.2}
    assert [s.seed for s in specs[:2]] == [0, 1]
    assert [s.method for s in specs[:4]] == ["random", "random", "lawnmower", "lawnmower"]


def test_precedence_episode_block_then_entry_then_grid() -> None:
    specs = expand(
        experiment(episode={"max_time": 30.0, "mode": "find"}, grid={"robots.count": [2]}), "."
    )
    cfg = specs[0].config
    assert cfg.episode.max_time == 30.0 and cfg.episode.mode == "find"
    assert cfg.robots.count == 2  # the grid beats the entry's robots.count: 3
    assert specs[0].overrides["robots.count"] == 2


def test_grid_method_options_beat_the_entry_options() -> None:
    specs = expand(
        experiment(methods=[{"name": "random", "hold_s": 0.4}], grid={"hold_s": [2.0]}), "."
    )
    assert {s.options["hold_s"] for s in specs} == {2.0}


def test_a_list_of_modes_is_an_axis() -> None:
    specs = expand(experiment(episode={"mode": ["find", "track"]}), ".")
    assert [s.config.episode.mode for s in specs] == ["find"] * 4 + ["track"] * 4
    assert len({s.episode_id for s in specs}) == 8


def test_ids_are_stable_and_depend_on_every_part_of_the_identity() -> None:
    a = expand(experiment(), ".")
    b = expand(experiment(), ".")
    assert [s.episode_id for s in a] == [s.episode_id for s in b]
    spec = a[0]
    assert len(spec.episode_id) == 16
    assert episode_id(spec) == spec.episode_id
    for change in (
        {"seed": 99},
        {"options": {"hold_s": 0.5}},
        {"method": "other"},
        {"config": load_scenario(spec.config, overrides={"filter.n_particles": 17})},
    ):
        other = dataclasses.replace(spec, episode_id="", **change)  # type: ignore[arg-type]
        assert other.episode_id != spec.episode_id, change
    traced = dataclasses.replace(spec, episode_id="", traces=True)
    assert traced.episode_id == spec.episode_id  # traces do not change the episode


# Ids of episodes of results folders written before specs held the typed scenario config (the
# dict of its JSON dump then): these folders must still resume. A deliberate change of what an
# episode is (a scenario file, a config default) changes them, and then these pins with it.
PINNED_SMOKE_IDS = [
    ("random", 0, "f5e168ecb2d27e6f"),
    ("random", 1, "94b106b4dd9ff983"),
    ("pf_dwaa", 0, "70d6337617c54604"),
]
PINNED_IDS = ["7548699e169bef25", "dc319b9072f21c39", "426aba8433a36e99", "4657d45c0b7f87b0"]


def test_ids_of_existing_results_folders_stay_what_they_were() -> None:
    smoke = load_experiment("smoke")
    specs = expand(smoke.config, smoke.base_dir)
    assert [(s.method, s.seed, s.episode_id) for s in specs[:3]] == PINNED_SMOKE_IDS
    assert [s.episode_id for s in expand(experiment(), ".")] == PINNED_IDS


def test_specs_hold_the_typed_config_that_round_trips_through_its_json_dump() -> None:
    for spec in expand(experiment(episode={"mode": ["find", "track"]}), "."):
        assert isinstance(spec.config, ScenarioConfig)
        assert ScenarioConfig.model_validate(spec.config.model_dump(mode="json")) == spec.config
    spec = expand(experiment(), ".")[0]
    with pytest.raises(TypeError, match="must be a ScenarioConfig"):
        dataclasses.replace(spec, config=spec.config.model_dump(mode="json"))


def test_seed_list_and_more_seeds_keep_the_old_ids() -> None:
    two = {s.episode_id for s in expand(experiment(seeds=2), ".")}
    three = {s.episode_id for s in expand(experiment(seeds=3), ".")}
    assert two < three
    listed = expand(experiment(seeds=[5, 9]), ".")
    assert sorted({s.seed for s in listed}) == [5, 9]


def test_relative_scenario_paths_resolve_against_the_experiment_file(tmp_path) -> None:
    from acp_env.config import config_dir

    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "mine.yaml").write_text(
        (config_dir() / "scenarios" / "two_rooms.yaml").read_text()
    )
    path = tmp_path / "exp.yaml"
    path.write_text("scenarios: [{name: sc/mine.yaml}]\nmethods: [{name: random}]\nseeds: 1\n")
    config, base, _ = load_experiment(path)
    specs = expand(config, base)
    assert specs[0].scenario == "mine"  # the label is the file's stem
    assert isinstance(specs[0], EpisodeSpec)


def test_same_episode_twice_is_rejected() -> None:
    with pytest.raises(ValueError, match="label"):
        experiment(scenarios=[{"name": "two_rooms"}, {"name": "two_rooms"}])


def test_a_file_an_option_names_is_identified_by_its_contents(tmp_path, monkeypatch) -> None:
    """A model retrained at the same path is a new episode for --resume; the same bytes are not."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run").mkdir()
    model = tmp_path / "run" / "model.zip"
    model.write_bytes(b"weights v1")
    methods = [{"name": "random", "label": "by_file", "model": "run/model.zip"}]
    methods.append({"name": "random", "label": "by_folder", "model": "run"})

    def ids() -> list[str]:
        return [s.episode_id for s in expand(experiment(methods=methods), ".")]

    first = ids()
    assert ids() == first
    spec = expand(experiment(methods=methods), ".")[0]
    assert set(spec.files) == {"model"} and len(spec.files["model"]) == 64
    model.write_bytes(b"weights v2")
    second = ids()
    assert all(a != b for a, b in zip(first, second, strict=True))
    (tmp_path / "run" / "policy.json").write_text("{}")  # a new file in the folder
    third = ids()
    assert third[:2] == second[:2] and third[2:] != second[2:]  # file methods come first


def test_options_that_name_no_file_keep_their_ids(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    specs = expand(experiment(methods=[{"name": "random", "variant": "paper"}]), ".")
    assert specs[0].files == {}  # "paper" is no file here: the id is the file-free one
    with_file = dataclasses.replace(specs[0], episode_id="", files={"variant": "0" * 64})
    assert with_file.episode_id != specs[0].episode_id
