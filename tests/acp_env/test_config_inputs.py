"""Hostile scenario input (issue 12): alias bombs, huge rasters, lax coercion, paths out of
``configs/``, files that are not text, actions that are not real numbers. Each is refused at
load time, quickly, with a message that names the file or the field."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import acp_env
from acp_env.config import (
    MAX_RASTER_CELLS,
    ScenarioError,
    config_dir,
    load_scenario,
    safe_load_yaml,
    short_repr,
)

BOMB = "\n".join(
    ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    + [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 9)]
)  # 10^9 leaves in ~700 bytes


def test_an_alias_bomb_is_refused_at_load(tmp_path: Path) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(BOMB + "\nname: bomb\n")
    with pytest.raises(ScenarioError, match=r"bomb.yaml is refused: it expands through YAML"):
        load_scenario(path)
    with pytest.raises(ValueError, match="aliases"):
        safe_load_yaml(BOMB)


def test_a_recursive_alias_is_refused() -> None:
    with pytest.raises(ValueError, match="recursive"):
        safe_load_yaml("a: &a [1, *a]")


def test_modest_aliases_still_load() -> None:
    text = "base: &b {count: 2, radius: 0.3}\none: *b\ntwo: *b\nthree: [*b, *b]\n"
    data = safe_load_yaml(text)
    assert data["three"][1] == {"count": 2, "radius": 0.3}
    assert data == yaml.safe_load(text)


def test_error_messages_show_a_bounded_repr() -> None:
    nested: Any = list(range(10))
    for _ in range(8):
        nested = [nested] * 10  # shared, as aliases make it: 10^9 leaves
    text = short_repr(nested)
    assert len(text) <= 200
    with pytest.raises(ScenarioError) as err:
        load_scenario("two_rooms", overrides={"robots.count": nested})
    assert len(str(err.value)) < 400


def test_a_huge_map_raster_is_refused_naming_the_fields() -> None:
    """The issue's 5 km room at 1 cm: 932 GiB before; now a validation error."""
    overrides = {"map.rooms.0.x": [-2500.0, 2500.0], "map.cell_size": 0.01}
    with pytest.raises(ScenarioError, match=r"map: the map raster would have .* cell_size 0.01"):
        load_scenario("two_rooms", overrides=overrides)
    hospital = load_scenario("hospital")  # the largest shipped floor fits with room to spare
    rows, cols = acp_env.parallel_env("hospital").floorplan.shape
    assert rows * cols < MAX_RASTER_CELLS / 4
    assert hospital.map.cell_size == 0.05


@pytest.mark.parametrize(
    ("field", "cell"), [("observation.cell", 0.05), ("reward.entropy_cell", 1e-3)]
)
def test_fine_belief_grids_are_refused_naming_the_field(field: str, cell: float) -> None:
    wide = {"map.rooms.0.x": [-2000.0, 2000.0], "map.cell_size": 0.5}  # a coarse map raster
    with pytest.raises(ScenarioError, match=rf"{field} = {cell} m makes a .* use a larger"):
        load_scenario("two_rooms", overrides={**wide, field: cell})


def test_identical_doors_are_reported_as_overlapping_doors() -> None:
    door = {"rooms": ["large", "small"], "at": 0.0}
    with pytest.raises(ScenarioError, match=r"doors\[1\] overlaps doors\[0\]"):
        load_scenario("two_rooms", overrides={"map.doors": [door, door, door]})


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("robots.count", True, "expected an integer, got bool"),
        ("robots.count", "3", "expected an integer, got str"),
        ("robots.count", 3.0, "expected an integer, got float"),
        ("filter.n_particles", "1e3", "expected an integer, got str"),
        ("robots.radius", "0.3", "expected a number, got str"),
        ("robots.max_speed", False, "expected a number, got bool"),
        ("robots.starts", [["1", 2.0]], "item 0: item 0: expected a number, got str"),
    ],
)
def test_numbers_are_not_coerced(field: str, value: object, expected: str) -> None:
    with pytest.raises(ScenarioError, match=rf"{field}: {expected}"):
        load_scenario("two_rooms", overrides={field: value})


def test_integers_still_serve_as_floats_and_numpy_scalars_as_numbers() -> None:
    cfg = load_scenario(
        "two_rooms_end", overrides={"robots.radius": 1, "robots.starts.0": [-18, -3]}
    )
    assert cfg.robots.radius == 1.0 and cfg.robots.starts[0] == (-18.0, -3.0)
    cfg = load_scenario(
        "two_rooms", overrides={"robots.count": np.int64(3), "robots.radius": np.float32(0.25)}
    )
    assert cfg.robots.count == 3 and cfg.robots.radius == 0.25
    with pytest.raises(ScenarioError, match="expected an integer, got bool"):
        load_scenario("two_rooms", overrides={"robots.count": np.bool_(True)})


@pytest.mark.parametrize("name", ["../experiments/smoke", "../../pyproject", "/etc/passwd"])
def test_a_scenario_name_cannot_leave_configs(name: str) -> None:
    with pytest.raises(ScenarioError, match=r"unknown scenario .*shipped scenarios are"):
        load_scenario(name)
    assert (config_dir() / "experiments" / "smoke.yaml").is_file()  # it exists, yet is refused


def test_a_file_that_is_not_utf8_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin1.yaml is not UTF-8 text \(byte 9"):
        load_scenario(path)


def test_big_files_use_the_c_loader_when_installed() -> None:
    from acp_env import yaml_io

    if getattr(yaml, "CSafeLoader", None) is None:
        pytest.skip("PyYAML without libyaml")
    assert issubclass(yaml_io._SAFE_LOADER, yaml.CSafeLoader)


def test_exponents_without_a_dot_are_numbers() -> None:
    data = safe_load_yaml("lr: 3e-4\nn: 1E3\nname: 1e3x\ncount: 3\ntext: '3e-4'\n")
    assert data == {"lr": 3e-4, "n": 1000.0, "name": "1e3x", "count": 3, "text": "3e-4"}


@pytest.mark.parametrize(
    "action",
    [["0.5", "0.5"], np.array([0.5 + 1j, 0.0]), [True, False], np.array(["1", "0"])],
    ids=["numeric-text", "complex", "bool", "text-array"],
)
def test_actions_must_be_real_numbers(action: object) -> None:
    env = acp_env.parallel_env("two_rooms", **{"robots.count": 1, "filter.n_particles": 20})
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action of robot_0 must be two numbers .*real"):
        env.step({"robot_0": action})
