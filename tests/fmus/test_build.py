"""The FMU build, the model descriptions it produces, and the base class's FMI behaviour.

The toy FMU (tests/fmus/uavcosim_test_toy.py) exercises the base class through pythonfmu's real
C++ wrapper and fmpy; the real components are checked for model-description quality.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from uavcosim_fmus import build
from uavcosim_fmus.components.base import ComponentError, UavComponent
from uavcosim_fmus.components.units import UNITS, is_known_unit, unit_exponents

from _fmus_paths import REPO, TOY_COMPONENTS

FMI_OK, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 2, 3, 4


# ------------------------------------------------------------------ model descriptions
def _check_model_description(path: Path) -> None:
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    units = {u.name: u for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, f"{path.name}: {v.name} has no description"
        if v.type == "Real":
            assert v.unit in units, f"{path.name}: {v.name} has unit {v.unit!r}, not in UnitDefinitions"
    for name, unit in units.items():
        expected = unit_exponents(name)
        got = {b: getattr(unit.baseUnit, b) for b in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
               if getattr(unit.baseUnit, b)}
        assert got == expected, f"{path.name}: unit {name}"
    assert md.defaultExperiment.stepSize == "0.005"
    assert md.defaultExperiment.startTime == "0.0"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}
    cs = md.coSimulation
    assert cs.modelIdentifier == path.stem
    assert cs.canHandleVariableCommunicationStepSize and not cs.needsExecutionTool
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert "Runtime requirement: CPython >= 3.11" in md.description


def test_real_component_fmus_are_valid(built_fmus):
    assert set(built_fmus) == set(build.COMPONENTS)
    for path in built_fmus.values():
        _check_model_description(path)
        assert build.check_fmu(path) == []


def test_toy_fmu_is_valid_and_declares_dependencies(toy_fmus):
    path = toy_fmus["ToyGain"]
    _check_model_description(path)
    md = read_model_description(str(path))
    outputs = {u.variable.name: u for u in md.outputs}
    assert [d.name for d in outputs["y"].dependencies] == ["u"]
    assert outputs["y"].dependenciesKind == ["dependent"]
    assert outputs["count"].dependencies == [] and outputs["time"].dependencies == []
    initial = {u.variable.name: u for u in md.initialUnknowns}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert {d.name for d in initial["y"].dependencies} == params | {"u"}
    assert {d.name for d in initial["count"].dependencies} == params
    variables = {v.name: v for v in md.modelVariables}
    assert variables["gain"].variability == "tunable" and variables["mass"].variability == "fixed"
    assert variables["mode"].type == "Integer" and variables["mode"].start == "0"
    assert variables["y"].initial == "calculated" and variables["y"].start is None
    assert variables["u"].start == "0.0" and variables["u"].unit == "m/s"


def test_interface_enumeration_matches_declarations():
    from uavcosim_test_toy import ToyGain

    infos = {v.name: v for v in ToyGain.interface()}
    assert list(infos)[:3] == ["gain", "mass", "fail_at"]
    y = infos["y"]
    assert (y.type, y.causality, y.variability, y.unit, y.depends_on) == ("Real", "output", "continuous", "m/s", ("u",))
    assert infos["mode"].type == "Integer" and infos["mode"].unit is None
    assert [v.value_reference for v in infos.values()] == list(range(len(infos)))


# ------------------------------------------------------------------ units
def test_unit_grammar():
    for unit, exps in UNITS.items():
        assert unit_exponents(unit) == exps
    assert unit_exponents("N.m.s") == {"kg": 1, "m": 2, "s": -1}
    assert unit_exponents("kg2.m4.s3") == {"kg": 2, "m": 4, "s": 3}
    for bad in ["kgg", "m/s^2", "ms", "", "/s", "m/", "m//s", "m s", "1.m", "m/s/s", None, "m0", "deg"]:
        assert not is_known_unit(bad), bad


# ------------------------------------------------------------------ build errors
def test_unknown_unit_fails_the_build_naming_component_variable_and_unit(tmp_path):
    with pytest.raises(build.BuildError) as err:
        build.build_components({"ToyBadUnit": "uavcosim_test_toy:ToyBadUnit"}, tmp_path)
    message = str(err.value)
    assert "ToyBadUnit" in message and "'k'" in message and "furlong/fortnight" in message
    assert not (tmp_path / "ToyBadUnit.fmu").exists()


def test_missing_component_module_is_named(tmp_path):
    with pytest.raises(build.BuildError) as err:
        build.build_components({"Nope": "uavcosim_fmus.components.nope:Nope"}, tmp_path)
    assert "uavcosim_fmus.components.nope" in str(err.value)


def test_identifier_must_equal_class_name(tmp_path):
    with pytest.raises(build.BuildError, match="class name"):
        build.build_components({"Other": "uavcosim_test_toy:ToyGain"}, tmp_path)


def test_declaration_errors_are_component_errors():
    class Bad(UavComponent):
        description = "x"

        def __init__(self, case, **kwargs):
            super().__init__(**kwargs)
            self.input("u", 0.0, "1", "in")
            if case == "dup":
                self.input("u", 0.0, "1", "again")
            elif case == "clash":
                self.parameter("step", 1.0, "1", "clashes with the step method")
            elif case == "nodesc":
                self.parameter("k", 1.0, "1", " ")
            elif case == "dep":
                self.output("y", 0.0, "1", "out", depends_on=("nope",))
            elif case == "start":
                self.parameter("k", "1", "1", "string start")

        def step(self, t, h):
            pass

    for case, fragment in [("dup", "declared twice"), ("clash", "clashes"), ("nodesc", "description"),
                           ("dep", "'nope'"), ("start", "start must be a number")]:
        with pytest.raises(ComponentError, match=fragment):
            Bad(case, instance_name="b").variables()


# ------------------------------------------------------------------ cache
def test_noop_rebuild_is_skipped(tmp_path):
    first = build.build_components(TOY_COMPONENTS, tmp_path)
    assert [r.status for r in first] == ["built"]
    fmu = first[0].path
    mtime = fmu.stat().st_mtime_ns
    again = build.build_components(TOY_COMPONENTS, tmp_path)
    assert [r.status for r in again] == ["up to date"]
    assert fmu.stat().st_mtime_ns == mtime
    info = build.read_build_info(fmu)
    assert info["class_path"] == TOY_COMPONENTS["ToyGain"] and len(info["hash"]) == 64
    forced = build.build_components(TOY_COMPONENTS, tmp_path, force=True)
    assert [r.status for r in forced] == ["built"]
    assert fmu.stat().st_mtime_ns != mtime


def test_changed_source_triggers_rebuild(tmp_path, monkeypatch):
    src = Path(__file__).with_name("uavcosim_test_toy.py").read_text()
    moddir = tmp_path / "mod"
    moddir.mkdir()
    module = moddir / "uavcosim_test_toy_edit.py"
    module.write_text(src)
    monkeypatch.syspath_prepend(str(moddir))
    comps = {"ToyGain": "uavcosim_test_toy_edit:ToyGain"}
    assert build.build_components(comps, tmp_path / "out")[0].status == "built"
    assert build.build_components(comps, tmp_path / "out")[0].status == "up to date"
    module.write_text(src + "\n# edited\n")
    assert build.build_components(comps, tmp_path / "out")[0].status == "built"


def test_bundle_contents(toy_fmus, built_fmus):
    """Each FMU carries only its import closure, under a package named by its build hash, with
    pythonfmu's runtime inside it; no module name is shared with another FMU."""
    packages = {}
    for ident, fmu in {**toy_fmus, **built_fmus}.items():
        info = build.read_build_info(fmu)
        pkg = info["package"]
        assert pkg == f"uavcosim_{ident}_{info['hash'][:12]}"
        with zipfile.ZipFile(fmu) as zf:
            names = set(zf.namelist())
            top = {n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") > 1}
            assert top == {pkg}, (ident, top)  # no shared "pythonfmu" or "uavcosim_fmus" folder
            assert zf.read("resources/slavemodule.txt").decode().strip() == f"{pkg}_entry"
        assert f"resources/{pkg}/components/base.py" in names and f"resources/{pkg}/_pythonfmu/fmi2slave.py" in names
        assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc") or n.endswith("/build.py")]
        packages[ident] = (pkg, names)
    toy_pkg, toy = packages["ToyGain"]
    assert f"resources/{toy_pkg}/uavcosim_test_toy.py" in toy
    assert f"resources/{toy_pkg}/components/plant.py" not in toy  # not imported by the toy
    pd_pkg, pd = packages["PositionPD"]
    assert {f"resources/{pd_pkg}/core/position_pd.py", f"resources/{pd_pkg}/params/vehicle.toml"} <= pd
    assert not {f"resources/{pd_pkg}/components/attitude.py", f"resources/{pd_pkg}/core/plant.py"} & pd
    fault_pkg, fault = packages["FaultBlock"]
    assert not [n for n in fault if f"{fault_pkg}/core/" in n or f"{fault_pkg}/params/" in n]


# ------------------------------------------------------------------ FMI behaviour through fmpy
def test_toy_runs_and_computes_outputs_at_initialisation(toy_fmus, load_fmu):
    fmu = load_fmu(toy_fmus["ToyGain"], "toy", u=3.0)
    fmu.slave.exitInitializationMode()
    assert fmu.get("y", "count") == [6.0, 0.0]
    for k in range(4):
        fmu.set(u=float(k))
        fmu.slave.doStep(k * 0.005, 0.005)
    assert fmu.get("y", "count", "time") == pytest.approx([6.0, 4.0, 0.02])


def test_step_failure_returns_discard_with_message(toy_fmus, load_fmu):
    fmu = load_fmu(toy_fmus["ToyGain"], "failing", fail_at=0.01)
    fmu.slave.exitInitializationMode()
    fmu.slave.doStep(0.0, 0.005)
    fmu.slave.doStep(0.005, 0.005)
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(0.01, 0.005)
    assert err.value.status == FMI_DISCARD
    errors = [m for m in fmu.messages if m[1] == FMI_ERROR]
    assert errors and errors[-1][0] == "failing" and errors[-1][2] == "logStatusError"
    assert "ToyGain instance 'failing' at t=0.01: requested failure: fail_at=0.01" in errors[-1][3]
    # sticky: the instance refuses to continue, saying why
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.015, 0.005)
    assert "failed earlier" in fmu.messages[-1][3] and "fail_at=0.01" in fmu.messages[-1][3]
    assert fmu.get("count") == [2.0]


def test_unexpected_exception_is_reported_with_type_and_message(toy_fmus, load_fmu):
    fmu = load_fmu(toy_fmus["ToyGain"], "crashing", crash_at=0.0)
    fmu.slave.exitInitializationMode()
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(0.0, 0.005)
    assert err.value.status == FMI_DISCARD
    error = fmu.text(FMI_ERROR)
    assert "ZeroDivisionError" in error and "float division by zero" in error and "t=0" in error
    assert "uavcosim_test_toy.py:" in error  # the raising line
    assert any(m[2] == "logDebug" and "Traceback" in m[3] for m in fmu.messages)


def test_nan_input_is_named(toy_fmus, load_fmu):
    fmu = load_fmu(toy_fmus["ToyGain"], "nan")
    fmu.slave.exitInitializationMode()
    fmu.set(u=float("nan"))
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.0, 0.005)
    assert "u is not finite: nan" in fmu.text(FMI_ERROR)


def test_parameter_check_fails_initialisation_with_message_and_process_survives(toy_fmus, load_fmu):
    bad = load_fmu(toy_fmus["ToyGain"], "badmass", mass=-1.0)
    with pytest.raises(FMICallException) as err:
        bad.slave.exitInitializationMode()
    assert err.value.status == FMI_FATAL  # the only non-OK status pythonfmu can return here
    assert "ToyGain instance 'badmass' at initialisation: mass must be > 0, got -1.0" in bad.text(FMI_ERROR)
    with pytest.raises(FMICallException):
        bad.slave.doStep(0.0, 0.005)
    # other instances (created before and after) keep working; freeing all of them is safe
    good = load_fmu(toy_fmus["ToyGain"], "good", u=1.0)
    good.slave.exitInitializationMode()
    good.slave.doStep(0.0, 0.005)
    assert good.get("y") == [2.0]


def test_fixed_parameter_cannot_be_set_after_initialisation(toy_fmus, load_fmu):
    fmu = load_fmu(toy_fmus["ToyGain"], "fixed")
    fmu.slave.exitInitializationMode()
    fmu.set(gain=5.0)  # tunable: fine
    fmu.set(mass=2.0)  # fixed: refused, instance marked failed
    assert "parameter 'mass' has variability 'fixed'" in fmu.text(FMI_ERROR)
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.0, 0.005)


def test_two_instances_do_not_share_state(toy_fmus, load_fmu):
    a = load_fmu(toy_fmus["ToyGain"], "a", u=1.0, gain=2.0)
    b = load_fmu(toy_fmus["ToyGain"], "b", u=5.0, gain=3.0)
    a.slave.exitInitializationMode()
    b.slave.exitInitializationMode()
    for k in range(3):
        a.slave.doStep(k * 0.005, 0.005)
    b.slave.doStep(0.0, 0.005)
    assert a.get("y", "count") == [2.0, 3.0]
    assert b.get("y", "count") == [15.0, 1.0]
    a.set(u=10.0)
    assert b.get("y") == [15.0]


def test_many_instantiations_and_failures_in_one_process(toy_fmus):
    """Regression for pythonfmu 0.7.0's reference-count bugs (loader globals, error path): runs in
    a subprocess because a regression would crash the interpreter. Also checks that the FMU uses
    its own bundled copy of uavcosim_fmus."""
    code = textwrap.dedent(f"""
        import sys, fmpy
        from fmpy.fmi2 import FMU2Slave
        path = {str(toy_fmus['ToyGain'])!r}
        md = fmpy.read_model_description(path); unzipdir = fmpy.extract(path)
        vr = {{v.name: v.valueReference for v in md.modelVariables}}
        for i in range(30):
            s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="ToyGain", instanceName=f"i{{i}}")
            s.instantiate(loggingOn=False); s.setupExperiment(startTime=0); s.enterInitializationMode()
            s.setReal([vr["mass"]], [-1.0 if i % 3 == 0 else 1.0])
            s.setReal([vr["fail_at"]], [0.0 if i % 3 == 1 else -1.0])
            try:
                s.exitInitializationMode()
                s.doStep(0.0, 0.005)
            except Exception:
                pass
            s.terminate(); s.freeInstance()
        print(sys.modules[{build.read_build_info(toy_fmus['ToyGain'])['package']!r}].__file__)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"/resources/{build.read_build_info(toy_fmus['ToyGain'])['package']}/__init__.py" in proc.stdout


# ------------------------------------------------------------------ command line
def test_cmd_build_reports_up_to_date(built_fmus, capsys):
    from uavcosim import cmd_build

    parser = argparse.ArgumentParser()
    cmd_build.add_arguments(parser)
    out_dir = next(iter(built_fmus.values())).parent
    assert cmd_build.run(parser.parse_args(["--out", str(out_dir), "--no-thirdparty"])) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(build.COMPONENTS)
    for line, ident in zip(lines, build.COMPONENTS):
        assert line.split()[:4] == [ident, "up", "to", "date"] and str(built_fmus[ident]) in line


def test_cmd_build_error_is_a_user_message(tmp_path, monkeypatch):
    from uavcosim import cmd_build
    from uavcosim.errors import UavcosimError

    monkeypatch.setattr(build, "COMPONENTS", {"Nope": "uavcosim_fmus.components.nope:Nope"})
    parser = argparse.ArgumentParser()
    cmd_build.add_arguments(parser)
    with pytest.raises(UavcosimError, match="uavcosim_fmus.components.nope"):
        cmd_build.run(parser.parse_args(["--out", str(tmp_path)]))


# ------------------------------------------------------------------ interface document
def test_interface_document_renders_toy(toy_fmus):
    text = build.render_interfaces(toy_fmus)
    assert "## ToyGain" in text
    assert "| name | causality | variability | type | unit | start | range | description |" in text
    assert "| `gain` | parameter | tunable | Real | 1 | 2.0 |  | Gain from u to y |" in text
    assert "| `y` | output | continuous | Real | m/s |  |  | gain * u (+1 in mode 1) |" in text
    assert "- `y` <- `u`" in text
    assert build.render_interfaces(toy_fmus) == text  # deterministic


def test_checked_in_interface_document_is_current(built_fmus):
    doc = REPO / "docs" / "interfaces.md"
    expected = build.render_interfaces(built_fmus)
    assert doc.exists(), "run: python -m uavcosim_fmus.build --write-docs docs/interfaces.md"
    assert doc.read_text() == expected, (
        "docs/interfaces.md is out of date; run: python -m uavcosim_fmus.build --write-docs docs/interfaces.md")


def test_non_numeric_output_fails_the_instance_without_raising():
    from uavcosim_test_toy import ToyGain

    toy = ToyGain(instance_name="t")
    toy.exit_initialization_mode()
    vr = {v.name: v.value_reference for v in toy.variables()}
    toy.y = None
    values = toy.get_real([vr["count"], vr["y"]])
    assert values[0] == 0.0 and values[1] != values[1]  # NaN for the broken one
    assert toy.do_step(0.0, 0.005) is False
    assert "'y' holds None" in toy.log_queue[-1].msg or "'y' holds None" in toy.log_queue[-2].msg


def test_real_fmus_instantiate_and_step_from_their_own_bundle(built_fmus):
    """In a fresh interpreter (this one already imported uavcosim_fmus from the source tree),
    every component FMU loads its bundled package, initialises with its defaults and steps."""
    packages = {ident: build.read_build_info(path)["package"] for ident, path in built_fmus.items()}
    code = textwrap.dedent(f"""
        import sys, fmpy
        from fmpy.fmi2 import FMU2Slave
        for name, path in {json.dumps({k: str(v) for k, v in built_fmus.items()})}.items():
            md = fmpy.read_model_description(path)
            s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path), modelIdentifier=name, instanceName=name)
            s.instantiate(loggingOn=True); s.setupExperiment(startTime=0); s.enterInitializationMode()
            s.exitInitializationMode()
            for k in range(3):
                s.doStep(k * 0.005, 0.005)
            s.terminate(); s.freeInstance()
            print(sys.modules[{packages!r}[name]].__file__)
        print("uavcosim_fmus" in sys.modules, "pythonfmu" in sys.modules)
    """)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    lines = proc.stdout.splitlines()
    for line, (ident, pkg) in zip(lines, packages.items()):
        assert line.endswith(f"/resources/{pkg}/__init__.py"), (ident, line)
    assert lines[-1] == "False False"  # nothing was imported under a shared name
