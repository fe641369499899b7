"""FlightSafety FMU through fmpy: latched flags, motors cut, and a discard with a WARNING only."""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from _fmi import FMI_ERROR, FMI_WARNING, errors, model_description, start, step

H = 0.005
CALM = dict(x=0.0, y=0.0, vx=0.0, vy=0.0, vz=0.0, z_true=0.0, flow_vx=0.0, flow_vy=0.0)


def _safety(load_fmu, built_fmus, stop=0, **start_values):
    return start(load_fmu, built_fmus["FlightSafety"], "safety", integers={"stop_on_crash": stop}, **start_values)


@pytest.mark.parametrize("flag, at_bound, beyond", [
    (1, dict(x=-1.5), dict(x=-math.nextafter(1.5, 2.0))),
    (1, dict(y=1.5), dict(y=math.nextafter(1.5, 2.0))),
    (2, dict(vz=3.0), dict(vz=math.nextafter(3.0, 4.0))),
    (99, dict(flow_vy=6.0), dict(flow_vy=math.nextafter(6.0, 7.0))),
    (11, dict(z_true=2.4), dict(z_true=math.nextafter(2.4, 3.0))),  # the gazebo: the true position
    (12, dict(x_true=-1.5), dict(x_true=-math.nextafter(1.5, 2.0))),
    (13, dict(y_true=1.5), dict(y_true=math.nextafter(1.5, 2.0))),
])
def test_each_flag_trips_beyond_its_bound_and_latches(load_fmu, built_fmus, flag, at_bound, beyond):
    fmu = _safety(load_fmu, built_fmus)
    step(fmu, 0.0, H, **{**CALM, **at_bound})
    assert fmu.get("crash_flag", "motor_enable") == [0.0, 1.0]
    step(fmu, H, H, **beyond)
    assert fmu.get("crash_flag", "motor_enable") == [float(flag), 0.0]
    step(fmu, 2 * H, H, **CALM)  # back inside: still raised
    assert fmu.get("crash_flag", "motor_enable") == [float(flag), 0.0]


def test_floor_contact_counts_only_after_take_off(load_fmu, built_fmus):
    fmu = _safety(load_fmu, built_fmus)
    below = math.nextafter(0.0, -1.0)
    for k, z in enumerate([below, -0.01, 0.05, 0.1]):  # the start, at most the take-off height
        step(fmu, k * H, H, **{**CALM, "z_true": z})
        assert fmu.get("crash_flag") == [0.0]
    step(fmu, 4 * H, H, z_true=0.5)
    step(fmu, 5 * H, H, z_true=0.0)  # at the floor: no trip
    assert fmu.get("crash_flag") == [0.0]
    step(fmu, 6 * H, H, z_true=below)
    assert fmu.get("crash_flag", "motor_enable") == [3.0, 0.0]


def test_stop_on_crash_discards_with_a_warning_naming_flag_value_bound_and_time(load_fmu, built_fmus):
    fmu = _safety(load_fmu, built_fmus, stop=1)
    step(fmu, 0.0, H, **CALM)
    fmu.set(x=1.75)
    with pytest.raises(FMICallException) as exc:
        fmu.slave.doStep(0.125, H)
    assert exc.value.status == 2  # fmi2Discard
    assert errors(fmu) == []  # nothing at ERROR: the importer reads it as the FMU ending the run
    (line,) = [m[3] for m in fmu.messages if m[1] == FMI_WARNING]
    assert line == ("FlightSafety instance 'safety': crash flag 1 (geofence): |x| = 1.75 m > x_max = 1.5 m "
                    "at t = 0.125 s; stop_on_crash = 1: the run ends")
    assert fmu.slave.getBooleanStatus(3)  # fmi2Terminated (fmi2StatusKind 3)
    assert fmu.get("crash_flag", "motor_enable") == [1.0, 0.0]
    with pytest.raises(FMICallException):  # and it stays ended
        fmu.slave.doStep(0.13, H)
    assert not [m for m in fmu.messages if m[1] >= FMI_ERROR]


def test_fence_margin_and_no_check_at_initialisation(load_fmu, built_fmus):
    fmu = _safety(load_fmu, built_fmus, x=1.2, y=-0.1)
    assert fmu.get("crash_flag", "motor_enable", "fence_margin") == [0.0, 1.0, pytest.approx(0.3)]
    fmu2 = _safety(load_fmu, built_fmus, x=5.0)
    assert fmu2.get("crash_flag", "motor_enable") == [0.0, 1.0]  # flags are raised by steps only


def test_takeoff_height_below_the_floor_fails_initialisation(load_fmu, built_fmus):
    fmu = load_fmu(built_fmus["FlightSafety"], "bad", floor_z=0.2, takeoff_height=0.1)
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "parameter takeoff_height must be >= floor_z, got takeoff_height = 0.1, floor_z = 0.2" in fmu.text()


def test_interface(built_fmus):
    md = model_description(built_fmus["FlightSafety"])
    v = {x.name: x for x in md.modelVariables}
    assert [n for n, x in v.items() if x.causality == "input"] == ["x", "y", "vx", "vy", "vz", "z_true", "flow_vx", "flow_vy",
                                                                  "x_true", "y_true"]
    assert [n for n, x in v.items() if x.causality == "output"] == ["crash_flag", "motor_enable", "fence_margin"]
    assert {n: v[n].unit for n in ("x", "vz", "z_true", "flow_vx", "crash_flag", "motor_enable", "fence_margin")} == {
        "x": "m", "vz": "m/s", "z_true": "m", "flow_vx": "m/s", "crash_flag": "1", "motor_enable": "1", "fence_margin": "m"}
    assert v["stop_on_crash"].type == "Integer" and v["stop_on_crash"].start == "1"
    assert {n: float(v[n].start) for n in ("x_max", "y_max", "rate_max", "floor_z", "takeoff_height", "flow_error_max",
                                           "gazebo_half_x", "gazebo_half_y", "gazebo_height")} == {
        "x_max": 1.5, "y_max": 1.5, "rate_max": 3.0, "floor_z": 0.0, "takeoff_height": 0.1, "flow_error_max": 6.0,
        "gazebo_half_x": 1.5, "gazebo_half_y": 1.5, "gazebo_height": 2.4}
    assert {v[n].unit for n in ("x_true", "y_true", "gazebo_half_x", "gazebo_half_y", "gazebo_height")} == {"m"}
    deps = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert deps["crash_flag"] == deps["motor_enable"] == ["x", "y", "vx", "vy", "vz", "z_true", "flow_vx", "flow_vy",
                                                          "x_true", "y_true"]


def test_a_latched_flag_is_part_of_the_fmu_state(load_fmu, built_fmus):
    """Saved after a crash (stop_on_crash = 0), restored into a fresh instance: still raised."""
    a = _safety(load_fmu, built_fmus)
    step(a, 0.0, H, **{**CALM, "z_true": 0.5})
    step(a, H, H, vy=-3.5)
    assert a.get("crash_flag", "motor_enable") == [2.0, 0.0]
    saved = a.slave.serializeFMUstate(a.slave.getFMUstate())
    b = _safety(load_fmu, built_fmus)
    state = b.slave.deSerializeFMUstate(saved)
    b.slave.setFMUstate(state)
    b.slave.freeFMUstate(state)
    step(b, 2 * H, H, **CALM)
    assert b.get("crash_flag", "motor_enable") == [2.0, 0.0]


def test_a_gazebo_flag_is_named_in_the_warning_with_the_true_value(load_fmu, built_fmus):
    fmu = _safety(load_fmu, built_fmus, stop=1)
    step(fmu, 0.0, H, **CALM)
    fmu.set(z_true=8.46)  # where nas_fault10 used to end: far above the 2.4 m ceiling
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.01, H)
    (line,) = [m[3] for m in fmu.messages if m[1] == FMI_WARNING]
    assert line == ("FlightSafety instance 'safety': crash flag 11 (gazebo ceiling): true z = 8.46 m > gazebo_height = 2.4 m "
                    "at t = 0.01 s; stop_on_crash = 1: the run ends")
