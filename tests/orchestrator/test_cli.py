"""The run and info commands end to end (in-process, through uavcosim.cli.main)."""
import json
import subprocess
import sys

import pytest

from uavcosim.cli import main

SCEN = """
connections = ["s.y -> a.u"]
[simulation]
stop_time = 0.05
step = 0.01
[components.s]
fmu = "{Source}"
[components.a]
fmu = "{Copy}"
"""


def test_run_writes_results_and_summary(write_scenario, tmp_path, capsys):
    p = write_scenario(SCEN)
    out = tmp_path / "out"
    rc = main(["run", str(p), "--out", str(out), "--set", "a.gain=4", "--stop-time", "0.03"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "status     complete" in text and "realtime factor" in text
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 1 + 4
    assert lines[2].split(",")[lines[0].split(",").index("a.y")] == "4.0"
    assert json.loads((out / "metrics.json").read_text())["status"] == "complete"


def test_metrics_json_records_the_command_the_overrides_and_every_warning_the_run_printed(write_scenario, tmp_path, capsys):
    p = write_scenario(SCEN + "[[metrics.fitness]]\nwindow = [0.0, 1.0]\npairs = { y = ['s.y', 'a.y'] }\n")
    out = tmp_path / "out dir"
    argv = ["run", str(p), "--out", str(out), "--set", "a.gain=4", "--stop-time", "0.03"]
    assert main(argv) == 0
    printed = [line.removeprefix("uavcosim run: warning: ") for line in capsys.readouterr().err.splitlines()
               if line.startswith("uavcosim run: warning: ")]
    m = json.loads((out / "metrics.json").read_text())
    assert m["command"] == f"uavcosim run {p} --out '{out}' --set a.gain=4 --stop-time 0.03"
    assert m["overrides"] == ["a.gain=4", "--stop-time=0.03"]
    assert printed and m["warnings"] == printed
    assert "window [0, 1] s is not inside the run [0, 0.03] s" in m["warnings"][0]


def test_run_default_out_dir_is_unique_per_scenario_file(write_scenario, tmp_path, monkeypatch, capsys):
    """results/<the scenario's folder>/<its stem>/: scenarios/paper/nas_nominal.toml and
    scenarios/flight/nas_nominal.toml (two of one name) get a folder each."""
    (tmp_path / "paper").mkdir()
    (tmp_path / "flight").mkdir()
    a = write_scenario(SCEN, "paper/nas_nominal.toml")
    b = write_scenario(SCEN.replace("stop_time = 0.05", "stop_time = 0.03"), "flight/nas_nominal.toml")
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(a), "--quiet"]) == 0 and main(["run", str(b), "--quiet"]) == 0
    rows = {d: len((tmp_path / "results" / d / "nas_nominal" / "results.csv").read_text().splitlines()) for d in ("paper", "flight")}
    assert rows == {"paper": 1 + 6, "flight": 1 + 4}  # the first run's results survive the second
    assert capsys.readouterr().out == ""


PLOTTED = SCEN + """
[[plots]]
title = "y"
file = "{file}"
panels = [["s.y"]]
"""


def test_a_run_removes_what_an_earlier_run_of_ours_left_and_nothing_else(write_scenario, tmp_path):
    """An earlier run's plot that this run does not write goes (metrics.json listed it), another
    program's file and a checkpoint (a later run may resume from it) stay."""
    out = tmp_path / "out"
    assert main(["run", str(write_scenario(PLOTTED.replace("{file}", "first.png"), "a.toml")), "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "metrics.json").read_text())["files"] == ["fault_events.csv", "first.png", "metrics.json", "results.csv"]
    (out / "notes.txt").write_text("mine")
    (out / "checkpoint_1s.zip").write_bytes(b"kept")
    assert main(["run", str(write_scenario(PLOTTED.replace("{file}", "second.png"), "b.toml")), "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint_1s.zip", "fault_events.csv", "metrics.json", "notes.txt",
                                                     "results.csv", "second.png"]


def test_failed_run_exits_nonzero_without_traceback(write_scenario, tmp_path):
    p = write_scenario(SCEN.replace('fmu = "{Copy}"', 'fmu = "{Copy}"\nparameters = { fail_at = 0.02 }'))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "uavcosim.cli", "run", str(p), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    assert "component 'a'" in r.stderr and "t = 0.02" in r.stderr and "deliberate failure at t=0.02" in r.stderr
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 2


def test_bad_input_exits_2(tmp_path, capsys):
    p = tmp_path / "x.toml"
    p.write_text("[simulation]\nstop_time = 1\n[components.a]\nfmu = 'a.fmu'\n")
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "a.fmu: FMU file does not exist" in capsys.readouterr().err


def test_info_prints_interface(tfmus, capsys):
    assert main(["info", str(tfmus["FixedStep"])]) == 0
    out = capsys.readouterr().out
    assert "canHandleVariableCommunicationStepSize=false" in out and "stepSize=0.01" in out
    assert "u " in out and "input" in out and "feedthrough  yes" in out


def _bare_scenario(tmp_path):
    p = tmp_path / "bare.toml"
    p.write_text('[simulation]\nstop_time = 0.02\nstep = 0.01\n[components.s]\nfmu = "Source"\n')
    return p


def test_missing_builtin_calls_the_injected_builder(tmp_path, tfmus):
    import shutil

    from uavcosim.api import RunOptions, run_scenario

    calls = []

    def builder(names, out_dir):
        calls.append((list(names), out_dir))
        out_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy(tfmus["Source"], out_dir / "Source.fmu")

    fmu_dir = tmp_path / "fmus"
    run = run_scenario(_bare_scenario(tmp_path), tmp_path / "out", RunOptions(fmu_dir=fmu_dir, plots=False, builder=builder))
    assert calls == [(["Source"], fmu_dir)] and run.status == "complete"
    assert run.metrics["status"] == "complete" and run.out_dir == tmp_path / "out"


def test_with_fmus_runs_a_bare_component_from_a_given_file_and_names_bad_swaps(tmp_path, tfmus):
    import shutil

    from uavcosim.api import RunOptions, load_scenario, run_scenario, with_fmus
    from uavcosim.errors import InputError

    sc = load_scenario(_bare_scenario(tmp_path))
    shipped = tmp_path / "shipped" / "Source.fmu"
    shipped.parent.mkdir()
    shutil.copy(tfmus["Source"], shipped)
    swapped = with_fmus(sc, {"s": shipped})
    assert swapped.components["s"].resolve_fmu(tmp_path / "none") == shipped.resolve()
    assert sc.components["s"].builtin == "Source"  # the original is untouched
    run = run_scenario(swapped, tmp_path / "out", RunOptions(fmu_dir=tmp_path / "none", plots=False))  # no builder, no build dir
    assert run.status == "complete"
    with pytest.raises(InputError, match=r"no component named 'ss' \(did you mean 's'\?\)"):
        with_fmus(sc, {"ss": shipped})
    with pytest.raises(InputError, match=r"component 's': FMU file .*gone.fmu not found"):
        with_fmus(sc, {"s": tmp_path / "gone.fmu"})


def test_missing_builtin_without_builder_says_build_first(tmp_path):
    from uavcosim.api import RunOptions, run_scenario
    from uavcosim.errors import InputError

    with pytest.raises(InputError, match=r"Source not found in .*none; run `uavcosim build` first"):
        run_scenario(_bare_scenario(tmp_path), tmp_path / "o", RunOptions(fmu_dir=tmp_path / "none", plots=False))


def test_cli_builder_is_the_one_adapter_of_uavcosim_fmus():
    """The library reaches our component build only through the builder the CLI injects."""
    import ast
    from pathlib import Path

    import uavcosim

    pkg = Path(uavcosim.__file__).parent
    importers = sorted(str(f.relative_to(pkg)) for f in pkg.rglob("*.py")
                       if any(isinstance(n, (ast.Import, ast.ImportFrom)) and "uavcosim_fmus" in ast.unparse(n)
                              for n in ast.walk(ast.parse(f.read_text()))))
    assert importers == ["cmd_build.py"]


def test_progress_lines_on_a_pipe():
    import io

    from uavcosim.progress import Progress

    buf = io.StringIO()
    p = Progress("x", stream=buf)
    p.LONG_S = -1.0
    for k in range(0, 101):
        p(k, 100)
    p.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 11 and lines[0].startswith("x 0%") and lines[-1].startswith("x 100%")
    assert lines[0].endswith("rate -)") and lines[-1].endswith("steps/s)")
    paced = Progress("y", stream=io.StringIO(), step=0.005)
    paced.first = (0, 0.0)
    assert paced.rate(2000, 2.0) == "x5 real time"  # 10 s simulated in 2 s
    quiet = io.StringIO()
    q = Progress("x", stream=quiet, enabled=False)
    q(50, 100)
    assert quiet.getvalue() == ""


def test_run_scenario_takes_its_options_in_one_object(tmp_path, tfmus):
    """The options are a RunOptions (an execution configuration); overrides belong to loading."""
    from dataclasses import replace

    from uavcosim.api import RunOptions, load_scenario, run_scenario

    p = tmp_path / "s.toml"
    p.write_text(SCEN.replace("{Source}", str(tfmus["Source"])).replace("{Copy}", str(tfmus["Copy"])))
    quick = RunOptions(plots=False, results_csv=False)
    res = run_scenario(load_scenario(p, overrides=["a.gain=2"]), tmp_path / "o", replace(quick, profile=True))
    assert res.status == "complete" and "profile" in res.metrics and not (tmp_path / "o" / "results.csv").exists()
    assert res.metrics["overrides"] == ["a.gain=2"]
    with pytest.raises(TypeError):
        run_scenario(p, tmp_path / "o2", plots=False)  # the old keywords are gone


def test_summary_prints_a_step_response_as_rise_peak_and_overshoot(tmp_path):
    """[[metrics.step_response]] groups hold Table 7's figures, not an rms/max pair."""
    from uavcosim.cmd_run import summary

    data = {"name": "s", "scenario": "s.toml", "status": "complete", "message": "", "simulated_time_s": 30.0,
            "steps": 6000, "step_s": 0.005, "coupling": "gauss-seidel", "order": ["a"], "wall_time_s": 1.0,
            "realtime_factor": 30.0, "loop_time_s": 0.9, "realtime_factor_loop": 33.0,
            "metrics": {"step_response": {"z": {"start": 0.0, "end": 10.0, "step": 1.0, "overshoot": 17.4,
                                                "peak_time": 3.59, "rise_10": 0.49, "rise_90": None}}}}
    line = next(x for x in summary(data, tmp_path).splitlines() if "step_response.z" in x)
    assert "rise 10 % 0.49 s" in line and "rise 90 % - s" in line and "peak 3.59 s" in line
    assert "overshoot 17.4 %" in line and "rms" not in line


CRASH = ("component 'safety' (FlightSafety.fmu) ended the simulation at t = 14.83 s (fmi2DoStep(t = 14.83, h = 0.005): "
         "fmi2Discard, fmi2Terminated = true, fmi2LastSuccessfulTime = 14.83 s); FMU log (last messages):\n"
         "    [WARNING] FlightSafety instance 'safety': crash flag 2 (position rate): |vz| = 3.00214 m/s > rate_max = 3 m/s "
         "at t = 14.83 s; stop_on_crash = 1: the run ends")


def test_a_terminated_summary_says_what_happened_and_ends_with_the_fmus_reason(tmp_path):
    """The status line never stops at 'FMU log (last messages):'; the FMU's words are the last
    lines (before any prompt), and the one-line ending (the live page's) has both."""
    from uavcosim.cmd_run import summary
    from uavcosim.outcome import ending

    data = {"name": "s", "scenario": "s.toml", "status": "terminated", "message": CRASH, "simulated_time_s": 14.83,
            "steps": 2966, "step_s": 0.005, "coupling": "gauss-seidel", "order": ["a"], "wall_time_s": 1.0,
            "realtime_factor": 14.8, "loop_time_s": 0.9, "realtime_factor_loop": 16.0,
            "metrics": {"final": {"safety.crash_flag": 2.0}}}
    lines = summary(data, tmp_path).splitlines()
    (status,) = [x for x in lines if x.startswith("status")]
    assert status.endswith("fmi2LastSuccessfulTime = 14.83 s)") and "FMU log" not in status
    assert lines[-1].startswith("FMU log    [WARNING] FlightSafety instance 'safety': crash flag 2 (position rate)")
    assert ending("terminated", CRASH) == ("terminated: " + CRASH.split("; FMU log")[0] + ": [WARNING] FlightSafety instance "
                                           "'safety': crash flag 2 (position rate): |vz| = 3.00214 m/s > rate_max = 3 m/s "
                                           "at t = 14.83 s; stop_on_crash = 1: the run ends")
    assert ending("complete", "") == "complete"
    assert ending("interrupted", "interrupted by SIGINT at t = 1 s") == "interrupted: interrupted by SIGINT at t = 1 s"


@pytest.mark.parametrize("port", ["99999", "-1", "http"])
def test_a_live_port_out_of_range_is_refused_with_a_reason(write_scenario, port, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", str(write_scenario(SCEN)), "--live", port])
    assert exc.value.code == 2
    assert f"argument --live: expected a TCP port 0-65535 (0: a free one), got '{port}'" in capsys.readouterr().err
