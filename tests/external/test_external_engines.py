"""Our FMUs and system in external SSP engines: libcosim (libcosimpy) and Ecos (ecospy).

The NAS loop with the Jacobi-safe gains (scenarios/external/*_jacobi.toml) is exported with
``uavcosim export-ssp`` and run for 10 s in our orchestrator (``coupling = jacobi``: the engines
step Jacobi-style), in libcosim and in Ecos. To exercise all three axes within 10 s the x and y
moves are moved forward to 2 s and 5 s (``--set``). The plant trajectories must agree:

* libcosim within 1e-12 (absolute; states are O(1) m, O(0.1) rad and rad/s). Measured: <= 8.2e-15.
  It keeps time as integer nanoseconds, so t_k differs from ours (t0 + k h) by rounding only.
* Ecos within 1e-11. Measured: <= 1.0e-13. Ecos accumulates t += h in floating point (1.6e-13 s
  behind/ahead after 2000 steps); the trajectory and the plant's h(t) see slightly different t.

The flight (scenarios/external/flight_nas_nominal_jacobi.toml, eight FMUs) is compared for 30 s,
and every flight scenario's export up to where our Jacobi run of it ends: plant x, y, z at every
second within 1e-6 m (issue 24; measured <= 3e-13). OMSimulator is compared by the documented check
``check_omsimulator.py`` (its build is too long for CI).

Every run is a subprocess: our FMUs replace sys.modules entries of the process that loads them,
libcosim may abort the process on an FMU initialisation error. The engine tests are skipped
(with the reason) when libcosimpy/ecospy are not installed or cannot be imported (``pip install
.[external]``; Ecos needs libtbb.so.12); CI installs them. The gain-set test needs no external engine.
"""
from __future__ import annotations

import csv
import functools
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from engines import PLANT_STATE, TORQUES, run_in_ecos, run_in_libcosim

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
STOP = 10.0
STEP = 0.005
MOVES = ["trajectory.x_move_start=2.0", "trajectory.y_move_start=5.0"]
CASES = {"nominal": "nas_nominal_jacobi.toml", "fault10": "nas_fault10_jacobi.toml"}
TOLERANCE = {"libcosim": 1e-12, "ecos": 1e-11}
RUNNERS = {"libcosim": run_in_libcosim, "ecos": run_in_ecos}
MODULES = {"libcosim": "libcosimpy", "ecos": "ecospy"}


@functools.lru_cache(maxsize=None)
def _import_problem(module: str) -> str | None:
    """Why ``module`` cannot be imported, or None. Tried in a subprocess: importing loads the
    engine's native library, which we keep out of pytest's process (like pytest.importorskip, but
    isolated, and it also catches a missing libtbb.so.12, an OSError)."""
    if importlib.util.find_spec(module) is None:
        return f"{module} is not installed (pip install .[external])"
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        return f"{module} is installed but cannot be imported: {last}"
    return None


def need(engine: str) -> None:
    problem = _import_problem(MODULES[engine])
    if problem:
        pytest.skip(f"{problem}; the {engine} comparison cannot run")


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    from uavcosim_fmus.build import BuildError, build_all

    out = Path(os.environ.get("UAVCOSIM_TEST_FMU_DIR", REPO / "build" / "fmus"))
    try:
        build_all(out)  # builds in a subprocess; cached
    except BuildError as exc:
        pytest.fail(f"building the component FMUs failed:\n{exc}", pytrace=False)
    return out


def run_ours(source: Path, out: Path, fmu_dir: Path, *extra: str) -> tuple[int, dict[str, np.ndarray]]:
    """``uavcosim run`` in a fresh interpreter; (exit code, results.csv columns)."""
    proc = subprocess.run(
        [sys.executable, "-m", "uavcosim.cli", "run", str(source), "--out", str(out), "--fmu-dir", str(fmu_dir),
         "--quiet", "--no-plots", *extra], capture_output=True, text=True, timeout=600)
    data: dict[str, np.ndarray] = {}
    results = out / "results.csv"
    if results.is_file():
        with results.open() as f:
            rows = list(csv.reader(f))
        cols = np.array([[float(x) for x in r] for r in rows[1:]]) if len(rows) > 1 else np.zeros((0, len(rows[0])))
        data = {name: cols[:, i] for i, name in enumerate(rows[0])}
    if proc.returncode not in (0, 1, 3):
        pytest.fail(f"uavcosim run {source} crashed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return proc.returncode, data


class Case:
    def __init__(self, name: str, tmp: Path, fmu_dir: Path):
        from uavcosim.api import export_ssp

        self.name = name
        self.ssp = tmp / f"{name}.ssp"
        export_ssp(SCENARIOS / "external" / CASES[name], self.ssp, fmu_dir=fmu_dir, overrides=MOVES, stop_time=STOP)
        code, self.ours = run_ours(self.ssp, tmp / f"ours_{name}", fmu_dir, "--coupling", "jacobi")
        assert code == 0, f"our run of {self.ssp} did not complete"
        self._engines: dict[str, dict] = {}

    def engine(self, engine: str) -> dict:
        if engine not in self._engines:
            self._engines[engine] = RUNNERS[engine](self.ssp, STOP, STEP)
        return self._engines[engine]


@pytest.fixture(scope="module")
def cases(tmp_path_factory, fmu_dir):
    made: dict[str, Case] = {}

    def get(name: str) -> Case:
        if name not in made:
            made[name] = Case(name, tmp_path_factory.mktemp(f"ext_{name}"), fmu_dir)
        return made[name]

    return get


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("case", list(CASES))
def test_plant_trajectory_agrees_with_ours(cases, case, engine):
    need(engine)
    c = cases(case)
    theirs = c.engine(engine)
    n = int(round(STOP / STEP))
    assert len(theirs["time"]) == n
    # their row j is read after step j+1 (t_{j+1}); our row k holds the plant state at t_k
    diffs = {v: float(np.max(np.abs(np.asarray(theirs[v]) - c.ours[v][1:]))) for v in PLANT_STATE}
    worst = max(diffs, key=diffs.get)
    assert diffs[worst] <= TOLERANCE[engine], f"{engine} vs ours ({case}): max |diff| per state {diffs}"
    # the run did go somewhere: all three 1 m moves were flown
    for axis in "xyz":
        assert abs(c.ours[f"plant.{axis}"][-1] - 1.0) < 0.05
    # torques: their row j = computed in step j = our row j
    for v in TORQUES:
        d = float(np.max(np.abs(np.asarray(theirs[v]) - c.ours[v][:-1])))
        assert d <= 100 * TOLERANCE[engine], f"{engine} vs ours ({case}): {v} max |diff| {d:g}"


def test_time_grids(cases):
    need("libcosim")
    need("ecos")
    c = cases("nominal")
    grid = STEP * np.arange(1, int(round(STOP / STEP)) + 1)
    lc = np.asarray(c.engine("libcosim")["time"])
    ec = np.asarray(c.engine("ecos")["time"])
    assert np.max(np.abs(lc - grid)) <= 4e-15  # integer ns / 1e9 vs k*h: rounding only
    drift = float(np.max(np.abs(ec - grid)))
    assert drift <= 1e-12, f"Ecos' accumulated time drifted {drift:g} s in {STOP:g} s"  # measured 1.6e-13


def test_fault_block_is_one_more_jacobi_stage(cases):
    """In the exported SSP under Jacobi the FaultBlock reads the torque of the previous step:
    y_k = k(t_k) tau_{k-1}, with k = 0.1 from the first t_k >= 2 s; so the plant gets tau_{k-2}."""
    c = cases("fault10")
    t = c.ours["time"]
    for axis in "pqr":
        tau, y = c.ours[f"attitude.tau_{axis}"], c.ours[f"fault_effectiveness_{axis}.y"]
        # rows 1 .. N-1 (the last row, at t_stop, repeats the feedthrough outputs of step N-1)
        gain = np.where(t[1:-1] >= 2.0 - 1e-9 * STEP, 0.1, 1.0)
        assert np.array_equal(y[1:-1], gain * tau[:-2])
        assert np.any(gain == 0.1) and np.any(gain == 1.0)


def test_gain_sets_under_jacobi(fmu_dir, tmp_path):
    """Jacobi's extra step of delay per feedthrough stage at 5 ms: the Gauss-Seidel gains (gs_5ms,
    alpha = 300) make the loop diverge, the jacobi_5ms gains (alpha = 1000 -> alpha_d = 198.7) fly."""
    code, gs = run_ours(SCENARIOS / "paper" / "nas_nominal.toml", tmp_path / "gs", fmu_dir,
                        "--coupling", "jacobi", "--stop-time", "5")
    assert code in (1, 3), "the gs_5ms gains under Jacobi coupling were expected to diverge"
    assert gs["time"][-1] < 2.0  # measured: the plant's phi becomes inf at t = 1.395 s
    code, jac = run_ours(SCENARIOS / "external" / "nas_nominal_jacobi.toml", tmp_path / "jac", fmu_dir,
                         "--stop-time", "5")
    assert code == 0
    assert abs(jac["plant.z"][-1] - 1.0) < 0.02
    assert np.max(np.abs(jac["plant.phi"])) < 0.05 and np.max(np.abs(jac["plant.theta"])) < 0.05


def test_export_keeps_the_system(cases, fmu_dir, tmp_path):
    """Without faults, the exported SSP and the scenario file are the same system: bit-identical runs."""
    c = cases("nominal")
    sets = [a for m in MOVES for a in ("--set", m)]
    code, direct = run_ours(SCENARIOS / "external" / CASES["nominal"], tmp_path / "direct", fmu_dir,
                            "--stop-time", str(STOP), *sets)
    assert code == 0
    for v in PLANT_STATE + TORQUES:
        assert np.array_equal(direct[v], c.ours[v]), v


def test_fault_blocks_reproduce_orchestrator_faults_under_gauss_seidel(fmu_dir, tmp_path):
    """Under Gauss-Seidel a spliced FaultBlock steps between attitude and plant, exactly where the
    orchestrator applies its own fault: the paper's multi-fault run (events at 2, 5, 8 s) and its
    SSP export give bit-identical results."""
    from uavcosim.api import export_ssp

    source = SCENARIOS / "paper" / "nas_multifault.toml"
    ssp = tmp_path / "multifault.ssp"
    export_ssp(source, ssp, fmu_dir=fmu_dir, stop_time=STOP)
    code_a, direct = run_ours(source, tmp_path / "direct", fmu_dir, "--stop-time", str(STOP))
    code_b, spliced = run_ours(ssp, tmp_path / "spliced", fmu_dir)
    assert code_a == code_b == 0
    for v in PLANT_STATE + TORQUES:
        assert np.array_equal(direct[v], spliced[v]), v
    for a in "pqr":  # the faulted torque as the plant got it
        assert np.array_equal(direct[f"plant.tau_{a}"], spliced[f"fault_effectiveness_{a}.y"])


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_the_flight_timing_system_is_stepped_to_its_end_by_ours_and_the_engine(tmp_path, fmu_dir, engine):
    """benchmarks/bench_external.py --scenario scenarios/external/flight_nas_nominal_jacobi.toml
    compares loop times: only meaningful if every engine steps all 6000 macro steps of the eight
    flight FMUs (on the flight's steps instead of its 4 s moves, the Jacobi loop crashes at 22.3 s)."""
    need(engine)
    from uavcosim.api import export_ssp

    ssp = tmp_path / "flight.ssp"
    rep = export_ssp(SCENARIOS / "external" / "flight_nas_nominal_jacobi.toml", ssp, fmu_dir=fmu_dir, stop_time=30.0)
    assert len(rep.components) == 8
    code, ours = run_ours(ssp, tmp_path / "ours", fmu_dir, "--coupling", "jacobi")
    assert code == 0 and len(ours["time"]) == 6001 and ours["time"][-1] == 30.0
    assert all(abs(ours[f"plant.{axis}"][-1] - 1.0) < 0.05 for axis in "xyz")  # it flew its three moves
    theirs = RUNNERS[engine](ssp, 30.0, STEP, [])
    assert theirs["steps"] == 6000 and abs(theirs["final_time"] - 30.0) < 1e-9, theirs


FLIGHT = SCENARIOS / "external" / "flight_nas_nominal_jacobi.toml"
#: every flight scenario (base.toml is their common part, report*.toml the reports' manifests)
FLIGHT_SCENARIOS = sorted(p.name for p in (SCENARIOS / "flight").glob("*.toml")
                          if p.stem != "base" and not p.stem.startswith("report"))
POSITION = ["plant.x", "plant.y", "plant.z"]
FLIGHT_TOLERANCE = 1e-6  # m, at every whole second (issue 24); measured <= 3e-13


def _per_second(theirs: dict, ours: dict[str, np.ndarray], seconds: int) -> dict[str, float]:
    """max |their - our| plant position at t = 1, 2, ..., seconds s (their row j is at t_{j+1})."""
    per = int(round(1.0 / STEP))
    rows = [k * per for k in range(1, seconds + 1)]
    assert all(abs(ours["time"][k] - k * STEP) < 1e-9 for k in rows)
    return {v: float(np.max(np.abs(np.asarray(theirs[v])[[k - 1 for k in rows]] - ours[v][rows]))) for v in POSITION}


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_the_flight_runs_to_our_jacobi_trajectory(tmp_path, fmu_dir, engine):
    """The eight-FMU flight exported and run 30 s in the engine: the plant's x, y, z at every second
    within 1e-6 m of our Jacobi run of the same package. Before the FMUs answered output reads in
    Initialization Mode the engines started the plant in free fall (5.8 cm off at 3 s)."""
    need(engine)
    from uavcosim.api import export_ssp

    ssp = tmp_path / "flight.ssp"
    export_ssp(FLIGHT, ssp, fmu_dir=fmu_dir, stop_time=30.0)
    code, ours = run_ours(ssp, tmp_path / "ours", fmu_dir, "--coupling", "jacobi")
    assert code == 0 and ours["time"][-1] == 30.0
    theirs = RUNNERS[engine](ssp, 30.0, STEP, POSITION)
    diffs = _per_second(theirs, ours, 30)
    assert max(diffs.values()) <= FLIGHT_TOLERANCE, f"{engine} vs ours, flight: max |diff| at whole seconds {diffs}"
    assert all(abs(ours[v][-1] - 1.0) < 0.05 for v in POSITION)  # it flew its three moves


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("scenario", FLIGHT_SCENARIOS)
def test_each_flight_scenario_runs_to_our_jacobi_trajectory(tmp_path, fmu_dir, engine, scenario):
    """Each flight scenario's export, in the engine as in our Jacobi run of it, up to the last whole
    second before ours ended: on the flight's steps (and the Gauss-Seidel gains) the Jacobi loop
    overshoots and the crash monitor ends our run between 2.47 s (the 5 ms gain set's flights, at
    the gazebo's ceiling) and 22.5 s (export-ssp warns that the engines do not all stop there), so
    at least two whole seconds are compared. In Ecos only up to the flight's x step at 10 s: its
    accumulated time (10.000000000000163 after 2000 steps) moves the reference one step early,
    which export-ssp says (the 4 s moves of flight_nas_nominal_jacobi.toml have no such step)."""
    need(engine)
    from uavcosim.api import export_ssp

    ssp = tmp_path / "f.ssp"
    rep = export_ssp(SCENARIOS / "flight" / scenario, ssp, fmu_dir=fmu_dir)
    code, ours = run_ours(ssp, tmp_path / "ours", fmu_dir, "--coupling", "jacobi")
    assert code == 0
    seconds = int(np.floor(ours["time"][-1] - 1e-9))
    if engine == "ecos" and rep.ecos_mistimed:
        assert any("Ecos and OMSimulator accumulate time" in n for n in rep.notes)
        seconds = min(seconds, int(np.floor(rep.ecos_mistimed[0])))
    assert seconds >= 2, f"our Jacobi run of {scenario} ended at {ours['time'][-1]} s"
    theirs = RUNNERS[engine](ssp, float(seconds), STEP, POSITION)
    diffs = _per_second(theirs, ours, seconds)
    assert max(diffs.values()) <= FLIGHT_TOLERANCE, f"{engine} vs ours, {scenario}: max |diff| at whole seconds {diffs}"
