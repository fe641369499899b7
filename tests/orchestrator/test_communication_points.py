"""Communication points are exact (engine/algorithm.py): doStep(t_k, t_{k+n} - t_k) with t_N =
stop_time, so the last step of every component ends exactly at the stop time and each step starts
where the previous one ended, for every stop time and step of a sweep; an FMU that refuses to
step past its stop time (OpenModelica 1.20: fmi2Error when t + h > stopTime) runs to the end."""
from __future__ import annotations

import json

import numpy as np
import pytest

from uavcosim.api import load_scenario
from uavcosim.cli import main
from uavcosim.engine import Execution
from uavcosim.system import load_system

STOPS = [0.5, 1.0, 9.0, 10.0, 13.0, 15.0, 17.0, 23.0, 31.0, 48.0, 55.0, 60.0, 120.0]
STEPS = [0.001, 0.0025, 0.005, 0.01]


def _scenario(write_scenario, stop: float, step: float, slow_ratio: int):
    return write_scenario(f"""
    connections = ["f.t_start -> s.u"]
    [simulation]
    stop_time = {stop!r}
    step = {step!r}
    [components.f]
    fmu = "{{CallLog}}"
    [components.s]
    fmu = "{{CallLog}}"
    step = {slow_ratio * step!r}
    """, name=f"cp_{stop}_{step}.toml")


def _calls(r, comp: str, every: int):
    """(t_start, h, t_end, gap) of each doStep of ``comp``: row k of a feedthrough component holds
    its step k (the final row, at stop_time, repeats the last step)."""
    n = r.n_steps
    return tuple(r.column(f"{comp}.{v}")[0:n:every] for v in ("t_start", "h", "t_end", "gap"))


def test_the_float_trap_is_real():
    # what a constant h does: the last step of a 10 s run at 5 ms ends after the stop time
    assert 0.0 + 1999 * 0.005 + 0.005 > 10.0


@pytest.mark.parametrize("step", STEPS)
def test_every_step_starts_where_the_last_ended_and_the_last_ends_at_stop(write_scenario, step):
    for stop in STOPS:
        n = int(round(stop / step))
        ratio = 4 if n % 4 == 0 else 2 if n % 2 == 0 else 1
        r = Execution(load_system(load_scenario(_scenario(write_scenario, stop, step, ratio))), None).run()
        what = f"stop {stop} s, step {step} s, slow component every {ratio} steps"
        assert r.status == "complete", f"{what}: {r.message}"
        assert r.n_steps == n and r.t_end == stop and r.column("time")[-1] == stop, what
        for comp, every in (("f", 1), ("s", ratio)):
            t, h, t_end, gap = _calls(r, comp, every)
            assert len(t) == n // every, what
            assert t[0] == 0.0 and np.all(gap == 0.0), f"{what}: {comp}: a step did not start where the last ended"
            assert np.array_equal(t[1:], t_end[:-1]), what
            assert t_end[-1] == stop, f"{what}: {comp}: the last step ends at {t_end[-1]!r}"
            assert np.allclose(h, every * step, rtol=1e-9, atol=0), what
            assert np.array_equal(t, step * np.arange(0, n, every)), what  # t_k = t0 + k h, never accumulated


def test_an_fmu_that_refuses_to_step_past_its_stop_time_runs_to_the_end(write_scenario, tmp_path):
    p = write_scenario("""
    [simulation]
    stop_time = 10.0
    step = 0.005
    [components.om]
    fmu = "{CallLog}"
    """)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--quiet", "--no-plots"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "complete" and doc["steps"] == 2000
    lines = (out / "results.csv").read_text().splitlines()
    header, last = lines[0].split(","), lines[-1].split(",")
    assert float(last[0]) == 10.0 and float(last[header.index("om.t_end")]) == 10.0
    assert float(last[header.index("om.stop")]) == 10.0  # setupExperiment's stopTime is the scenario's, exactly
