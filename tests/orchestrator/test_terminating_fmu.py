"""A component that ends the simulation after reaching a time beyond the step's start: the
Modelica Reference-FMUs' Stair (built from its upstream sources, thirdparty/reference_fmus) ends
on its step from 8.99 s with fmi2Discard, fmi2Terminated and fmi2LastSuccessfulTime = 9 s. The
run keeps the row at 9 s with the counter read there (10), the same rows as fmpy; the other
components' columns in that row are those of the row at 8.99 s (they have not reached 9 s)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from uavcosim.api import RunOptions, load_scenario, run_scenario
from uavcosim.engine import Execution
from uavcosim.system import load_system

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def stair(tmp_path_factory) -> Path:
    """Stair.fmu built from thirdparty/reference_fmus (a missing C compiler fails, never skips)."""
    spec = importlib.util.spec_from_file_location("reference_fmus_build", REPO / "thirdparty/reference_fmus/build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build_stair(tmp_path_factory.mktemp("stair"))


def _scenario(write_scenario, stair: Path, extra: str = "", isolation: str = "none") -> Path:
    # Stair declares no output dependencies (FMI default: feedthrough); its counter is a state:
    # feedthrough = false makes row k hold the counter at t_k, as fmpy samples it
    return write_scenario(f"""
    [simulation]
    stop_time = 10.0
    step = 0.01
    [components.stair]
    fmu = "{stair}"
    feedthrough = false
    isolation = "{isolation}"
    {extra}
    """)


def test_stair_keeps_the_row_where_it_ended_the_same_rows_as_fmpy(write_scenario, stair, tmp_path):
    ref = simulate_fmu(str(stair), stop_time=10.0, output_interval=0.01, logger=lambda *a: None)
    assert ref["time"][-1] == 9.0 and ref["counter"][-1] == 10  # what fmpy keeps
    res = run_scenario(_scenario(write_scenario, stair), tmp_path / "out", RunOptions(plots=False))
    assert res.status == "terminated", res.message
    assert "ended the simulation at t = 9 s" in res.message and "fmi2LastSuccessfulTime = 9 s" in res.message
    data = res.execution.data
    assert np.array_equal(data[:, 0], ref["time"]) and np.array_equal(data[:, 1], ref["counter"])
    assert res.metrics["simulated_time_s"] == 9.0 and res.t_end == 9.0


def test_the_other_components_keep_their_values_of_the_row_before(write_scenario, stair):
    path = _scenario(write_scenario, stair, """
    [components.c]
    fmu = "{CallLog}"
    """)
    r = Execution(load_system(load_scenario(path)), None).run()
    assert r.status == "terminated"
    t = r.column("time")
    assert list(t[-2:]) == [8.99, 9.0] and list(r.column("stair.counter")[-2:]) == [9, 10]
    others = [i for i, c in enumerate(r.columns) if c.startswith("c.")]
    assert np.array_equal(r.data[-1, others], r.data[-2, others])  # c has not reached 9 s: its row at 8.99 s


def test_isolated_stair_keeps_the_same_rows(write_scenario, stair):
    inproc = Execution(load_system(load_scenario(_scenario(write_scenario, stair))), None).run()
    iso = Execution(load_system(load_scenario(_scenario(write_scenario, stair, isolation="process"))), None).run()
    assert iso.status == inproc.status == "terminated" and iso.message == inproc.message
    assert np.array_equal(iso.data, inproc.data)


def test_the_readme_build_command_makes_stair(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "thirdparty/reference_fmus/build.py", "--out", str(tmp_path / "reference")],
                       cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(tmp_path / "reference" / "Stair.fmu") and (tmp_path / "reference" / "Stair.fmu").is_file()
