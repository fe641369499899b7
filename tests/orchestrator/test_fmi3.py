"""FMI 3.0 Co-Simulation components beside FMI 2.0 ones (issue 11), with the C FMUs of the test
zoo (thirdparty/testfmus) between our small pythonfmu test FMUs: every FMI 3.0 type crossing a
connection to and from an FMI 2.0 component, the refused capabilities (event mode, early
return), a failing fmi3DoStep, terminateSimulation, validate's findings and the commands."""
from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from uavcosim import api
from uavcosim.cli import main
from uavcosim.engine import Execution
from uavcosim.errors import InputError
from uavcosim.system import load_system

REPO = Path(__file__).resolve().parents[2]
INT_TYPES = ("i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64")
ZOO = ("Passthrough3", "TorquePass3", "EventMode3", "EarlyReturn3", "OncePerProcess3", "Terminate3")


def _module(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def zoo3(tmp_path_factory) -> dict[str, Path]:
    """The FMI 3.0 zoo FMUs and the FMI 3.0 PD twin, compiled once (no C compiler: the tests fail)."""
    out = tmp_path_factory.mktemp("zoo3")
    build = _module(REPO / "thirdparty/testfmus/build.py", "uavcosim_testfmus_build_fmi3")
    fmus = {name: build.BUILDERS[name](out) for name in ZOO}
    fmus["PositionPD_slx3"] = _module(REPO / "thirdparty/fmi3_pd/build.py", "uavcosim_fmi3_pd_build_t").build_positionpd_slx3(out)
    return fmus


@pytest.fixture
def scenario(write_scenario, zoo3):
    def _write(text: str, name: str = "s.toml") -> Path:
        for k, v in zoo3.items():
            text = text.replace("{" + k + "}", str(v))
        return write_scenario(text, name)

    return _write


def run(path, out=None, overrides=()):
    return Execution(load_system(api.load_scenario(path, overrides=overrides)), out).run()


def messages(path, **kw) -> list[str]:
    return [f"{p.severity}: {p.message}" for p in api.validate(path, **kw)]


# every FMI 3.0 type between FMI 2.0 components: Real -> Float64/Float32 -> Real,
# Integer -> Int8..UInt64 -> Integer, Boolean -> Boolean -> Boolean
TYPES_SCENARIO = """
connections = [
    "src.y -> p3.f64_in", "src.y -> p3.f32_in", "p3.f64_out -> cf.u", "p3.f32_out -> cg.u",
    "a.odd -> p3.bool_in",
""" + "".join(f'    "a.n -> p3.{t}_in", "p3.{t}_out -> b_{t}.m", "p3.bool_out -> b_{t}.flag",\n' for t in INT_TYPES) + """]
[simulation]
stop_time = 0.05
step = 0.005
[components.src]
fmu = "{Source}"
parameters = { y0 = 0.1 }
[components.a]
fmu = "{IntBool}"
[components.p3]
fmu = "{Passthrough3}"
[components.cf]
fmu = "{Copy}"
[components.cg]
fmu = "{Copy}"
""" + "".join(f'[components.b_{t}]\nfmu = "{{IntBool}}"\n' for t in INT_TYPES) + """
[record]
add = ["p3.f32_in", "p3.f64_in"]
"""


def test_every_fmi3_type_crosses_to_and_from_fmi2_components(scenario):
    path = scenario(TYPES_SCENARIO)
    found = messages(path)
    assert not [m for m in found if m.startswith("error")], found
    # what validate states: the Float32 rounding, and the integer ranges that do not fit
    assert any("'src.y' is Real, 'p3.f32_in' is Float32" in m and "rounded to the nearest float32" in m for m in found), found
    for src, dst in (("a.n", "p3.i8_in"), ("a.n", "p3.u64_in"), ("p3.u32_out", "b_u32.m"), ("p3.i64_out", "b_i64.m")):
        assert any(f"'{src}' is" in m and f"'{dst}' is" in m and "checked at run time" in m for m in found), (src, dst, found)
    assert not any("'p3.i16_out'" in m for m in found)  # Int16 fits fmi2Integer: nothing to say

    r = run(path)
    assert r.status == "complete", r.message
    assert len(r.column("time")) == 11

    def col(name):  # the last row (t_stop) holds inputs as last set, the state at t_stop: leave it out
        return r.column(name)[:-1]

    sent = col("src.y")
    assert list(sent[:3]) == [0.1, 1.1, 2.1]
    assert np.array_equal(col("p3.f64_in"), sent) and np.array_equal(col("p3.f64_out"), sent)
    assert np.array_equal(col("cf.y"), sent)
    f32 = sent.astype(np.float32).astype(np.float64)  # Float32: the stated rounding, exactly
    assert not np.array_equal(f32, sent)
    assert np.array_equal(col("p3.f32_out"), f32) and np.array_equal(col("cg.y"), f32)
    n, odd = col("a.n"), col("a.odd")
    assert list(n[:4]) == [1, 2, 3, 4] and np.array_equal(col("p3.bool_out"), odd)
    for t in INT_TYPES:
        assert np.array_equal(col(f"p3.{t}_out"), n), t
        # the FMI 2.0 consumer computed with them: echo = m + 10 * flag
        assert np.array_equal(col(f"b_{t}.echo")[1:], (n + 10 * odd)[1:]), t


def test_an_integer_value_out_of_the_destination_range_fails_the_run(scenario, tmp_path):
    path = scenario("""
    connections = ["a.n -> p3.i8_in"]
    [simulation]
    stop_time = 1.0
    step = 0.005
    [components.a]
    fmu = "{IntBool}"
    [components.p3]
    fmu = "{Passthrough3}"
    """)
    r = run(path, tmp_path / "out")
    assert r.status == "failed"
    assert "connection 'a.n -> p3.i8_in': value 128 at t = 0.635 s is outside the range of p3.i8_in (Int8: [-128, 127])" in r.message
    assert r.steps_done == 127 and len(r.data) == 127
    assert r.column("p3.i8_out")[-1] == 127  # every row before the failure kept


def src_p3(scenario, connections: list[str], more: str = "") -> Path:
    """A Source ``src`` and a Passthrough3 ``p3`` (then ``more``: p3's keys or further tables), 10 steps."""
    return scenario(f"connections = {json.dumps(connections)}\n[simulation]\nstop_time = 0.05\nstep = 0.005\n"
                    '[components.src]\nfmu = "{Source}"\n[components.p3]\nfmu = "{Passthrough3}"\n' + more)


def test_a_value_of_the_wrong_kind_is_refused_by_validate(scenario):
    path = src_p3(scenario, ["src.y -> p3.i8_in", "a.odd -> p3.f64_in"], '[components.a]\nfmu = "{IntBool}"\n')
    found = messages(path)
    assert any("type mismatch: 'src.y' is Real, 'p3.i8_in' is Int8: Real cannot drive Int8" in m for m in found), found
    assert any("type mismatch: 'a.odd' is Boolean, 'p3.f64_in' is Float64" in m for m in found), found


TORQUE = """
connections = ["src.y -> {name}.tau_p_in", "src.y -> {name}.tau_q_in", "src.y -> {name}.tau_r_in"]
[simulation]
stop_time = 0.05
step = 0.005
[components.src]
fmu = "{Source}"
[components.{name}]
fmu = "{{fmu}}"
"""


def torque(scenario, fmu: str, name: str, params: str = "") -> Path:
    text = TORQUE.replace("{name}", name).replace("{{fmu}}", "{" + fmu + "}")
    return scenario(text + (f"parameters = {{ {params} }}\n" if params else ""))


def test_an_fmu_that_requires_event_mode_is_refused_naming_the_capability(scenario):
    path = torque(scenario, "EventMode3", "ev")
    assert any("hasEventMode" in m and m.startswith("warning") for m in messages(path))
    r = run(path)
    assert r.status == "failed" and r.steps_done == 0
    assert "component 'ev'" in r.message and "fmi3InstantiateCoSimulation" in r.message
    assert "requires event mode" in r.message  # the FMU's own log, routed to this instance
    assert 'declares hasEventMode="true"; uavcosim does not use event mode' in r.message


def test_an_fmu_that_returns_early_although_not_allowed_fails_the_run(scenario, tmp_path):
    path = torque(scenario, "EarlyReturn3", "er", "early_at = 0.02, ignore_permission = true")
    r = run(path, tmp_path / "out")
    assert r.status == "failed", r.message
    assert "component 'er'" in r.message and "returned early (earlyReturn = true, lastSuccessfulTime = 0.0225 s)" in r.message
    assert "earlyReturnAllowed = false" in r.message
    assert r.steps_done == 4 and len(r.data) == 4
    # told that early return is not allowed, the same FMU completes full steps
    r = run(torque(scenario, "EarlyReturn3", "er", "early_at = 0.02"))
    assert r.status == "complete", r.message


def test_a_failing_fmi3_do_step_fails_the_run_with_the_fmus_message_and_keeps_the_rows(scenario, tmp_path):
    path = src_p3(scenario, ["src.y -> p3.f64_in", "src.y -> other.f64_in"],
                  'parameters = { fail_at = 0.02 }\n[components.other]\nfmu = "{Passthrough3}"\nparameters = { fail_at = 0.03 }\n')
    out = tmp_path / "out"
    r = run(path, out)
    assert r.status == "failed"
    assert "component 'p3' (Passthrough3.fmu): fmi3DoStep(t = 0.02, h = 0.005) failed with status 3 (error) at t = 0.02 s" in r.message
    assert "p3: fmi3DoStep: deliberate error at t = 0.02" in r.message
    assert "other" not in r.message  # each instance's log reaches its own logger only
    with open(out / "results.csv") as f:
        rows = [row for row in csv.reader(f) if row and not row[0].startswith("#")]
    assert [float(row[0]) for row in rows[1:]] == [0.0, 0.005, 0.01, 0.015]


def test_the_warning_summary_of_an_fmi3_component_names_fmi3warning(scenario, monkeypatch):
    from uavcosim.fmi import instance3

    init = instance3.Instance3.__init__

    def warns(self, cm, logging_on=True):  # every fmi3DoStep answers fmi3Warning (1) after doing the step
        init(self, cm, logging_on)
        real = self.bare_do_step
        self.bare_do_step = lambda *args: real(*args) or 1

    monkeypatch.setattr(instance3.Instance3, "__init__", warns)
    r = run(src_p3(scenario, ["src.y -> p3.f64_in"]))
    assert r.status == "complete"
    assert any(w.startswith("component 'p3': 10 FMI call(s) returned fmi3Warning") for w in r.warnings), r.warnings


def test_terminate_simulation_ends_the_run_as_terminated_with_exit_0(scenario, tmp_path, capsys):
    path = torque(scenario, "Terminate3", "term", "T = 0.02")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "terminated"
    assert "component 'term' (Terminate3.fmu) ended the simulation" in doc["message"]
    assert "fmi3DoStep(t = 0.02, h = 0.005) returned terminateSimulation = true; the run ends at t = 0.025 s" in doc["message"]
    with open(out / "results.csv") as f:
        rows = [row for row in csv.reader(f) if row and not row[0].startswith("#")]
    # the one convention of errors.Terminated (FMI 2.0 too): every row up to t_k, then the row at the
    # time the component reached (its step is complete: t_k + h), as fmpy keeps it
    assert [float(row[0]) for row in rows[1:]] == [0.0, 0.005, 0.01, 0.015, 0.02, 0.025]
    assert doc["simulated_time_s"] == 0.025
    assert not (out / "INCOMPLETE").exists()  # a normal end
    assert "terminated" in capsys.readouterr().out


def test_validate_suggests_the_fmi3_variable_meant_and_explains_arrays(scenario):
    path = src_p3(scenario, ["src.y -> p3.f64_inn", "src.y -> p3.f64_array_in[4]"], '[record]\nadd = ["p3.f64_array_out"]\n')
    found = messages(path)
    assert any("connections[0]" in m and "has no input 'f64_inn' (did you mean 'f64_in' or" in m for m in found), found
    assert any("connections[1]" in m and "variable 'f64_array_in' is an array (Float64[3]); address its elements, "
               "'f64_array_in[1]' .. 'f64_array_in[3]' (1-based), not the array (no element 'f64_array_in[4]')" in m for m in found), found
    assert any("record.add[0]" in m and "'f64_array_out' is an array (Float64[3]); address its elements" in m for m in found), found
    assert main(["validate", str(path)]) == 2


def test_array_elements_are_addressable_in_connections_faults_records_and_set(scenario):
    # element 2 driven (through a gain fault), element 3 set from the command line, element 1 at its start value
    path = src_p3(scenario, ["src.y -> p3.f64_array_in[2]"],
                  '[[faults]]\ntype = "gain"\ntarget = "src.y -> p3.f64_array_in[2]"\nk = 2.0\n'
                  '[record]\nvariables = ["src.y", "p3.f64_array_in[2]", "p3.f64_array_out[1]", "p3.f64_array_out[3]"]\n'
                  'add = ["p3.f64_array_out[2]"]\n')
    r = run(path, overrides=["p3.f64_array_in[3]=7.5"])
    assert r.status == "complete", r.message
    y = r.column("src.y")[:-1]
    assert list(y[:3]) == [0.0, 1.0, 2.0]
    assert np.array_equal(r.column("p3.f64_array_in[2]")[:-1], 2 * y)
    assert np.array_equal(r.column("p3.f64_array_out[2]")[:-1], 2 * y)  # the whole array crossed the FMU
    assert set(r.column("p3.f64_array_out[1]")) == {0.0} and set(r.column("p3.f64_array_out[3]")) == {7.5}


def test_string_binary_and_integer_parameters_set_from_the_command_line(scenario):
    path = scenario("""
    [simulation]
    stop_time = 0.01
    divergence_bound = 1e30  # the integer outputs are large on purpose
    [components.p3]
    fmu = "{Passthrough3}"
    """)
    r = run(path, overrides=['p3.label="hello"', 'p3.blob="ff01"', "p3.i8_in=-5", "p3.u64_in=18446744073709551615"])
    assert r.status == "complete", r.message
    assert [r.column(f"p3.{v}")[-1] for v in ("label_length", "blob_length", "blob_sum", "i8_out")] == [5, 2, 256, -5]
    assert r.column("p3.u64_out")[-1] == 2.0**64  # beyond 2**53 the float64 columns round (stated in the docs)
    text = "\n".join(messages(path, overrides=['p3.blob="zz"', "p3.i8_in=300"]))
    assert "'blob' is of type Binary (hexadecimal text" in text and "'i8_in' is of type Int8 in [-128, 127], got 300" in text


def test_once_per_process_and_fixed_internal_step_are_checked_before_running(scenario, zoo3):
    path = scenario(TORQUE.replace("{name}", "one").replace("{{fmu}}", "{OncePerProcess3}")
                    + '[components.two]\nfmu = "{OncePerProcess3}"\n')
    assert any('declares canBeInstantiatedOnlyOncePerProcess="true"' in m for m in messages(path))
    pd = scenario('[simulation]\nstop_time = 0.05\nstep = 0.0025\n[components.pd]\nfmu = "{PositionPD_slx3}"\n', "pd.toml")
    assert any("fixedInternalStepSize 0.005 s" in m and "0.0025 s is not a multiple" in m for m in messages(pd))


def test_info_check_and_export_ssp_accept_or_explain_fmi3(scenario, zoo3, tmp_path):
    text = api.describe_fmu(zoo3["PositionPD_slx3"])
    assert "(FMI 3.0," in text and "fixedInternalStepSize=0.005" in text and "hasEventMode=false" in text
    assert "Float64[3]" in api.describe_fmu(zoo3["Passthrough3"])
    import tomllib

    swap = tomllib.loads((REPO / "scenarios/thirdparty/cas_nominal_simulink_pd.toml").read_text())["components"]["position"]
    problems = api.check_role(zoo3["PositionPD_slx3"], "position_controller", mapping=swap["variables"], units=swap["units"])
    assert [p for p in problems if p.severity == "error"] == []
    array = api.check_role(zoo3["Passthrough3"], "position_controller", mapping={"phi": "f64_array_in"})
    assert any("is an array (Float64[3]); expected a scalar" in p.message for p in array if p.severity == "error")
    path = torque(scenario, "TorquePass3", "tq")
    with pytest.raises(InputError, match="TorquePass3.fmu is an FMI 3.0 FMU; an SSP 1.0 package describes FMI 2.0 components"):
        api.export_ssp(path, tmp_path / "x.ssp")


def run_both(path, overrides=()):
    """The run in process and with every component isolated (``run --isolation process``)."""
    out = []
    for mode in ("none", "process"):
        sc = api.load_scenario(path, overrides=overrides)
        sc.force_isolation(mode)
        out.append(Execution(load_system(sc), None).run())
    return out


ISOLATED_CASES = {  # (scenario builder, overrides, expected status): every FMI 3.0 path of the engine
    "every type": (lambda sc: sc(TYPES_SCENARIO), (), "complete"),
    "array elements": (lambda sc: src_p3(sc, ["src.y -> p3.f64_array_in[2]"], '[[faults]]\ntype = "gain"\n'
                                         'target = "src.y -> p3.f64_array_in[2]"\nk = 2.0\n[record]\n'
                                         'add = ["p3.f64_array_out[1]", "p3.f64_array_out[2]", "p3.f64_array_out[3]"]\n'),
                       ["p3.f64_array_in[3]=7.5"], "complete"),
    "string, binary, 64-bit start values": (lambda sc: sc('[simulation]\nstop_time = 0.01\ndivergence_bound = 1e30\n'
                                                          '[components.p3]\nfmu = "{Passthrough3}"\n'),
                                            ['p3.label="hello"', 'p3.blob="ff01"', "p3.i8_in=-5", "p3.u64_in=18446744073709551615"],
                                            "complete"),
    "failing fmi3DoStep": (lambda sc: src_p3(sc, ["src.y -> p3.f64_in"], "parameters = { fail_at = 0.02 }\n"), (), "failed"),
    "integer out of range": (lambda sc: src_p3(sc, ["a.n -> p3.i8_in"], '[components.a]\nfmu = "{IntBool}"\n'),
                             ["simulation.stop_time=1.0"], "failed"),
    "terminateSimulation": (lambda sc: torque(sc, "Terminate3", "term", "T = 0.02"), (), "terminated"),
    "early return": (lambda sc: torque(sc, "EarlyReturn3", "er", "early_at = 0.02, ignore_permission = true"), (), "failed"),
    "event mode required": (lambda sc: torque(sc, "EventMode3", "ev"), (), "failed"),
    "PositionPD_slx3": (lambda sc: sc('[simulation]\nstop_time = 0.5\nstep = 0.005\n[components.pd]\nfmu = "{PositionPD_slx3}"\n'
                                      'start = { "ref.pos[3]" = 1.0, "meas.vel[3]" = -0.25 }\n'), (), "complete"),
}


@pytest.mark.parametrize("case", ISOLATED_CASES)
def test_an_isolated_fmi3_component_runs_as_in_process_bit_for_bit(scenario, case):
    build, overrides, status = ISOLATED_CASES[case]
    inproc, iso = run_both(build(scenario), overrides)
    assert inproc.status == iso.status == status, (inproc.message, iso.message)
    assert iso.message == inproc.message  # the same FMI 3.0 call names, time and FMU log
    assert iso.columns == inproc.columns and iso.steps_done == inproc.steps_done
    assert np.array_equal(iso.data, inproc.data)
    assert "fmi2" not in (iso.message or ""), iso.message  # FMI 3.0 calls are named as such


def test_once_per_process_fmi3_fmus_run_side_by_side_when_one_is_isolated(scenario):
    two = TORQUE.replace("{name}", "one").replace("{{fmu}}", "{OncePerProcess3}") + '[components.two]\nfmu = "{OncePerProcess3}"\n'
    assert any('declares canBeInstantiatedOnlyOncePerProcess="true"' in m for m in messages(scenario(two)))
    r = run(scenario(two + 'isolation = "process"\n', "iso.toml"))
    assert r.status == "complete", r.message
    assert r.steps_done == 10 and np.array_equal(r.column("one.tau_p")[:-1], r.column("src.y")[:-1])  # passed through
