"""The backend switch: ACP_BACKEND, run-time selection, the fallback to numpy with one warning,
and compiled kernels without a writable cache dir (a read-only install)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import acp_env
from acp_env import backend
from acp_env.backend import BackendWarning, get_backend, numba_available, set_backend, use_backend

REPO = Path(__file__).resolve().parents[2]
needs_numba = pytest.mark.skipif(not numba_available(), reason="numba is not available")


def _python(code: str, cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess[str]:
    return _run([sys.executable, "-c", code], cwd, env)


def _acp(*args: str) -> subprocess.CompletedProcess[str]:
    """``acp ARGS`` (the real CLI) in a subprocess."""
    return _run([sys.executable, "-m", "acp_env.cli", *args], None, {})


def _run(cmd: list[str], cwd: Path | None, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        cmd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
        env={**os.environ, **env},
        cwd=cwd,
    )


def test_use_backend_switches_and_restores() -> None:
    before = get_backend()
    with use_backend("numpy") as active:
        assert active == "numpy" == get_backend()
        assert backend.env_kernels() is None
    assert get_backend() == before


def test_unknown_backend_names_the_choices() -> None:
    with pytest.raises(ValueError, match=r"backend must be one of \['numpy', 'numba'\], got 'c'"):
        set_backend("c")


def test_acp_backend_environment_variable() -> None:
    code = "from acp_env.backend import get_backend; print(get_backend())"
    assert _python(code, ACP_BACKEND="numpy").stdout.strip() == "numpy"
    bad = _python(code, ACP_BACKEND="fortran")
    assert bad.returncode != 0
    assert "ACP_BACKEND must be one of ['numpy', 'numba'], got 'fortran'" in bad.stderr


def _ctrl_c_inside_a_kernel() -> None:
    """What numba's dispatcher makes of a KeyboardInterrupt raised inside a kernel."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as exc:
        raise SystemError("CPUDispatcher returned a result with an exception set") from exc


def test_ctrl_c_during_the_self_test_interrupts_and_does_not_fall_back(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import acp_env._kernels as kernels

    monkeypatch.setattr(kernels, "self_test", _ctrl_c_inside_a_kernel)
    monkeypatch.setattr(backend._state, "numba_ok", None)
    with pytest.raises(KeyboardInterrupt):
        backend.numba_available()
    assert backend._state.numba_ok is None  # undecided: the next call tests again


def test_failed_self_test_falls_back_with_one_warning(monkeypatch: pytest.MonkeyPatch) -> None:
    import acp_env._kernels as kernels

    def broken() -> None:
        raise RuntimeError("LLVM is on strike")

    monkeypatch.setattr(kernels, "self_test", broken)
    monkeypatch.setattr(backend._state, "numba_ok", None)
    monkeypatch.setattr(backend._state, "warned", False)
    monkeypatch.setattr(backend._state, "name", None)
    monkeypatch.setenv("ACP_BACKEND", "numba")
    with pytest.warns(BackendWarning, match="LLVM is on strike") as caught:
        assert get_backend() == "numpy"
    assert len(caught) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no second warning
        assert set_backend("numba") == "numpy"
    assert backend.env_kernels() is None


def test_missing_numba_runs_on_numpy_with_one_warning() -> None:
    code = (
        "import sys; sys.modules['numba'] = None\n"  # import numba raises ImportError
        "import acp_env\n"
        "env = acp_env.parallel_env('two_rooms'); env.reset(seed=0)\n"
        "env.step({a: [0.5, 0.0] for a in env.agents})\n"
        "from acp_env.backend import get_backend; print(get_backend())\n"
    )
    proc = _python(code, ACP_BACKEND="numba", PYTHONWARNINGS="default")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "numpy"
    assert proc.stderr.count("BackendWarning") == 1
    assert "the numba backend is not available" in proc.stderr


@needs_numba
def test_the_backend_starts_without_importing_scipy_linalg_and_blas_still_works() -> None:
    """numba's BLAS probe finds scipy.linalg instead of importing it (0.2 s of the start); the
    real check is back in place, and a kernel that calls BLAS still compiles and runs."""
    code = (
        "import sys\n"
        "import acp_env\n"
        "from acp_env import backend\n"
        "assert backend.numba_available()\n"
        "print('scipy.linalg' in sys.modules)\n"
        "import numba, numpy as np, numba.np.arraymath as am, numba.np.linalg as la\n"
        "print(am._HAVE_BLAS, la.ensure_blas.__qualname__, am.ensure_blas is la.ensure_blas)\n"
        "a = np.arange(6.0).reshape(2, 3)\n"
        "print(numba.njit(lambda x: np.dot(x, x.T))(a).tolist() == (a @ a.T).tolist())\n"
    )
    proc = _python(code, ACP_BACKEND="numba")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "True", "ensure_blas", "True", "True"]


@needs_numba
def test_read_only_install_compiles_into_a_temporary_cache(tmp_path: Path) -> None:
    """No writable cache dir (package dir, NUMBA_CACHE_DIR, ~/.cache): a temp dir is used."""
    site = tmp_path / "site"
    for package in ("acp_env", "baselines"):
        shutil.copytree(
            REPO / package, site / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    (site / "acp_env" / "_kernels" / "__pycache__").write_text("not a directory")  # no in-tree
    blocker = tmp_path / "a_file"
    blocker.write_text("")  # nothing can be created below a file (even by root)
    code = (
        "import numpy as np, acp_env, acp_env.backend as b\n"
        f"assert acp_env.__file__.startswith({str(site)!r}), acp_env.__file__\n"
        "assert b.numba_available(), b._state.numba_error\n"
        "from acp_env._kernels import cache_dir, env\n"
        "x = np.linspace(0, 1, 1000)\n"
        "assert env.pairwise_sum(x, 0, x.size) == x.sum()\n"
        "print(cache_dir())\n"
    )
    proc = _python(
        code,
        cwd=tmp_path,  # not the repository, whose acp_env would come first on sys.path
        PYTHONPATH=str(site),
        NUMBA_CACHE_DIR=str(blocker / "numba"),
        HOME=str(blocker / "home"),
        XDG_CACHE_HOME=str(blocker / "cache"),
        PYTHONWARNINGS="default",
    )
    assert proc.returncode == 0, proc.stderr
    assert "no writable numba cache dir" in proc.stderr
    assert "acp-numba-cache-" in proc.stdout


@needs_numba
def test_acp_warmup_compiles_every_kernel() -> None:
    proc = _acp("warmup")
    assert proc.returncode == 0, proc.stderr
    # the env's parts, and the planners' registered through the acp_env.warmups entry points
    for part in (
        "self_test",
        "env_step",
        "particle_filter",
        "allocation",
        "rrt_planner",
        "warm-up:",
    ):
        assert part in proc.stdout
    from acp_env._kernels import env

    with use_backend("numba"):
        backend.warmup()
    # pf_step runs only where numpy's log/exp are the C library's (not on AVX-512 CPUs)
    unused = () if env.libm_is_numpys() else ("pf_step",)
    assert_every_kernel_compiled(env, ("erfc_many", "systematic_resample", *unused))


def assert_every_kernel_compiled(module: Any, exempt: tuple[str, ...] = ()) -> None:
    """Every public kernel of ``module`` has a compiled version (after a warm-up)."""
    kernels = [getattr(module, n) for n in dir(module) if hasattr(getattr(module, n), "stats")]
    public = [k for k in kernels if k.py_func.__name__[0] != "_"]
    assert public
    missing = [
        k.py_func.__name__ for k in public if not k.signatures and k.py_func.__name__ not in exempt
    ]
    assert missing == [], f"warm-up does not compile {missing}"


def test_acp_bench_rejects_unknown_backends() -> None:
    proc = _acp("bench", "--quick", "--backends", "numpy,cuda")
    assert proc.returncode == 2
    assert "expected a comma-separated list of numpy, numba" in proc.stderr


def test_env_results_do_not_depend_on_the_backend_chosen_at_creation() -> None:
    """An env made under one backend and stepped under the other gives the same episode."""
    runs = []
    for first, then in (("numpy", "numba"), ("numba", "numpy")):
        with use_backend(first):
            env = acp_env.parallel_env("two_rooms")
            env.reset(seed=3)
        with use_backend(then if numba_available() else "numpy"):
            for _ in range(20):
                obs, *_ = env.step({a: [0.7, 0.1] for a in env.agents})
        runs.append((env.belief.positions.copy(), obs["robot_0"]["belief"].copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


@needs_numba
def test_warm_up_tasks_are_the_env_and_every_registered_part() -> None:
    """The parallel warm-up's tasks: the env's whole warm-up, then each part of a registered
    warm-up module with ``PARTS``, each with its module's cost hint."""
    from acp_env._kernels import warm
    from baselines._kernels import warm as planner_warm

    tasks = backend._warm_tasks()
    assert tasks[0] == (sum(warm.COSTS.values()), (backend.ENV_TASK, None))
    by_task = {task: cost for cost, task in tasks}
    for part in planner_warm.PARTS:
        assert by_task[("baselines", part)] == planner_warm.COSTS[part]
    assert len(tasks) == 1 + len(planner_warm.PARTS)


@needs_numba
@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_warm_up_rejects_a_bad_number_of_workers(workers: Any) -> None:
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        backend.warmup(workers=workers)


@needs_numba
def test_a_failing_warm_up_worker_names_its_task() -> None:
    with pytest.raises(RuntimeError, match=r"'baselines: no_such_part' failed in its worker"):
        backend._run_worker(("baselines", "no_such_part"))


@needs_numba
def test_parallel_warm_up_compiles_in_workers_then_loads_here() -> None:
    """``workers=2``: every task runs in a fresh interpreter (which sees this process's
    sys.path), then this process runs every part itself; the reported parts are the same."""
    code = (
        "import json, acp_env.backend as b\n"
        "r = b.warmup(workers=2)\n"
        "print(json.dumps({k: r[k] for k in ('workers', 'compiled', 'parts')}))\n"
    )
    proc = _python(code, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    import json

    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["workers"] == 2
    parts = {"self_test", "env_step", "particle_filter", "allocation", "rrt_planner"}
    assert set(result["compiled"]) == parts
    assert set(result["parts"]) == parts


@needs_numba
def test_a_cold_cache_is_detected_from_the_self_test(tmp_path: Path) -> None:
    """The default number of workers is 1 unless this process compiled the self-test kernel
    (a cold cache); a second process on the same cache loads it (warm)."""
    code = "import acp_env.backend as b\nassert b.numba_available()\nprint(b._cache_was_cold())\n"
    first = _python(code, NUMBA_CACHE_DIR=str(tmp_path))
    second = _python(code, NUMBA_CACHE_DIR=str(tmp_path))
    assert (first.returncode, second.returncode) == (0, 0), first.stderr + second.stderr
    assert (first.stdout.split()[-1], second.stdout.split()[-1]) == ("True", "False")


@needs_numba
def test_warm_up_compiles_every_version_a_planner_episode_uses() -> None:
    """After the warm-up, steps of a PF-DWAA episode on two_rooms compile nothing new: the
    warm-up passes every kernel the argument types the env and the planners pass."""
    from acp_env._kernels import env as env_kernels
    from acp_env.rollout import run_episode
    from baselines._kernels import allocation, rrt
    from baselines.policies import make_pf_dwaa

    def versions() -> dict[str, list[Any]]:
        out = {}
        for module in (env_kernels, allocation, rrt):
            for name in dir(module):
                k = getattr(module, name)
                if hasattr(k, "stats"):
                    out[f"{module.__name__}.{name}"] = list(k.signatures)
        return out

    with use_backend("numba"):
        backend.warmup(workers=1)
        before = versions()
        env = acp_env.parallel_env("two_rooms", overrides={"episode.max_time": 20.0})
        run_episode(env, make_pf_dwaa(env, horizon=10), seed=5)
        after = versions()
    assert env.steps > 10  # planned and stepped (the episode ran, then ended)
    assert after == before


@needs_numba
def test_acp_warmup_refuses_fewer_than_one_worker() -> None:
    proc = _acp("warmup", "--workers", "0")
    assert proc.returncode == 2
    assert "--workers must be >= 1, got 0" in proc.stderr


def test_parallel_compile_starts_the_costliest_task_first(monkeypatch: pytest.MonkeyPatch) -> None:
    started: list[tuple[str, str | None]] = []

    def fake_worker(task: tuple[str, str | None]) -> dict[str, float]:
        started.append(task)
        return {str(task[1]): 1.0}

    monkeypatch.setattr(backend, "_run_worker", fake_worker)
    tasks = [(6.0, ("pkg", "small")), (20.0, ("pkg", "big")), (11.0, ("acp_env", None))]
    seconds = backend._compile_in_parallel(tasks, workers=1)  # one at a time: the start order
    assert started == [("pkg", "big"), ("acp_env", None), ("pkg", "small")]
    assert seconds == {"big": 1.0, "None": 1.0, "small": 1.0}


def test_a_registered_warm_up_that_cannot_be_imported_is_named(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from importlib.metadata import EntryPoint

    broken = EntryPoint("broken", "no_such_package.warm:run", backend.WARMUP_GROUP)
    monkeypatch.setattr(backend, "_warmup_entry_points", lambda: {"broken": broken})
    with pytest.raises(RuntimeError, match=r"'broken' \(no_such_package.warm:run.*could not be"):
        backend._warm_tasks()
