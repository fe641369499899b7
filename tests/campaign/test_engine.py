"""The campaign end to end: rows equal single runs, resume after kill -9, bad points before any run."""
from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from campaign_helpers import REPO, uavcosim

from uavcosim.campaign.engine import run_campaign
from uavcosim.campaign.table import flatten
from uavcosim.cmd_build import ensure_built  # the component-build hook the command passes (tests may use it)
from uavcosim.errors import InputError

PAPER = REPO / "scenarios" / "paper"


def _metrics_of(out_dir: Path) -> dict:
    return flatten(json.loads((out_dir / "metrics.json").read_text())["metrics"])


def test_row_metrics_equal_uavcosim_run_at_the_same_point(write_campaign, tmp_path):
    # one comp.var point (as --set takes it) and one fault point (as an edited scenario file has it)
    camp = write_campaign(f"""
        name = "equal"
        scenarios = ["{PAPER / 'nas_fault10.toml'}"]
        stop_time = 30.0
        [grid]
        "attitude.alpha" = [250.0]
        "faults.effectiveness_p.events[0].t" = [2.0, 5.0]
        [random]
        samples = 1
        seed = 3
        "plant.m" = {{ uniform = [0.055, 0.07] }}
        """)
    res = run_campaign(camp, tmp_path / "camp", workers=1, show_progress=False, builder=ensure_built)
    table = {r["run_id"]: r for r in pq.read_table(res.tables[0]).to_pylist()}
    assert [r["status"] for r in table.values()] == ["complete", "complete"]
    row = table["00000"]  # t = 2.0 is the scenario's own value: only --set differs
    m = row["plant.m"]
    proc = uavcosim("run", PAPER / "nas_fault10.toml", "--out", tmp_path / "run0", "--quiet", "--no-plots",
                    "--set", "attitude.alpha=250.0", "--set", f"plant.m={m!r}", "--stop-time", "30")
    assert proc.returncode == 0, proc.stderr
    expected = _metrics_of(tmp_path / "run0")
    assert len(expected) > 50 and expected["rate_fitness.p"] is not None
    assert {k: row[k] for k in expected} == expected  # exact: the same floats

    edited = tmp_path / "p_at_5s.toml"
    text = (PAPER / "nas_fault10.toml").read_text().replace("events = [{ t = 2.0, k = 0.1 }]", "events = [{ t = 5.0, k = 0.1 }]", 1)
    edited.write_text(text.replace('extends = "base.toml"', f'extends = "{PAPER / "base.toml"}"'))
    proc = uavcosim("run", edited, "--out", tmp_path / "run1", "--quiet", "--no-plots",
                    "--set", "attitude.alpha=250.0", "--set", f"plant.m={m!r}", "--stop-time", "30")
    assert proc.returncode == 0, proc.stderr
    expected = _metrics_of(tmp_path / "run1")
    assert {k: table["00001"][k] for k in expected} == expected
    assert expected != _metrics_of(tmp_path / "run0")  # the fault override did change the run


def test_bad_key_is_named_with_a_suggestion_before_any_run(write_campaign, tmp_path):
    camp = write_campaign(f"""
        scenarios = ["{PAPER / 'cas_fault10.toml'}"]
        [grid]
        "faults.effectivness_p.events[0].k" = [0.5]
        "simulation.stop_tme" = [5.0]
        """)
    with pytest.raises(InputError) as err:
        run_campaign(camp, tmp_path / "out", workers=1, show_progress=False, builder=ensure_built)
    msg = str(err.value)
    assert "nothing was run" in msg and "effectiveness_p" in msg
    assert not (tmp_path / "out").exists()


def test_sigkill_part_way_then_resume_runs_each_point_once(write_campaign, crashy_scenario, tmp_path):
    camp = write_campaign(f"""
        name = "slow"
        scenarios = ["{crashy_scenario}"]
        [grid]
        "crashy.sleep_s" = [0.02, 0.021, 0.022, 0.023, 0.024, 0.025, 0.026, 0.027, 0.028, 0.029]
        """)
    out = tmp_path / "out"
    proc = __import__("subprocess").Popen([sys.executable, "-m", "uavcosim.cli", "campaign", str(camp), "--out", str(out),
                                           "--workers", "1", "--quiet"], cwd=REPO)
    journal = out / "journal"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(journal.glob("*.json")) if journal.is_dir() else []) < 3:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_bytes() for p in journal.glob("*.json")}
    assert 3 <= len(before) < 10, "the campaign should have been killed part-way"

    res = run_campaign(camp, out, resume=True, workers=1, show_progress=False)
    assert res.ran == 10 - len(before)  # only the missing points ran
    rows = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["run_id"] for r in rows) == [f"{i:05d}" for i in range(10)]
    assert all(r["status"] == "complete" and r["final.crashy.y"] == 1.0 for r in rows)
    assert {p.name: p.read_bytes() for p in journal.glob("*.json") if p.name in before} == before
    csv_lines = (out / "runs.csv").read_text().splitlines()
    assert len(csv_lines) == 11


def _sandboxes_running_the_fmu(proc, library: str) -> int:
    """How many of the campaign's sandbox processes have the FMU's shared library (file name) loaded:
    a point in progress. psutil comes with Dask distributed."""
    import psutil

    running = 0
    for child in psutil.Process(proc.pid).children(recursive=True):
        try:
            running += any(Path(m.path).name == library for m in child.memory_maps())
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return running


def test_ctrl_c_ends_a_campaign_at_once_though_its_runs_are_long(write_campaign, crashy_scenario, tmp_path):
    """The embedded workers are threads of the campaign process: closing the cluster would wait for
    their running points (here 60 s each), so the points in progress are abandoned (no row:
    --resume runs them). The signal is sent once both points are running (their sandboxes have
    the FMU loaded), however long the start took on a loaded machine."""
    import subprocess

    import fmpy

    camp = write_campaign(f"""
        name = "long"
        scenarios = ["{crashy_scenario}"]
        [grid]
        "crashy.sleep_s" = [6.0, 6.1]
        """)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "uavcosim.cli", "campaign", str(camp), "--out", str(out), "--workers", "2",
                             "--quiet"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while _sandboxes_running_the_fmu(proc, f"crashy{fmpy.sharedLibraryExtension}") < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "the two points never ran at once"
        time.sleep(0.1)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    # at once: long before the points' 60 s (a campaign that waited for them would take that, and write their rows)
    assert proc.returncode == 130 and time.monotonic() - t0 < 30, err
    assert "--resume` runs the rest" in err and "Traceback" not in err, err
    assert not list((out / "journal").glob("*.json"))


def test_a_finished_folder_is_not_overwritten_without_resume(write_campaign, crashy_scenario, tmp_path):
    camp = write_campaign(f"""
        scenarios = ["{crashy_scenario}"]
        keep = "csv"
        [grid]
        "crashy.sleep_s" = [0.0]
        """)
    run_campaign(camp, tmp_path / "out", workers=1, show_progress=False)
    assert (tmp_path / "out" / "runs" / "00000" / "results.csv").is_file()  # keep = "csv"
    with pytest.raises(InputError, match="--resume"):
        run_campaign(camp, tmp_path / "out", workers=1, show_progress=False)


def test_a_dead_worker_is_a_crashed_row_and_other_errors_a_failed_row():
    from types import SimpleNamespace

    from distributed import KilledWorker

    from uavcosim.campaign.engine import _failure_reply

    # as the scheduler raises it when the worker running a task died (allowed-failures 0)
    killed = KilledWorker("uavcosim-x-00003", SimpleNamespace(address="tcp://127.0.0.1:1234"), 0)
    r = _failure_reply(killed)
    assert r["status"] == "crashed" and "tcp://127.0.0.1:1234" in r["message"]
    r = _failure_reply(RuntimeError("lost"))
    assert r == {"status": "failed", "message": "RuntimeError: lost"}


def test_the_start_up_line_names_dasks_dashboard(write_campaign, tmp_path):
    import io
    import re

    camp = write_campaign(f"""
        name = "dash"
        scenarios = ["{PAPER / 'nas_nominal.toml'}"]
        stop_time = 0.5
        [grid]
        "attitude.alpha" = [250.0]
        """)
    stream = io.StringIO()
    run_campaign(camp, tmp_path / "camp", workers=1, show_progress=True, make_plots=False, stream=stream,
                 builder=ensure_built, dashboard="127.0.0.1:0")
    assert re.search(r"^dash: 1 run on Dask; its dashboard \(tasks, workers' CPU and memory\): http://127\.0\.0\.1:\d+/status$",
                     stream.getvalue(), re.M), stream.getvalue()
