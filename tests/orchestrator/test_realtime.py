"""Real-time pacing (uavcosim.engine.realtime) against a fake clock: absolute deadlines, lateness,
overruns, percentiles; the `realtime` key and `--realtime`; a paced run through the API. Nothing
here is timed: the figures on this machine come from benchmarks/bench_realtime.py."""
import json
import math

import numpy as np
import pytest

from uavcosim import api
from uavcosim.engine.realtime import LatenessStats, Pacer, keep_up_warning, sleep_until
from uavcosim.interrupts import STOP
from uavcosim.load import load


class FakeClock:
    """A clock that moves only when asked: ``work(s)`` (the steps' computation), ``sleep(s)``
    (overshooting by ``overshoot``, as a real sleep does) and 1 us per reading (so a spin ends)."""

    def __init__(self, overshoot=30e-6, tick=1e-6):
        self.now, self.overshoot, self.tick = 100.0, overshoot, tick
        self.sleeps = []

    def clock(self):
        self.now += self.tick
        return self.now

    def sleep(self, s):
        assert s > 0
        self.sleeps.append(s)
        self.now += s + self.overshoot

    def work(self, s):
        self.now += s


def paced(factor=1.0, steps=100, h=0.005, work=lambda k: 0.001, **kw):
    fc = FakeClock(**kw)
    pacer = Pacer(factor, h, clock=fc.clock, sleep=fc.sleep)
    releases = []
    for k in range(steps + 1):
        if k:
            fc.work(work(k))
        pacer.release(k * h)
        releases.append(pacer.released)
    return pacer, releases


def test_releases_on_absolute_deadlines_without_drift():
    pacer, rel = paced()
    start = rel[0]
    for k, r in enumerate(rel):  # each release within a few clock ticks after start + t_k, never before
        assert 0 <= r - (start + k * 0.005) < 5e-6, k
    rep = pacer.report()
    assert rep["steps"] == 101 and rep["overruns"] == 0 and rep["steps_late"] == 0
    assert rep["expected_s"] == pytest.approx(0.5) and abs(rep["end_error_s"]) < 5e-6
    assert rep["lateness_max_s"] < 5e-6 and rep["lateness_p99_s"] <= rep["lateness_max_s"]
    assert rep["busy_per_step_s"] == pytest.approx(0.001, abs=1e-5)  # the work between releases


def test_sleep_stops_short_of_the_deadline_then_spins():
    fc = FakeClock(overshoot=100e-6)
    now = sleep_until(fc.now + 0.004, fc.clock, fc.sleep, spin=0.0005)
    assert len(fc.sleeps) == 1 and fc.sleeps[0] == pytest.approx(0.0035, abs=2e-6)  # not the whole wait
    assert 0 <= now - (100.0 + 0.004) < 2e-6  # the spin absorbed the sleep's overshoot


def test_a_fast_factor_spins_at_most_a_quarter_of_its_budget():
    fc = FakeClock(overshoot=0.0)
    pacer = Pacer(10.0, 0.005, clock=fc.clock, sleep=fc.sleep)  # budget 0.5 ms: spin 0.125 ms, not 0.5
    pacer.release(0.0)
    fc.work(0.0001)
    pacer.release(0.005)
    assert fc.sleeps == [pytest.approx(0.0005 - 0.0001 - 0.000125, abs=3e-6)]


def test_factor_divides_the_deadlines():
    pacer, rel = paced(factor=10.0, work=lambda k: 0.0001)
    assert all(0 <= r - (rel[0] + k * 0.0005) < 5e-6 for k, r in enumerate(rel))
    assert pacer.report()["budget_per_step_s"] == pytest.approx(0.0005)


def test_a_slow_step_is_an_overrun_and_later_deadlines_stay_put():
    # step 10 computes for 12 ms (budget 5): released 7 ms late, step 11 (1 ms of work) 3 ms late,
    # step 12 on time again: the deadlines never moved
    pacer, rel = paced(work=lambda k: 0.012 if k == 10 else 0.001)
    start = rel[0]
    assert rel[10] - (start + 0.050) == pytest.approx(0.007, abs=1e-5)
    assert rel[11] - (start + 0.055) == pytest.approx(0.003, abs=1e-5)
    assert 0 <= rel[12] - (start + 0.060) < 5e-6 and 0 <= rel[100] - (start + 0.5) < 5e-6
    rep = pacer.report()
    assert rep["overruns"] == 2 and rep["steps_late"] == 2
    assert rep["lateness_max_s"] == pytest.approx(0.007, abs=1e-5)
    assert "2 of 101 steps" in keep_up_warning(rep) and "cannot run" not in keep_up_warning(rep)


def test_a_run_that_cannot_keep_up_says_so():
    pacer, rel = paced(factor=10.0, steps=50, work=lambda k: 0.002)  # 2 ms per step, 0.5 ms budget
    rep = pacer.report()
    assert rep["overruns"] == 50 and rep["steps_late"] >= 49  # all but the first release
    assert rep["end_error_s"] == pytest.approx(50 * 0.0015, rel=0.01)
    w = keep_up_warning(rep)
    assert "cannot run this system at x10" in w and "takes 2001 us" in w and "is 500 us" in w  # 2 ms + the clock readings


def test_a_run_that_keeps_up_has_no_warning():
    assert keep_up_warning(paced()[0].report()) is None


def test_percentiles_are_within_their_bin_and_never_below():
    s = LatenessStats()
    values = [i * 1e-6 for i in range(1, 1001)]  # 1 .. 1000 us
    for v in values:
        s.add(v)
    for q, exact in ((50, 500e-6), (99, 990e-6)):
        assert exact <= s.percentile(q) <= exact * LatenessStats.RATIO
    assert s.max == 1000e-6 and s.percentile(100) == 1000e-6
    assert LatenessStats().percentile(99) == 0.0
    s.add(0.0)  # below the first edge
    assert s.n == 1001


def test_a_pending_signal_cuts_a_long_sleep(monkeypatch):
    fc = FakeClock()

    def sleep(s):
        fc.sleep(s)
        STOP.signum = 2

    try:
        now = sleep_until(fc.now + 10.0, fc.clock, sleep)
    finally:
        STOP.signum = 0
    assert now - 100.0 < 0.2  # one slice of at most 0.1 s, not 10 s


def test_factor_must_be_positive():
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="realtime factor"):
            Pacer(bad, 0.005)


SCENARIO = """
[simulation]
stop_time = 1.0
step = 0.01
{extra}
[components.s]
fmu = "Source"
"""


@pytest.mark.parametrize("value, expected", [("1", 1.0), ("10", 10.0), ("0.5", 0.5), ("false", None)])
def test_realtime_key_accepts(tmp_path, value, expected):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO.format(extra=f"realtime = {value}"))
    sc, problems = load(p)
    assert not [x for x in problems if x.severity == "error"] and sc.realtime == expected


@pytest.mark.parametrize("value", ["0", "-1", '"fast"', "true", "inf"])
def test_realtime_key_refuses(tmp_path, value):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO.format(extra=f"realtime = {value}"))
    sc, problems = load(p)
    errors = [x.message for x in problems if x.severity == "error"]
    assert sc is None and len(errors) == 1 and f"{p}: simulation.realtime: expected" in errors[0], errors


def test_realtime_override_is_validated_like_the_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SCENARIO.format(extra=""))
    assert load(p)[0].realtime is None
    assert load(p, overrides=["simulation.realtime=4"])[0].realtime == 4.0
    sc, problems = load(p, overrides=["simulation.realtime=-2"])
    assert sc is None and "--set simulation.realtime=-2: simulation.realtime: expected a number > 0" in problems[0].message


def test_cli_realtime_option():
    from uavcosim.cli import make_parser
    from uavcosim.cmd_run import cli_overrides

    p = make_parser()
    assert p.parse_args(["run", "x.toml", "--realtime"]).realtime == 1.0
    args = p.parse_args(["run", "x.toml", "--realtime", "10", "--set", "a.b=1"])
    assert cli_overrides(args) == ["a.b=1", "simulation.realtime=10.0"]
    assert p.parse_args(["run", "x.toml"]).realtime is None
    for bad in ("0", "-3", "x", "inf"):
        with pytest.raises(SystemExit):
            p.parse_args(["run", "x.toml", "--realtime", bad])


def test_cli_realtime_before_the_scenario_says_where_to_put_it(capsys):
    from uavcosim.cli import make_parser

    with pytest.raises(SystemExit):
        make_parser().parse_args(["run", "--realtime", "flight.toml"])
    assert "got 'flight.toml' (a bare --realtime takes the next word as its FACTOR: put it after the scenario)" in capsys.readouterr().err


def test_a_paced_run_writes_its_realtime_block(write_scenario, tfmus, tmp_path):
    """Through the API, with results.csv: every row released, none before its deadline (the one
    property that holds on any machine), the block and the summary line."""
    from uavcosim.cmd_run import summary

    path = write_scenario(f"""
        [simulation]
        stop_time = 0.5
        step = 0.01
        realtime = 10
        [components.s]
        fmu = "{tfmus['Source']}"
    """)
    import gc

    frozen = []
    res = api.run_scenario(path, tmp_path / "out", api.RunOptions(plots=False, progress=lambda k, n: frozen.append(gc.get_freeze_count())))
    assert min(frozen) > 0 and gc.get_freeze_count() == 0  # the collector skips the old objects while pacing, then not
    block = json.loads((tmp_path / "out" / "metrics.json").read_text())["realtime"]
    assert res.status == "complete" and block == res.metrics["realtime"]
    assert block["factor"] == 10.0 and block["steps"] == 51 and block["expected_s"] == pytest.approx(0.05)
    assert block["elapsed_s"] >= block["expected_s"] - 1e-9  # never released early
    assert block["steps_late"] <= block["steps"] and block["lateness_p50_s"] <= block["lateness_p99_s"] <= block["lateness_max_s"]
    slow = block["busy_per_step_s"] > block["budget_per_step_s"]
    assert ("did NOT keep up" in summary(res.metrics, tmp_path)) == bool(block["steps_late"] or slow)
    assert "realtime   x10: 51 steps released" in summary(res.metrics, tmp_path)
    unpaced = api.run_scenario(api.load_scenario(path, overrides={"simulation.realtime": False}), tmp_path / "out2",
                               api.RunOptions(plots=False))
    assert "realtime" not in unpaced.metrics and "\nrealtime " not in summary(unpaced.metrics, tmp_path)


def test_pacing_works_with_isolated_components(write_scenario, tfmus, tmp_path):
    """isolation = "process": the FMUs step in workers, the master paces the rows all the same."""
    path = write_scenario(f"""
        connections = ["s.y -> c.u"]
        [simulation]
        stop_time = 0.2
        step = 0.01
        realtime = 5
        isolation = "process"
        [components.s]
        fmu = "{tfmus['Source']}"
        [components.c]
        fmu = "{tfmus['Copy']}"
    """)
    res = api.run_scenario(path, tmp_path / "out", api.RunOptions(plots=False))
    block = res.metrics["realtime"]
    assert res.status == "complete" and block["steps"] == 21 and block["elapsed_s"] >= block["expected_s"] - 1e-9
    plain = api.run_scenario(api.load_scenario(path, overrides={"simulation.realtime": False, "simulation.isolation": "none"}),
                             tmp_path / "plain", api.RunOptions(plots=False))
    assert "realtime" not in plain.metrics
    assert np.array_equal(res.execution.data, plain.execution.data) and res.execution.column("c.y")[-1] > 0  # pacing changes no value


def test_a_run_that_cannot_keep_up_warns_in_metrics_json(write_scenario, tfmus, tmp_path):
    """x1e6 gives a 10 ns budget per 10 ms step: no machine keeps up, and the run says so."""
    path = write_scenario(f"""
        [simulation]
        stop_time = 0.5
        step = 0.01
        realtime = 1e6
        [components.s]
        fmu = "{tfmus['Source']}"
    """)
    said = []
    res = api.run_scenario(path, tmp_path / "out", api.RunOptions(plots=False, warn=said.append))
    doc = json.loads((tmp_path / "out" / "metrics.json").read_text())
    block = doc["realtime"]
    assert res.status == "complete" and block["overruns"] == 50 and block["busy_per_step_s"] > block["budget_per_step_s"]
    warning = [w for w in doc["warnings"] if w.startswith("realtime x1e+06:")]
    assert len(warning) == 1 and "this machine cannot run this system at x1e+06" in warning[0] and warning == [w for w in said if "realtime" in w]

