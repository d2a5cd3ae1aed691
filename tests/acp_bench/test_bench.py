"""``acp bench``: the record format, the dense reference filter, suite discovery, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

import acp_env
from acp_bench.harness import discover_suites, record, run_bench, run_suites, speedups
from acp_bench.suites import dense_pf_step, dense_update
from acp_env.backend import numba_available
from acp_env.belief import ParticleFilter
from acp_env.config import SensorConfig
from acp_env.maps import FloorPlan
from acp_env.sensors import RFIDSensor

EXPECTED_NAMES = {
    "machine",
    "env_steps_per_s",
    "mpe2_simple_spread_steps_per_s",
    "env_steps_per_s_over_mpe2",
    "pf_step_us",
    "pf_step_dense_reference_us",
    "pf_step_over_dense",
    "env_memory_bytes",
}


# every registered suite but the evaluation runner's and training's, which take most of a quick
# run's time (worker pools, Ray, PPO) and are tested in their packages: record arithmetic with
# fake timings and one real timed run (tests/acp_eval/test_eval_bench.py,
# tests/train/test_train_bench.py)
OWN_TESTS = ("evaluation", "train")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[dict], Path]:
    out = tmp_path_factory.mktemp("bench") / "b.json"
    suites = [name for name in discover_suites() if name not in OWN_TESTS]
    assert {"env", "particle_filter", "memory", "jit", "baselines"} <= set(suites)
    return run_bench(quick=True, out=out, suites=suites), out


@pytest.fixture(scope="module")
def floorplan() -> FloorPlan:
    return FloorPlan(acp_env.load_scenario("two_rooms").map)


def test_quick_run_writes_the_records_it_returns(quick_run: tuple[list[dict], Path]) -> None:
    records, out = quick_run
    data = json.loads(out.read_text())
    assert data == records
    assert isinstance(data, list)
    assert data[0]["name"] == "machine"
    for rec in data:
        assert set(rec) == {"name", "value", "unit", "params"}
        assert isinstance(rec["name"], str) and isinstance(rec["unit"], str)
        assert isinstance(rec["params"], dict)
        assert math.isfinite(rec["value"])
        if rec["name"] not in ("machine", "suite_error"):
            assert rec["value"] > 0, rec
    names = {rec["name"] for rec in data}
    assert names >= EXPECTED_NAMES
    assert [r for r in data if r["name"] == "suite_error"] == []


def test_the_machine_record_names_the_filter_path(quick_run: tuple[list[dict], Path]) -> None:
    """Figures of a CPU whose numpy log/exp are SIMD code (three kernels) and of one whose are
    the C library's (pf_step) differ: the machine record says which one measured them."""
    machine = quick_run[0][0]["params"]
    if numba_available():
        from acp_env._kernels.env import libm_is_numpys

        expected = "one kernel" if libm_is_numpys() else "three kernels"
    else:
        expected = "numba unavailable"
    assert machine["pf_step_path"] == expected
    assert machine["numba"] == version("numba")


def test_quick_run_has_every_expected_params(quick_run: tuple[list[dict], Path]) -> None:
    records, _ = quick_run
    keys = {(r["name"], json.dumps(r["params"], sort_keys=True)) for r in records}
    backends = ["numpy", "numba"] if numba_available() else ["numpy"]
    for backend in backends:
        for n in (1000, 2000):
            params = {"scenario": "two_rooms", "n_particles": n, "n_robots": 4}
            assert (
                "env_steps_per_s",
                json.dumps({**params, "backend": backend}, sort_keys=True),
            ) in keys
        for n in (1000, 2000, 5000):
            for name in ("pf_step_us", "pf_step_dense_reference_us"):
                for stat in ("median", "p95"):
                    params = {"n_particles": n, "n_robots": 4, "stat": stat, "backend": backend}
                    assert (name, json.dumps(params, sort_keys=True)) in keys
            params = {"n_particles": n, "n_robots": 4, "backend": backend}
            assert ("pf_step_over_dense", json.dumps(params, sort_keys=True)) in keys
        for network in ("perfect", "lossy"):  # decentralised beliefs beside the shared env
            params = {
                "scenario": "two_rooms",
                "n_particles": 1000,
                "n_robots": 4,
                "belief_mode": "decentralised",
                "network": network,
                "backend": backend,
            }
            for name in ("env_steps_per_s", "decentralised_step_cost_over_shared"):
                assert (name, json.dumps(params, sort_keys=True)) in keys
    if numba_available():  # side by side: a speed-up for every timed figure of both backends
        speedups = {
            (r["params"]["figure"], r["params"].get("n_particles"))
            for r in records
            if r["name"] == "backend_speedup"
        }
        assert {("env_steps_per_s", 1000), ("pf_step_us", 2000), ("allocate_us", 5000)} <= speedups
        jit = {
            (r["params"]["part"], r["params"]["cache"])
            for r in records
            if r["name"] == "jit_seconds"
        }
        assert jit == {("import", "warm"), ("warmup", "warm")}
    scenarios = {r["params"]["scenario"] for r in records if r["name"] == "env_memory_bytes"}
    assert scenarios == {"two_rooms", "hospital"}


@pytest.mark.parametrize(
    ("fn", "fp", "readings"),
    [
        (0.0, 0.0, [False, False, False, False]),  # two_rooms: the search case
        (0.05, 0.005, [False, True, False, True]),  # hospital's noisy reader
        (0.0, 0.0, [True, False, False, False]),  # a positive reading zeroes the far particles
    ],
)
def test_dense_update_equals_particle_filter_update(
    floorplan: FloorPlan, fn: float, fp: float, readings: list[bool]
) -> None:
    rng = np.random.default_rng(7)
    sensor = RFIDSensor(SensorConfig(fn=fn, fp=fp), floorplan)
    pf = ParticleFilter(floorplan, 3000, 0.15, rng)
    pf.set_particles(pf.positions, weights=rng.random(3000) + 0.1)  # an uneven prior
    robot_xy = np.array([[-12.0, -2.0], [-3.0, 1.5], [4.0, -0.5], [15.0, 2.0]])
    robot_xy[0] = pf.positions[0]  # a particle right under a reader
    prior, positions = pf.log_weights.copy(), pf.positions.copy()
    z = np.array(readings)
    pf.update(robot_xy, z, sensor)
    dense = dense_update(prior, positions, robot_xy, z, sensor)
    assert pf.last_collapse is None
    np.testing.assert_allclose(np.exp(dense), pf.weights, rtol=0, atol=1e-12)
    finite = np.isfinite(pf.log_weights)
    np.testing.assert_array_equal(np.isfinite(dense), finite)
    np.testing.assert_allclose(dense[finite], pf.log_weights[finite], rtol=0, atol=1e-12)


def test_dense_step_equals_particle_filter_step(floorplan: FloorPlan) -> None:
    """Seeded alike, the dense reference and the filter run the same iterations."""
    sensor = RFIDSensor(SensorConfig(), floorplan)
    pf = ParticleFilter(floorplan, 2000, 0.15, np.random.default_rng(3))
    positions, log_w = pf.positions.copy(), pf.log_weights.copy()
    rng_pf, rng_dense = np.random.default_rng(11), np.random.default_rng(11)
    z = np.zeros(4, dtype=bool)
    for k in range(20):
        robot_xy = np.array(
            [[-15.0 + 0.4 * k, -1.5], [-5.0, 1.5], [5.0 - 0.4 * k, -1.5], [15.0, 1.5]]
        )
        pf.step(robot_xy, z, sensor, rng_pf)
        positions, log_w = dense_pf_step(
            positions, log_w, robot_xy, z, floorplan, sensor, pf.sigma, rng_dense
        )
        np.testing.assert_allclose(positions, pf.positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(log_w, pf.log_weights, rtol=0, atol=1e-12)


def test_dense_update_refuses_occlusion(floorplan: FloorPlan) -> None:
    sensor = RFIDSensor(SensorConfig(occlusion=True), floorplan)
    with pytest.raises(ValueError, match="occlusion"):
        dense_update(np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1, bool), sensor)


def test_failing_suites_become_error_records(capsys: pytest.CaptureFixture[str]) -> None:
    def boom(quick: bool) -> list[dict]:
        raise RuntimeError("kaput")

    def good(quick: bool) -> list[dict]:
        return [record("allocate_us", 12.5, "us", n_particles=1000, quick=quick)]

    def malformed(quick: bool) -> list[dict]:
        return [record("ok", 1.0, "us"), {"name": "x", "value": 1.0}]

    def numpy_params(quick: bool) -> list[dict]:
        return [record("replan_ms", np.float64(2.5), "ms", horizon=np.int64(20), k=(1, 2))]

    suites = {"boom": boom, "good": good, "malformed": malformed, "numpy": numpy_params}
    out = run_suites(suites, quick=True)
    printed = capsys.readouterr().out.splitlines()
    # each suite is announced before it runs, then its outcome
    assert printed[0] == "  suite boom ..." and printed[1].startswith("  suite boom: ERROR")
    assert printed[2] == "  suite good ..." and printed[3].startswith("  suite good: 1 records")
    assert [r["name"] for r in out] == ["suite_error", "allocate_us", "suite_error", "replan_ms"]
    assert out[0]["params"] == {"suite": "boom", "error": "RuntimeError: kaput"}
    assert out[1]["params"] == {"n_particles": 1000, "quick": True}
    assert out[2]["params"]["suite"] == "malformed"
    assert "keys" in out[2]["params"]["error"]
    assert out[3] == {
        "name": "replan_ms",
        "value": 2.5,
        "unit": "ms",
        "params": {"horizon": 20, "k": [1, 2]},
    }
    assert type(out[3]["params"]["horizon"]) is int


def test_ctrl_c_inside_a_compiled_kernel_stops_the_bench_instead_of_an_error_record() -> None:
    ran: list[str] = []

    def interrupted(quick: bool) -> list[dict]:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:  # numba's dispatcher wraps it so
            raise SystemError("CPUDispatcher returned a result with an exception set") from exc

    def later(quick: bool) -> list[dict]:
        ran.append("later")
        return []

    with pytest.raises(KeyboardInterrupt):
        run_suites({"interrupted": interrupted, "later": later}, quick=True)
    assert ran == []


def test_speedups_pair_the_backends() -> None:
    records = [
        record("pf_step_us", 300.0, "us", n_particles=1000, backend="numpy"),
        record("pf_step_us", 100.0, "us", n_particles=1000, backend="numba"),
        record("env_steps_per_s", 1000.0, "1/s", n_particles=1000, backend="numpy"),
        record("env_steps_per_s", 4000.0, "1/s", n_particles=1000, backend="numba"),
        record("pf_step_us", 50.0, "us", n_particles=2000, backend="numba"),  # no partner
        record("pf_step_over_dense", 0.2, "ratio", n_particles=1000, backend="numba"),
    ]
    out = {(r["params"]["figure"], r["value"]) for r in speedups(records)}
    assert out == {("pf_step_us", 3.0), ("env_steps_per_s", 4.0)}
    assert all(r["unit"] == "ratio" and "backend" not in r["params"] for r in speedups(records))


def test_discovered_suites_are_callables() -> None:
    """Every package's suites, the env's own included, come in through the one entry point."""
    suites = discover_suites()
    assert list(suites) == sorted(suites)
    assert {"env", "particle_filter", "memory", "jit", "evaluation", "baselines", "train"} <= set(
        suites
    )
    assert all(callable(s) for s in suites.values())


def test_cli_bench_quick(tmp_path: Path) -> None:
    out = tmp_path / "cli.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "acp_env.cli",
            "bench",
            "--quick",
            "--backends=numpy",
            # the suites of EXPECTED_NAMES; the others run in the quick_run fixture already
            "--suites=env,memory,particle_filter",
            f"--out={out}",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert {r["name"] for r in data} >= EXPECTED_NAMES
    assert "env_steps_per_s" in proc.stdout


def test_suites_are_selected_by_name_and_unknown_names_are_refused() -> None:
    from acp_bench.harness import discover_suites, select_suites

    available = discover_suites()
    assert list(select_suites(available, ["jit", "env"])) == ["env", "jit"]
    assert select_suites(available, None) == available
    with pytest.raises(ValueError, match=r"unknown benchmark suite.*nope.*available: .*env"):
        select_suites(available, ["env", "nope"])


def test_cli_bench_runs_only_the_suites_asked_for(tmp_path: Path) -> None:
    out = tmp_path / "one.json"
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "acp_env.cli", "bench", "--quick", "--backends=numpy"),
            *("--suites=baselines", f"--out={out}"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    names = {r["name"] for r in json.loads(out.read_text())}
    assert {"allocate_us", "replan_ms", "episode_realtime_factor"} <= names
    assert "env_steps_per_s" not in names
    bad = subprocess.run(
        [sys.executable, "-m", "acp_env.cli", "bench", "--quick", "--suites=env,nope"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert bad.returncode == 2
    assert "unknown benchmark suite(s) nope" in bad.stderr
