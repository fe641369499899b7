"""Run outcomes of issue 12: a component that ends the simulation, a discarded step, flat memory
(no rows kept in memory when results.csv is written, the metrics unchanged), and what `run` says
before it starts (validate's warnings, the expected size of results.csv)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from uavcosim.api import RunOptions, check_scenario, load_scenario, run_scenario
from uavcosim.cli import main
from uavcosim.engine import Execution
from uavcosim.run_outputs import needed_columns
from uavcosim.system import load_system

REPO = Path(__file__).resolve().parents[2]




def _misbehaver_scenario(tmp_path, fmu, mode: int) -> Path:
    p = tmp_path / "m.toml"
    p.write_text(f'[simulation]\nstop_time = 0.1\nstep = 0.005\n[components.m]\nfmu = "{fmu}"\n'
                 f"parameters = {{ mode = {mode}, at = 0.05 }}\n", encoding="utf-8")
    return p


def _times(out: Path) -> list[float]:
    with open(out / "results.csv", newline="") as f:
        return [float(r[0]) for r in list(csv.reader(f))[1:]]


def test_a_component_that_ends_the_simulation_ends_the_run_terminated(misbehaver, tmp_path):
    res = run_scenario(_misbehaver_scenario(tmp_path, misbehaver, 3), tmp_path / "out", RunOptions(plots=False))
    assert res.status == "terminated", res.message
    assert "component 'm'" in res.message and "t = 0.05 s" in res.message
    assert _times(tmp_path / "out") == [k * 0.005 for k in range(11)]  # every row up to t = 0.05 s, that one included
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["status"] == "terminated"
    assert not (tmp_path / "out" / "INCOMPLETE").exists()  # a normal end


def test_a_discard_without_terminated_fails_naming_the_last_successful_time(misbehaver, tmp_path):
    res = run_scenario(_misbehaver_scenario(tmp_path, misbehaver, 4), tmp_path / "out", RunOptions(plots=False))
    assert res.status == "failed"
    assert "fmi2LastSuccessfulTime = 0.0525 s" in res.message
    assert _times(tmp_path / "out") == [k * 0.005 for k in range(10)]
    assert (tmp_path / "out" / "INCOMPLETE").exists()


LONG = """
connections = ["s.y -> a.u"]
[simulation]
stop_time = 12.0
step = 0.01
[components.s]
fmu = "{Source}"
[components.a]
fmu = "{Copy}"
parameters = { gain = 0.5 }
[metrics]
fitness = [{ name = "fit", pairs = { y = ["a.y", "s.y"] }, window = [1.0, 9.0] }]
tracking = [{ name = "err", pairs = { y = ["a.y", "s.y"] }, windows = [[0.0, 2.0], [5.0, 12.0]] }]
final = ["a.y"]
"""


def test_a_run_with_results_csv_keeps_no_rows_in_memory_and_the_same_metrics(write_scenario, tmp_path):
    """Rows in memory (the old way) and columns read back from the store give bit-identical metrics;
    more than one flush (500 rows) so the store is appended to several times."""
    from uavcosim import metrics

    sc = load_scenario(write_scenario(LONG))
    res = run_scenario(sc, tmp_path / "out", RunOptions(plots=False))
    assert res.execution.rows_in_memory is None and res.execution.rows == 1201
    assert not list((tmp_path / "out").glob(".columns-*"))  # the store is removed after the run
    system = load_system(sc)
    kept = Execution(system, tmp_path / "kept", keep_rows=True, needed_columns=needed_columns(sc)).run()
    expected = metrics.compute(sc.metrics, kept.data[:, 0], lambda n: kept.column(system.column(n)))
    assert res.metrics["metrics"] == json.loads(json.dumps(expected))
    assert res.metrics["metrics"]["fit"]["samples"] == 801
    # the rows are still there for a library caller: read back from results.csv, exactly
    assert (res.execution.data == kept.data).all()


def test_a_run_without_results_csv_writes_none_and_has_the_same_metrics(write_scenario, tmp_path):
    """results_csv=False (campaign runs that keep no folder): no writer, no file, metrics.json and
    fault_events.csv as with the file; the size limit of results.csv does not apply."""
    sc = load_scenario(write_scenario(LONG))
    with_csv = run_scenario(sc, tmp_path / "csv", RunOptions(plots=False))
    without = run_scenario(sc, tmp_path / "none", RunOptions(plots=False, results_csv=False))
    assert sorted(p.name for p in (tmp_path / "none").iterdir()) == ["fault_events.csv", "metrics.json"]
    assert without.metrics["metrics"] == with_csv.metrics["metrics"] and without.metrics["steps"] == 1200
    assert without.execution.results_csv is None and without.status == "complete"
    big = load_scenario(write_scenario(LONG.replace("stop_time = 12.0", "stop_time = 2e5"), "big.toml"))
    assert not check_scenario(big, results_csv=False).errors and check_scenario(big).errors


def test_run_prints_validates_warnings_and_the_expected_size(write_scenario, tmp_path, capsys):
    p = write_scenario(LONG)  # shortened from the command line: its windows have no sample, a warning
    assert main(["run", str(p), "--stop-time", "0.5", "--out", str(tmp_path / "o"), "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "window [1, 9] s has no sample (after the stop time) in the run [0, 0.5] s" in err  # validate's warning, printed by run too
    medium = write_scenario(LONG.replace("stop_time = 12.0", "stop_time = 2e4"), "medium.toml")
    assert main(["validate", str(medium), "--no-build"]) == 0  # said, not refused
    assert "results.csv will be about 304 MB (2,000,001 rows x 8 columns)" in capsys.readouterr().out
    big = write_scenario(LONG.replace("stop_time = 12.0", "stop_time = 2e5"), "big.toml")
    assert main(["validate", str(big), "--no-build"]) == 2
    assert "3,040 MB (20,000,001 rows x 8 columns), more than the limit of 1 GB; pass --allow-large-output" in capsys.readouterr().out
    assert main(["validate", str(big), "--no-build", "--allow-large-output"]) == 0
    assert main(["run", str(big), "--out", str(tmp_path / "big")]) == 2
    assert "--allow-large-output" in capsys.readouterr().err
    assert not (tmp_path / "big").exists()  # refused before anything was written
