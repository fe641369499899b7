"""Paced runs of the paper's NAS flight from the command line, where the unit tests' small FMUs
cannot go: checkpoints (our FMUs serialise their state). Not timed: the lateness figures on this
machine come from benchmarks/bench_realtime.py."""
import json

from _e2e import ROOT, uavcosim

SCENARIO = ROOT / "scenarios" / "paper" / "nas_nominal.toml"


def test_a_paced_run_saves_and_resumes_from_checkpoints(tmp_path):
    """The resumed run's clock starts at its first row: it paces the rest of the run only, and the
    rows are the unpaced run's, bit for bit."""
    common = ("--stop-time", "0.5", "--realtime", "20", "--no-plots")
    a = uavcosim("run", SCENARIO, *common, "--save-state-at", "0.2", "--out", tmp_path / "a")
    assert a.returncode == 0, a.stderr
    b = uavcosim("run", SCENARIO, *common, "--resume-from", tmp_path / "a" / "checkpoint_0.2s.zip", "--out", tmp_path / "b")
    assert b.returncode == 0, b.stderr
    plain = uavcosim("run", SCENARIO, "--stop-time", "0.5", "--no-plots", "--out", tmp_path / "plain")
    assert plain.returncode == 0, plain.stderr
    ra, rb = (json.loads((tmp_path / d / "metrics.json").read_text())["realtime"] for d in ("a", "b"))
    assert ra["steps"] == 101 and rb["steps"] == 61 and abs(rb["expected_s"] - 0.3 / 20) < 1e-12
    assert "realtime   x20: 61 steps released" in b.stdout
    csv = [(tmp_path / d / "results.csv").read_text() for d in ("a", "b", "plain")]
    assert csv[0] == csv[1] == csv[2]
