"""The wheel ships the configs: ``load_scenario`` works from a plain install outside the repo."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
            "--no-deps",
            "--no-build-isolation",
            "--quiet",
            "-w",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("acp-*.whl")
    return path


def test_wheel_holds_the_packages_and_every_shipped_config(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in ("acp_env", "acp_eval", "acp_bench", "baselines", "train"):
        assert f"{package}/__init__.py" in names
    for folder in ("scenarios", "experiments", "train"):
        shipped = {p.name for p in (REPO / "configs" / folder).glob("*.yaml")}
        assert shipped
        assert {f"acp_env/configs/{folder}/{name}" for name in shipped} <= names


def test_installed_wheel_loads_scenarios_outside_the_repo(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--quiet",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    code = "; ".join(
        [
            "import acp_env, pathlib",
            f"assert pathlib.Path(acp_env.__file__).is_relative_to(pathlib.Path({str(target)!r}))",
            "cfg = acp_env.load_scenario('two_rooms')",
            "print(cfg.name, len(acp_env.list_scenarios()))",
        ]
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [
        "two_rooms",
        str(len(list((REPO / "configs" / "scenarios").glob("*.yaml")))),
    ]


def test_the_env_imports_no_tooling() -> None:
    """One-way imports: stepping the env loads neither the suite, the benchmarks, the planners,
    the trainer nor their heavy dependencies (plots, progress bars, torch)."""
    code = "; ".join(
        [
            "import sys, acp_env",
            "env = acp_env.parallel_env('two_rooms')",
            "env.reset(seed=0)",
            "env.step({a: env.action_space(a).sample() for a in env.agents})",
            "bad = ('acp_eval', 'acp_bench', 'baselines', 'train', 'matplotlib', 'tqdm', 'torch')",
            "print(sorted(m for m in sys.modules if m.split('.')[0] in bad))",
        ]
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
