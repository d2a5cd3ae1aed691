"""Experiment files: the schema, defaults, grid-key classification, clean errors, shipped files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from acp_env.cli import main
from acp_env.policies import available_policies
from acp_eval.config import (
    ExperimentError,
    is_scenario_key,
    list_experiments,
    load_experiment,
)
from acp_eval.specs import expand

SHIPPED = {
    "smoke",
    "fig5_horizon",
    "fig6_robots",
    "hospital_methods",
    "corridor",
    "all_baselines",
    "dwaa_overlap",
    "two_rooms_methods",
    "learned_two_rooms",
}

MINIMAL = """\
scenarios: [{name: two_rooms}]
methods: [{name: pf_dwaa, horizon: 20}, {name: random}]
seeds: 2
"""


def write(tmp_path: Path, text: str, name: str = "exp.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_minimal_experiment_of_the_issue_is_complete(tmp_path: Path) -> None:
    config, base, text = load_experiment(write(tmp_path, MINIMAL))
    assert config.name == "exp"  # the file's stem
    assert config.seed_list == [0, 1]
    assert [m.key for m in config.methods] == ["pf_dwaa", "random"]
    assert config.methods[0].options == {"horizon": 20}
    assert config.grid == {} and not config.traces and config.snapshot.enabled
    assert base == tmp_path.resolve() and text == MINIMAL
    assert len(expand(config, base)) == 4


def test_grid_keys_split_into_scenario_overrides_and_method_options() -> None:
    assert is_scenario_key("robots.count")
    assert is_scenario_key("sensor.fn")
    assert not is_scenario_key("horizon")
    assert not is_scenario_key("foo.bar")  # not a scenario block


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\n", "seeds: Field required"),
        (
            "scenarios: [{name: two_rooms, overide: {}}]\nmethods: [{name: random}]\nseeds: 1\n",
            "scenarios[0].overide: Extra inputs are not permitted",
        ),
        ("scenarios: []\nmethods: [{name: random}]\nseeds: 1\n", "scenarios: List should have"),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: 0\n",
            "seeds: a seed count must be between 1",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: [1, 1]\n",
            "seeds must be distinct",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}, {name: random}]\nseeds: 1\n",
            "methods[1]: label 'random' repeats methods[0]",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: 1\n"
            "grid: {foo.bar: [1, 2]}\n",
            "grid key 'foo.bar'",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: 1\n"
            "grid: {seed: [1, 2]}\n",
            "would clash with the results column",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: 1\n"
            "episode: {mode: search}\n",
            "episode.mode",
        ),
        (
            "scenarios: [{name: two_rooms}]\nmethods: [{name: random}]\nseeds: 1\n"
            "snapshot: {method: pf_dwaa}\n",
            "snapshot.method: unknown label",
        ),
        ("- just a list\n", "must hold a mapping"),
        ("scenarios: [{name: two_rooms\n", "not valid YAML"),
    ],
)
def test_a_bad_experiment_names_the_field(tmp_path: Path, text: str, expected: str) -> None:
    with pytest.raises(ExperimentError) as err:
        load_experiment(write(tmp_path, text))
    assert expected in str(err.value)


def test_a_bad_scenario_override_names_the_entry_and_the_field(tmp_path: Path) -> None:
    config, base, _ = load_experiment(
        write(
            tmp_path,
            MINIMAL.replace(
                "{name: two_rooms}", "{name: two_rooms, overrides: {filter.n_particles: 0}}"
            ),
        )
    )
    pattern = r"(?s)scenarios\[0\] \(two_rooms\).*filter.n_particles"
    with pytest.raises(ExperimentError, match=pattern):
        expand(config, base)


def test_a_bad_grid_value_names_the_grid_point(tmp_path: Path) -> None:
    config, base, _ = load_experiment(write(tmp_path, MINIMAL + "grid: {robots.count: [2, 99]}\n"))
    with pytest.raises(ExperimentError, match=r"(?s)robots.count.: 99.*robots.count"):
        expand(config, base)


def test_cli_reports_a_bad_experiment_with_exit_2_and_no_traceback(tmp_path: Path) -> None:
    path = write(tmp_path, MINIMAL.replace("seeds: 2", "seeds: -3"))
    proc = subprocess.run(
        [sys.executable, "-m", "acp_env.cli", "eval", str(path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "seeds" in proc.stderr and proc.stderr.startswith("acp eval: error:")
    assert not (tmp_path / "out" / "episodes.csv").exists()


@pytest.mark.parametrize(
    ("options", "expected"),
    [
        ("{name: no_such_method}", "unknown policy 'no_such_method'"),
        ("{name: random, no_such_option: 1}", "method 'random'"),
        ("{name: random, hold_s: -1}", "hold_s must be > 0"),
    ],
)
def test_cli_rejects_bad_methods_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture, options: str, expected: str
) -> None:
    path = write(tmp_path, f"scenarios: [{{name: two_rooms}}]\nmethods: [{options}]\nseeds: 1\n")
    assert main(["eval", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not (tmp_path / "out" / "episodes.csv").exists()


def test_unknown_shipped_experiment(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    assert main(["eval", "no_such_experiment", "--out", str(tmp_path)]) == 2
    assert "unknown experiment 'no_such_experiment'" in capsys.readouterr().err


def test_every_shipped_experiment_loads_and_expands() -> None:
    assert set(list_experiments()) >= SHIPPED
    registered = set(available_policies())
    for name in list_experiments():
        config, base, _ = load_experiment(name)
        specs = expand(config, base)
        assert specs, name
        assert len({s.episode_id for s in specs}) == len(specs)
        # the scripted methods come from baselines; they must be registered names
        unknown = {m.name for m in config.methods} - registered
        assert not unknown, f"{name}: {unknown} not registered"
