"""Role contracts (orchestrator/roles/*.toml) and check_fmu_against_role / check_fmu.

The bad FMUs are copies of the Simulink-style C FMU (thirdparty/simulink_pd) with one edit to
their modelDescription.xml or file list each; each must be flagged for exactly that problem.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from types import SimpleNamespace

import pytest
from fmpy import read_model_description

from uavcosim.errors import InputError
from uavcosim.fmi.units import compare_units, parse_unit
from uavcosim.roles import (
    available_roles,
    check_fmu,
    check_fmu_against_role,
    load_role,
    suggest_names,
)

REPO = Path(__file__).resolve().parents[2]
SO = "binaries/linux64/PositionPD_slx.so"

# role name -> FMU name for PositionPD_slx playing position_controller
C_MAP = {
    **{f"{a}_ref": f"ref.pos[{i}]" for i, a in enumerate("xyz", 1)},
    **{f"v{a}_ref": f"ref.vel[{i}]" for i, a in enumerate("xyz", 1)},
    **{f"a{a}_ref": f"ref.acc[{i}]" for i, a in enumerate("xyz", 1)},
    "psi_cmd": "ref.psi",
    **{a: f"meas.pos[{i}]" for i, a in enumerate("xyz", 1)},
    **{f"v{a}": f"meas.vel[{i}]" for i, a in enumerate("xyz", 1)},
    **{a: f"meas.att[{i}]" for i, a in enumerate(("phi", "theta", "psi"), 1)},
    "thrust": "cmd.thrust",
    **{a: f"cmd.att_ref[{i}]" for i, a in enumerate(("phi_ref", "theta_ref", "psi_ref"), 1)},
}
C_UNITS = {fmu: load_role("position_controller").variable(r).unit for r, fmu in C_MAP.items()}


@pytest.fixture
def variant(c_fmu, tmp_path):
    """variant(edit_xml=None, drop=(), add={}) -> path of an edited copy of the C FMU."""
    counter = iter(range(1000))

    def make(edit_xml=None, drop=(), add=None):
        out = tmp_path / f"variant{next(counter)}.fmu"
        with zipfile.ZipFile(c_fmu) as src, zipfile.ZipFile(out, "w") as dst:
            for name in src.namelist():
                if name in drop:
                    continue
                data = src.read(name)
                if name == "modelDescription.xml" and edit_xml:
                    text = data.decode()
                    edited = edit_xml(text)
                    assert edited != text, "the edit did not change modelDescription.xml"
                    data = edited.encode()
                dst.writestr(name, data)
            for name, data in (add or {}).items():
                dst.writestr(name, data)
        return out

    return make


def replace(old, new):
    return lambda text: text.replace(old, new, 1) if old in text else text


def kinds(problems, severity=None):
    return sorted(p.kind for p in problems if severity is None or p.severity == severity)


# ---------------------------------------------------------------------------------------------
# roles as data


def test_roles_are_the_declared_contracts():
    assert available_roles() == ["attitude_controller", "motor_mixer", "plant", "position_controller", "state_estimator",
                                 "trajectory"]
    plant = load_role("plant")
    assert [(v.name, v.unit) for v in plant.inputs] == [
        ("thrust", "N"), ("tau_p", "N.m"), ("tau_q", "N.m"), ("tau_r", "N.m")]
    assert [v.name for v in plant.outputs] == [
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r", "Omega", "f1", "f2", "f3", "f4"]
    traj = load_role("trajectory")
    assert traj.inputs == ()
    assert {v.name: v.unit for v in traj.outputs}["az_ref"] == "m/s2"
    pc = load_role("position_controller")
    assert [v.name for v in pc.inputs][9] == "psi_cmd" and len(pc.inputs) == 19
    assert [(v.name, v.unit) for v in pc.outputs] == [
        ("thrust", "N"), ("phi_ref", "rad"), ("theta_ref", "rad"), ("psi_ref", "rad")]
    att = load_role("attitude_controller")
    assert [v.name for v in att.inputs] == ["phi_ref", "theta_ref", "psi_ref", "phi", "theta", "psi",
                                            "p", "q", "r", "Omega", "saturated"]
    # the mixer's saturation report is optional: a controller without it (today's third-party ones) still fits
    assert [v.name for v in att.inputs if v.optional] == ["saturated"]
    optional = {v.name: v.unit for v in att.outputs if v.optional}
    assert optional == {"I_R_hat": "kg.m2", "I_R_eff": "kg.m2", "k_r_hat": "N.m.s", "k_r_eff": "N.m.s",
                        "delta_hat": "rad/s2", "delta_eff": "rad/s2"}
    assert all(not v.optional for v in att.outputs if v.name not in optional)


def test_unknown_role_is_an_input_error():
    with pytest.raises(InputError, match="known roles: attitude_controller"):
        load_role("gimbal")
    with pytest.raises(InputError):
        load_role("../plant")


# ---------------------------------------------------------------------------------------------
# units and names


@pytest.mark.parametrize("have,want,ok", [
    ("N.m", "N.m", True),
    ("kg.m2/s2", "N.m", True),
    ("m.s-2", "m/s2", True),
    ("1/s", "rad/s", False),
    ("m/s", "m/s2", False),
    ("deg", "rad", False),
    ("furlong", "m", False),
])
def test_compare_units(have, want, ok):
    assert (compare_units(have, want) is None) is ok


def test_parse_unit():
    f, d = parse_unit("deg/s")
    assert f == pytest.approx(0.017453292519943295)
    assert parse_unit("N.m.s") == parse_unit("kg.m2/s")
    assert parse_unit("m//s") is None


def test_suggest_names():
    names = ["cmd.thrust", "Tau_P", "meas.att[1]", "xref", "ref.psi"]
    assert suggest_names("thrust", names) == ["cmd.thrust"]
    assert suggest_names("tau_p", names) == ["Tau_P"]
    assert suggest_names("x_ref", names) == ["xref"]
    assert suggest_names("phi", names) == []  # meas.att[1] is phi only by position: not guessable


# ---------------------------------------------------------------------------------------------
# the C FMU as position_controller


def test_c_fmu_with_full_map_has_only_no_unit_warnings(c_fmu):
    problems = check_fmu(c_fmu, "position_controller", mapping=C_MAP)
    assert kinds(problems) == ["no-unit"] * 23
    assert all(p.severity == "warning" for p in problems)
    thrust = next(p for p in problems if p.variable == "thrust")
    assert "cmd.thrust" in thrust.message and 'units = { "cmd.thrust" = "N" }' in thrust.message


def test_c_fmu_with_full_map_and_units_has_no_problems(c_fmu):
    assert check_fmu(c_fmu, "position_controller", mapping=C_MAP, units=C_UNITS) == []


def test_c_fmu_without_map_reports_missing_and_extra_with_suggestions(c_fmu):
    md = read_model_description(str(c_fmu))
    problems = check_fmu_against_role(md, "position_controller")
    missing = {p.variable: p for p in problems if p.kind == "missing"}
    assert set(missing) == set(C_MAP) and all(p.severity == "error" for p in missing.values())
    assert missing["thrust"].suggestion == "cmd.thrust"
    # by meaning (causality, unit, description), not spelling alone: the measured yaw is meas.att[3]
    # ("measured yaw psi"), never ref.psi ("desired yaw angle psi_d"), which is psi_cmd's
    assert missing["psi"].suggestion == "meas.att[3]" and missing["psi_cmd"].suggestion == "ref.psi"
    assert {k: p.suggestion for k, p in missing.items()} == C_MAP  # the whole ready-to-paste table is right
    extra = {p.fmu_variable for p in problems if p.kind == "extra"}
    assert extra == set(C_MAP.values())
    assert all(p.severity == "warning" for p in problems if p.kind == "extra")


# ---------------------------------------------------------------------------------------------
# purpose-built bad FMUs: one problem each (baseline: full map + units -> no problems)


def only(problems, kind, severity):
    assert [(p.kind, p.severity) for p in problems] == [(kind, severity)], [str(p) for p in problems]
    return problems[0]


def test_missing_variable(variant):
    fmu = variant(replace('name="ref.psi"', 'name="ref.yaw"'))
    units = {**C_UNITS, "ref.yaw": "rad"}
    mapping = {k: v for k, v in C_MAP.items() if k != "psi_cmd"}
    problems = check_fmu(fmu, "position_controller", mapping=mapping, units=units)
    errors = [p for p in problems if p.severity == "error"]
    assert [(p.kind, p.variable) for p in errors] == [("missing", "psi_cmd")]
    # ... and the unmapped FMU input shows up as extra
    assert [(p.kind, p.fmu_variable) for p in problems if p.severity == "warning"] == [("extra", "ref.yaw")]


def test_mapping_to_a_name_the_fmu_lacks(variant):
    fmu = variant(replace('name="ref.psi"', 'name="ref.yaw"'))
    problems = check_fmu(fmu, "position_controller", mapping=C_MAP, units={**C_UNITS, "ref.yaw": "rad"})
    errors = [p for p in problems if p.severity == "error"]
    assert [(p.kind, p.variable, p.fmu_variable) for p in errors] == [("mapping", "psi_cmd", "ref.psi")]


def test_extra_input(variant):
    extra = ('    <ScalarVariable name="ref.jerk[1]" valueReference="99" causality="input" variability="continuous">\n'
             '      <Real start="0"/>\n    </ScalarVariable>\n  </ModelVariables>')
    fmu = variant(replace("  </ModelVariables>", extra))
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "extra", "warning")
    assert p.fmu_variable == "ref.jerk[1]" and "start value" in p.message


UNIT_DEFS = ('  <UnitDefinitions>\n    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>\n'
             '    <Unit name="rad"><BaseUnit rad="1"/></Unit>\n    <Unit name="m"><BaseUnit m="1"/></Unit>\n'
             '  </UnitDefinitions>\n  <LogCategories>')


def with_unit(var, unit):
    def edit(text):
        text = text.replace("  <LogCategories>", UNIT_DEFS, 1)
        head, rest = text.split(f'name="{var}"', 1)
        real_at = rest.index("<Real ")
        return head + f'name="{var}"' + rest[:real_at] + f'<Real unit="{unit}" ' + rest[real_at + len("<Real "):]
    return edit


def test_declared_unit_that_matches_needs_no_scenario_unit(variant):
    fmu = variant(with_unit("meas.att[1]", "rad"))
    units = {k: v for k, v in C_UNITS.items() if k != "meas.att[1]"}
    assert check_fmu(fmu, "position_controller", mapping=C_MAP, units=units) == []


def test_unit_needing_a_factor(variant):
    fmu = variant(with_unit("meas.att[1]", "deg"))
    units = {k: v for k, v in C_UNITS.items() if k != "meas.att[1]"}
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=units), "unit", "error")
    assert p.variable == "phi" and "'deg' is not 'rad'" in p.message


def test_unit_of_another_dimension(variant):
    fmu = variant(with_unit("meas.att[1]", "m"))
    units = {k: v for k, v in C_UNITS.items() if k != "meas.att[1]"}
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=units), "unit", "error")
    assert "different dimension" in p.message


def test_scenario_unit_contradicting_the_fmu(variant):
    fmu = variant(with_unit("meas.att[1]", "rad"))
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units={**C_UNITS, "meas.att[1]": "m"}),
             "unit", "error")
    assert "contradicts" in p.message


def test_scenario_unit_that_is_wrong_for_the_role(c_fmu):
    p = only(check_fmu(c_fmu, "position_controller", mapping=C_MAP, units={**C_UNITS, "cmd.thrust": "kg"}),
             "unit", "error")
    assert p.variable == "thrust"


def test_causality_mismatch(variant):
    fmu = variant(replace('name="meas.att[1]" valueReference="17" description="measured roll phi" '
                          'causality="input" variability="continuous"',
                          'name="meas.att[1]" valueReference="17" description="measured roll phi" '
                          'causality="parameter" variability="tunable"'))
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "causality", "error")
    assert p.variable == "phi" and "'parameter'" in p.message


def test_type_mismatch(variant):
    def edit(text):
        head, rest = text.split('name="meas.att[1]"', 1)
        rest = rest.replace('variability="continuous">\n      <Real start="0"/>',
                            'variability="discrete">\n      <Integer start="0"/>', 1)
        return head + 'name="meas.att[1]"' + rest
    fmu = variant(edit)
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "type", "error")
    assert "Integer" in p.message


def test_duplicate_mapping_target(c_fmu):
    problems = check_fmu(c_fmu, "position_controller", mapping={**C_MAP, "psi": "ref.psi"}, units=C_UNITS)
    errors = [(p.kind, p.severity) for p in problems if p.severity == "error"]
    assert errors == [("mapping", "error")]
    # meas.att[3] is now unused
    assert [(p.kind, p.fmu_variable) for p in problems if p.severity == "warning"] == [("extra", "meas.att[3]")]


def test_mapping_key_not_in_role(c_fmu):
    p = only(check_fmu(c_fmu, "position_controller", mapping={**C_MAP, "yaw": "ref.psi"}, units=C_UNITS),
             "mapping", "error")
    assert "'yaw' is not a variable of role" in p.message


@pytest.mark.parametrize("macro,expect", [
    (0.005, None),
    (0.001, ("step", "warning")),    # 0.005 = 5 x 0.001: multi-rate
    (0.0025, ("step", "warning")),   # 2 x
    (0.002, ("step", "error")),      # 2.5 x
    (0.01, ("step", "error")),       # FMU step shorter than the macro step
])
def test_fixed_step_against_macro_step(c_fmu, macro, expect):
    problems = check_fmu(c_fmu, "position_controller", mapping=C_MAP, units=C_UNITS, macro_step=macro)
    assert [(p.kind, p.severity) for p in problems] == ([expect] if expect else [])


def test_fixed_step_not_a_multiple(variant):
    fmu = variant(replace('stepSize="0.005"', 'stepSize="0.0075"'))
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "step", "error")
    assert "0.0075" in p.message


def test_variable_step_fmu_fits_any_macro_step(variant):
    fmu = variant(replace('canHandleVariableCommunicationStepSize="false"',
                          'canHandleVariableCommunicationStepSize="true"'))
    assert check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS, macro_step=0.002) == []


def test_fixed_step_without_default_experiment_step(variant):
    fmu = variant(replace(' stepSize="0.005"', ""))
    only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "step", "warning")


def test_once_per_process(variant):
    fmu = variant(replace('canBeInstantiatedOnlyOncePerProcess="false"', 'canBeInstantiatedOnlyOncePerProcess="true"'))
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "once-per-process", "warning")
    assert "two instances" in p.message and 'isolation = "process"' in p.message  # the way that works


def test_needs_execution_tool(variant):
    fmu = variant(replace('needsExecutionTool="false"', 'needsExecutionTool="true"'))
    only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "execution-tool", "warning")


def test_no_binary_for_this_platform(variant, c_fmu):
    with zipfile.ZipFile(c_fmu) as zf:
        so = zf.read(SO)
    fmu = variant(drop=(SO,), add={"binaries/win64/PositionPD_slx.dll": so})
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "binary", "error")
    assert SO in p.message and "win64" in p.message


def test_sources_instead_of_binary(variant):
    src = (REPO / "thirdparty/simulink_pd/PositionPD_slx.c").read_bytes()
    fmu = variant(replace('providesDirectionalDerivative="false"/>',
                          'providesDirectionalDerivative="false">\n    <SourceFiles><File name="PositionPD_slx.c"/>'
                          '</SourceFiles>\n  </CoSimulation>'),
                  drop=(SO,), add={"sources/PositionPD_slx.c": src})
    p = only(check_fmu(fmu, "position_controller", mapping=C_MAP, units=C_UNITS), "binary", "warning")
    assert "sources" in p.message


def test_model_exchange_only_is_an_error():
    md = SimpleNamespace(modelVariables=[], coSimulation=None, fmiVersion="2.0", defaultExperiment=None,
                         unitDefinitions=[])
    problems = check_fmu_against_role(md, "trajectory")
    assert ("interface", "error") in [(p.kind, p.severity) for p in problems]


def test_optional_outputs_may_be_absent_or_present():
    def var(name, causality, unit):
        return SimpleNamespace(name=name, causality=causality, type="Real", unit=unit, declaredType=None)
    role = load_role("attitude_controller")
    base = [var(v.name, v.causality, v.unit) for v in role.variables if not v.optional]
    cs = SimpleNamespace(canHandleVariableCommunicationStepSize=True, canBeInstantiatedOnlyOncePerProcess=False,
                         needsExecutionTool=False, modelIdentifier="A")
    md = SimpleNamespace(modelVariables=base, coSimulation=cs, fmiVersion="2.0", defaultExperiment=None,
                         unitDefinitions=[])
    assert check_fmu_against_role(md, role) == []
    md.modelVariables = base + [var("I_R_hat", "output", "kg.m2"), var("delta_hat", "output", "1/s")]
    p = only(check_fmu_against_role(md, role), "unit", "error")
    assert p.variable == "delta_hat"
