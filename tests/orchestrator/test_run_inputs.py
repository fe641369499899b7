"""Inputs checked before a run (issue 16, item 6), beyond the bad-input corpus: times outside the
run are errors when the scenario file contradicts itself, warnings recorded in metrics.json when
the run was shortened on purpose (--stop-time, an extending file); the folder of built FMUs."""
from __future__ import annotations

import json

import pytest

from uavcosim import api
from uavcosim.cli import main
from uavcosim.errors import InputError
from uavcosim.fmu_home import default_fmu_dir

BASE = """
connections = ["s.y -> a.u"]
[simulation]
stop_time = 1.0
step = 0.01
[components.s]
fmu = "{Source}"
[components.a]
fmu = "{Copy}"
[[faults]]
target = "s.y -> a.u"
type = "gain"
k = 2.0
start = 0.5
[metrics]
fitness = [{ name = "f", pairs = { y = ["a.y", "s.y"] }, window = [0.6, 0.9] }]
"""


def _run(path, out, *extra) -> int:
    return main(["run", str(path), "--out", str(out), "--quiet", "--no-plots", *extra])


def test_a_shortened_run_warns_and_records_the_warnings(write_scenario, tmp_path):
    path = write_scenario(BASE)
    out = tmp_path / "out"
    assert _run(path, out, "--stop-time", "0.2") == 0
    warnings = json.loads((out / "metrics.json").read_text())["warnings"]
    assert any("faults[0].start: t = 0.5 s is after the stop time: the fault would never act in the run [0, 0.2] s "
               "(--stop-time sets that bound: a shortened run)" in w for w in warnings), warnings
    assert any("metrics.fitness[0]: window [0.6, 0.9] s has no sample" in w for w in warnings), warnings


def test_an_extending_file_that_shortens_the_run_warns_too(write_scenario, tmp_path):
    base = write_scenario(BASE, "base.toml")
    child = write_scenario(f'extends = "{base}"\n[simulation]\nstop_time = 0.2\n', "short.toml")
    assert _run(child, tmp_path / "out") == 0
    warnings = json.loads((tmp_path / "out" / "metrics.json").read_text())["warnings"]
    assert any("short.toml sets that bound: a shortened run" in w for w in warnings), warnings


def test_the_same_times_in_the_file_that_sets_the_stop_time_are_errors(write_scenario, tmp_path, capsys):
    path = write_scenario(BASE.replace("stop_time = 1.0", "stop_time = 0.2"))
    assert _run(path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "faults[0].start: t = 0.5 s is after the stop time" in err and "window [0.6, 0.9] s has no sample" in err
    assert not (tmp_path / "out").exists()  # refused before anything ran
    assert main(["validate", str(path), "--no-build"]) == 2


def test_a_clipped_time_is_a_recorded_warning(write_scenario, tmp_path):
    path = write_scenario(BASE.replace("start = 0.5", "start = -1.0\nend = 5.0"))
    assert _run(path, tmp_path / "out") == 0
    warnings = json.loads((tmp_path / "out" / "metrics.json").read_text())["warnings"]
    assert any("faults[0].start: t = -1 s is before the run [0, 1] s" in w for w in warnings), warnings
    assert any("faults[0].end: t = 5 s is after the run [0, 1] s" in w for w in warnings), warnings


def test_only_the_default_folder_of_built_fmus_is_created(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("UAVCOSIM_FMU_DIR", raising=False)
    api.check_fmu_dir_option(None)  # the default (here the checkout's build/fmus): created by the builder as a first run needs
    api.check_fmu_dir_option(str(default_fmu_dir()))  # the default, named
    with pytest.raises(InputError, match=r"^--fmu-dir buld/fmus: no such folder; expected the folder of the built FMUs"):
        api.check_fmu_dir_option("buld/fmus")
    monkeypatch.setenv("UAVCOSIM_FMU_DIR", str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match="UAVCOSIM_FMU_DIR=.*nowhere: no such folder"):
        api.check_fmu_dir_option(None)
    (tmp_path / "nowhere").mkdir()
    api.check_fmu_dir_option(None)
