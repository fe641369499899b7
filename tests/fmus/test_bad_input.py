"""Bad parameters and inputs get a clear answer through FMI: an error status and a log message
naming the component, the instance, the variable and its value.

pythonfmu 0.7.0 can only return fmi2Fatal from fmi2ExitInitializationMode and fmi2Discard from
fmi2DoStep (docstring of fmus/components/base.py); fmpy raises FMICallException for both. The
message is ours, logged at status error with category logStatusError; a Python traceback may
appear only at category logDebug (unexpected exceptions), never as the only message.
"""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from _fmi import FMI_DISCARD, FMI_ERROR, FMI_FATAL, STEP, errors, model_description, set_integers

SINGULAR = repr(math.pi / 2)  # '1.5707963267948966'


def check_message(fmu, component, instance, when, *fragments):
    """Our error message is there, at status error, naming everything; no bare traceback."""
    ours = [m for m in errors(fmu) if m[1] == FMI_ERROR and m[2] == "logStatusError"]
    assert ours, fmu.messages
    text = ours[0][3]
    assert ours[0][0] == instance
    assert text.startswith(f"{component} instance {instance!r} at {when}: "), text
    for fragment in fragments:
        assert " " + fragment in text, (fragment, text)  # a whole word: "p ..." must not match "tau_p ..."
    for m in fmu.messages:
        if m[3].lstrip().startswith("Traceback"):
            assert m[2] == "logDebug" and m[1] < FMI_ERROR, m  # details only, never the answer
    return text


def failing_init(load_fmu, path, instance, **start):
    fmu = load_fmu(path, instance, **start)
    with pytest.raises(FMICallException) as err:
        fmu.slave.exitInitializationMode()
    assert err.value.status == FMI_FATAL
    # The instance stays refused (and, like every other instance, is freed safely at teardown).
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.0, STEP)
    return fmu


@pytest.mark.parametrize("component, variable, value, fragment", [
    ("QuadrotorPlant", "m", 0.0, "parameter m must be a finite number > 0, got 0.0"),
    ("QuadrotorPlant", "m", -1.0, "parameter m must be a finite number > 0, got -1.0"),
    ("PositionPD", "m", 0.0, "parameter m must be a finite number > 0, got 0.0"),
    ("QuadrotorPlant", "Ix", 0.0, "parameter Ix must be a finite number > 0, got 0.0"),
    ("AttitudeCAS", "Iy", -1.0, "parameter Iy must be a finite number > 0, got -1.0"),
    ("AttitudeNAS", "Iy", -1.0, "parameter Iy must be a finite number > 0, got -1.0"),
    ("QuadrotorPlant", "theta0", math.pi / 2, f"theta0: theta = {SINGULAR} rad is at the Euler singularity"),
    ("QuadrotorPlant", "theta0", -math.pi / 2, f"theta0: theta = {-math.pi / 2!r} rad is at the Euler singularity"),
    ("QuadrotorPlant", "k_f", 0.0, "parameter k_f must be a finite number > 0, got 0.0"),
    ("QuadrotorPlant", "dt_internal", 0.0, "parameter dt_internal must be a finite number > 0, got 0.0"),
    ("QuadrotorPlant", "delta", math.nan, "delta is not finite: nan"),
    ("ReferenceTrajectory", "x_move_duration", -1.0, "parameter x_move_duration must be a finite number >= 0, got -1.0"),
    ("MamboSensors", "accel_limit", 0.0, "parameter accel_limit must be a finite number > 0, got 0.0"),
    ("MamboSensors", "noise_scale", -1.0, "parameter noise_scale must be a finite number >= 0, got -1.0"),
    ("MamboSensors", "flow_rotation_gain", math.nan, "flow_rotation_gain is not finite: nan"),
    ("StateEstimator", "fir_cutoff", 1.0, "parameter fir_cutoff must be in (0, 1) (a fraction of the Nyquist frequency), got 1.0"),
    ("StateEstimator", "alt_r", 0.0, "parameter alt_r must be a finite number > 0, got 0.0"),
    ("StateEstimator", "z0", math.nan, "z0 is not finite: nan"),
])
def test_bad_parameter_fails_initialisation_with_a_message(built_fmus, load_fmu, component, variable, value, fragment):
    instance = f"bad_{variable}"
    fmu = failing_init(load_fmu, built_fmus[component], instance, **{variable: value})
    check_message(fmu, component, instance, "initialisation", fragment)


@pytest.mark.parametrize("component", ["AttitudeCAS", "AttitudeNAS"])
def test_unknown_alpha_discretisation_fails_initialisation(built_fmus, load_fmu, component):
    fmu = load_fmu(built_fmus[component], "bad_mode")
    set_integers(fmu, alpha_discretisation=2)
    with pytest.raises(FMICallException) as err:
        fmu.slave.exitInitializationMode()
    assert err.value.status == FMI_FATAL
    check_message(fmu, component, "bad_mode", "initialisation", "parameter alpha_discretisation must be 0 or 1, got 2")


@pytest.mark.parametrize("component, variable, value, fragment", [
    ("QuadrotorPlant", "thrust", math.nan, "thrust is not finite: nan"),
    ("QuadrotorPlant", "tau_r", math.inf, "tau_r is not finite: inf"),
    ("AttitudeCAS", "p", math.nan, "p is not finite: nan"),
    ("AttitudeNAS", "p", math.nan, "p is not finite: nan"),
    ("PositionPD", "x", math.nan, "x is not finite: nan"),
    ("AttitudeCAS", "theta", math.pi / 2, f"input theta: theta = {SINGULAR} rad is at the Euler singularity"),
    ("AttitudeNAS", "theta", math.pi / 2, f"input theta: theta = {SINGULAR} rad is at the Euler singularity"),
    ("MamboSensors", "theta", math.nan, "theta is not finite: nan"),
    ("StateEstimator", "gyro_q", math.inf, "gyro_q is not finite: inf"),
    ("StatePassThrough", "x_true", math.nan, "x_true is not finite: nan"),
])
def test_bad_input_during_stepping_discards_the_step_with_a_message(built_fmus, load_fmu, component, variable,
                                                                     value, fragment):
    """A good initialisation, a good step, then the bad input: doStep(0.01, h) -> fmi2Discard."""
    instance = f"bad_{variable}"
    fmu = load_fmu(built_fmus[component], instance)
    fmu.slave.exitInitializationMode()
    fmu.slave.doStep(0.0, STEP)
    fmu.slave.doStep(STEP, STEP)
    assert errors(fmu) == []
    fmu.set(**{variable: value})
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(2 * STEP, STEP)
    assert err.value.status == FMI_DISCARD
    check_message(fmu, component, instance, "t=0.01", fragment)
    # Sticky: later steps are refused, saying why (the first message), even with a good input.
    fmu.set(**{variable: 0.0})
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(3 * STEP, STEP)
    assert err.value.status == FMI_DISCARD
    last = fmu.messages[-1]
    assert last[1] == FMI_ERROR and "failed earlier" in last[3] and fragment in last[3]


@pytest.mark.parametrize("component, variable, value, fragment", [
    ("QuadrotorPlant", "thrust", math.nan, "thrust is not finite: nan"),
    ("AttitudeNAS", "p", math.nan, "p is not finite: nan"),
    ("PositionPD", "x", math.nan, "x is not finite: nan"),
    ("AttitudeCAS", "theta", math.pi / 2, f"input theta: theta = {SINGULAR} rad is at the Euler singularity"),
])
def test_bad_input_at_initialisation_fails_it_with_a_message(built_fmus, load_fmu, component, variable, value,
                                                             fragment):
    """Outputs are computed from the initial inputs, so a bad initial input is caught there."""
    instance = f"bad_initial_{variable}"
    fmu = failing_init(load_fmu, built_fmus[component], instance, **{variable: value})
    check_message(fmu, component, instance, "initialisation", fragment)


def test_plant_state_reaching_the_singularity_discards_with_a_message(built_fmus, load_fmu):
    """theta0 = pi/2 - 1 mrad with q = 1 rad/s (no drag, no disturbance, so q stays 1): one RK4 step
    of 1 ms evaluates the derivative at theta0 + 1 ms * 1 rad/s = pi/2, where J2 has 1/cos(theta).
    The plant says so, naming theta and its value, instead of returning garbage."""
    fmu = load_fmu(built_fmus["QuadrotorPlant"], "flip", theta0=math.pi / 2 - 1e-3, q0=1.0, k_r=0.0, delta=0.0)
    fmu.slave.exitInitializationMode()
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(0.0, 1e-3)
    assert err.value.status == FMI_DISCARD
    check_message(fmu, "QuadrotorPlant", "flip", "t=0", "state at t = 0.0 s: theta = 1.57079632679",
                  "rad is at the Euler singularity")


@pytest.mark.parametrize("component, variable", [("QuadrotorPlant", "thrust"), ("AttitudeNAS", "p")])
def test_reset_after_a_discarded_step_gives_a_fresh_instance(built_fmus, load_fmu, component, variable):
    """The refusal is sticky 'until the instance is reset or freed' (base.py): fmi2Reset returns
    it to the start values, and it then runs exactly like a new instance."""
    path = built_fmus[component]
    fmu = load_fmu(path, "reset_me", Ix=1e-4)
    fmu.slave.exitInitializationMode()
    fmu.set(**{variable: math.nan})
    with pytest.raises(FMICallException):
        fmu.slave.doStep(0.0, STEP)
    fmu.slave.reset()
    assert fmu.get("Ix") == [pytest.approx(6.86e-5, rel=1e-15)]  # back to the start value
    fmu.slave.setupExperiment(startTime=0.0)
    fmu.slave.enterInitializationMode()
    fmu.set(**{variable: 0.3})
    fmu.slave.exitInitializationMode()
    fresh = load_fmu(path, "fresh", **{variable: 0.3})
    fresh.slave.exitInitializationMode()
    names = [v.name for v in model_description(path).modelVariables if v.type == "Real"]
    for k in range(3):
        fmu.slave.doStep(k * STEP, STEP)
        fresh.slave.doStep(k * STEP, STEP)
        assert fmu.get(*names) == fresh.get(*names)


def test_fault_block_event_count_out_of_range_fails_initialisation(built_fmus, load_fmu):
    fmu = load_fmu(built_fmus["FaultBlock"], "bad_events")
    set_integers(fmu, n_events=5)
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    check_message(fmu, "FaultBlock", "bad_events", "initialisation", "parameter n_events must be in 0..4, got 5")


# Parameters whose physical bound the model description declares (min; max for Integers), so
# that an importer can check start values before instantiating anything.
DECLARED_BOUNDS = {
    "QuadrotorPlant": {**dict.fromkeys(("m", "Ix", "Iy", "Iz", "k_f", "l", "d", "dt_internal"), "> 0"),
                       **dict.fromkeys(("g", "k_t", "k_r"), ">= 0")},
    "PositionPD": {"m": "> 0"},
    "AttitudeCAS": {"Ix": "> 0", "Iy": "> 0", "Iz": "> 0", "divergence_limit": "> 0", "alpha_discretisation": "0..1",
                    "saturation_hold": "0..1", "estimate_projection": "0..1", "k_r_max": ">= 0", "delta_max": ">= 0"},
    "AttitudeNAS": {"Ix": "> 0", "Iy": "> 0", "Iz": "> 0", "divergence_limit": "> 0", "alpha_discretisation": "0..1",
                    "saturation_hold": "0..1", "estimate_projection": "0..1", "k_r_max": ">= 0", "delta_max": ">= 0"},
    "ReferenceTrajectory": {f"{a}_move_duration": ">= 0" for a in ("x", "y", "z", "psi")},
    "FaultBlock": {"n_events": "0..4"},
    "MotorMixer": {**dict.fromkeys(("l", "d", "k_f", "cmd_per_newton", "cmd_max"), "> 0"),
                   **dict.fromkeys(("cmd_min", "motor_tau"), ">= 0"), "thrust_priority": "0..1", "desaturation": "0..1",
                   # <= 1 too, checked at initialisation (a Real bound in the model description is a min only)
                   **{f"rotor{i}_effectiveness": ">= 0" for i in range(1, 5)}},
    "FlightSafety": {**dict.fromkeys(("x_max", "y_max", "rate_max", "flow_error_max", "gazebo_half_x", "gazebo_half_y",
                                      "gazebo_height"), "> 0"), "stop_on_crash": "0..1"},
    "MamboSensors": {"seed": "0..2147483647", "noise_scale": ">= 0", "accel_limit": "> 0", "gyro_limit": "> 0",
                     **{f"{k}_scale_{a}": "> 0" for k, axes in (("accel", "xyz"), ("gyro", "pqr")) for a in axes},
                     **{f"{k}_sigma_{a}": ">= 0" for k, axes in (("accel", "xyz"), ("gyro", "pqr")) for a in axes},
                     **dict.fromkeys(("sonar_floor", "sonar_sigma", "pressure_gradient", "pressure_sigma", "flow_sigma",
                                      "flow_rate"), ">= 0"), "pressure_p0": "> 0"},
    "StateEstimator": {**{f"{k}_scale_{a}": "> 0" for k, axes in (("accel", "xyz"), ("gyro", "pqr")) for a in axes},
                       **dict.fromkeys(("g", "fir_cutoff", "alt_r", "vel_r"), "> 0"),
                       **dict.fromkeys(("att_blend", "att_gate", "alt_q", "alt_p0", "alt_gate_innovation", "vel_q",
                                        "vel_p0", "vel_gate_innovation", "vel_gate_angle", "vel_gate_rate"), ">= 0")},
    "StatePassThrough": {},
}


def _declared(v) -> str | None:
    if v.min is None and v.max is None:
        return None
    if v.max is not None:
        return f"{v.min}..{v.max}"
    return "> 0" if float(v.min) == math.nextafter(0.0, 1.0) else f">= {float(v.min):g}"


def test_physical_bounds_are_in_the_model_description(built_fmus):
    assert set(DECLARED_BOUNDS) == set(built_fmus)
    for ident, path in built_fmus.items():
        declared = {v.name: _declared(v) for v in model_description(path).modelVariables if _declared(v)}
        assert declared == DECLARED_BOUNDS[ident], ident


def test_an_estimate_that_runs_away_discards_the_step_naming_it(built_fmus, load_fmu):
    """A gyro reading of 1e308 rad/s (finite, so the base lets it through) blows the angles up."""
    fmu = load_fmu(built_fmus["StateEstimator"], "runaway")
    fmu.slave.exitInitializationMode()
    fmu.slave.doStep(0.0, STEP)  # the first step uses no readings
    fmu.set(gyro_r=1e308, gyro_q=1e308)
    with pytest.raises(FMICallException) as err:
        fmu.slave.doStep(STEP, STEP)
    assert err.value.status == FMI_DISCARD
    text = check_message(fmu, "StateEstimator", "runaway", "t=0.005", "the estimate")
    assert "gyro_q = 1e+308" in text and ("diverged" in text or "Euler singularity" in text)


def test_a_controller_that_runs_away_discards_the_step_naming_quantity_and_step(built_fmus, load_fmu):
    """CAS, alpha = 300 at h = 7 ms: alpha h > 2, so its forward-Euler reference model alone grows
    by |1 - alpha h| = 1.1 per step, even in open loop (to 1e144 before this guard). NAS has no
    such model; its guard is the same code (base of both), seen in closed loop by the e2e test."""
    component = "AttitudeCAS"
    fmu = load_fmu(built_fmus[component], "runaway", alpha=300.0, phi_ref=0.05, p=0.01)
    fmu.slave.exitInitializationMode()
    h = 0.007
    with pytest.raises(FMICallException) as err:
        for i in range(5000):
            fmu.slave.doStep(i * h, h)
    assert err.value.status == FMI_DISCARD
    text = check_message(fmu, component, "runaway", f"t={i * h:g}", f"with step size h = {h!r} s")
    assert text.split(": ", 1)[1].split(" = ")[0] in (
        "tau_p", "tau_q", "tau_r", "I_R_hat", "k_r_hat", "delta_hat",
        "p_model", "q_model", "r_model"), text
    assert "divergence_limit 1e+06" in text
    assert i < 2000  # caught long before the numbers overflow


def test_a_percent_sign_in_a_message_is_a_literal_for_the_printf_style_logger(built_fmus, load_fmu):
    """FMI loggers take the message as a printf format: '%s' in an instance name must neither
    crash the process (it did) nor disappear; formatted, the message reads as written."""
    fmu = failing_init(load_fmu, built_fmus["PositionPD"], "pd%s%d", m=0.0)
    ours = [m for m in errors(fmu) if m[2] == "logStatusError"][0]
    assert ours[3] % () == "PositionPD instance 'pd%s%d' at initialisation: parameter m must be a finite number > 0, got 0.0"


BAD_PARAMETER = {"PositionPD": ("m", 0.0), "AttitudeNAS": ("Ix", 0.0), "QuadrotorPlant": ("m", 0.0),
                 "ReferenceTrajectory": ("x_move_duration", -1.0), "AttitudeCAS": ("Iz", -1.0)}


@pytest.mark.parametrize("order", [list(BAD_PARAMETER), list(reversed(BAD_PARAMETER))])
def test_each_instance_gets_its_own_messages_whatever_the_load_order(built_fmus, load_fmu, order):
    """Several FMUs alive in one process, each with its own logger callback: each failure is
    reported to the failing instance's logger only."""
    loaded = {ident: load_fmu(built_fmus[ident], f"{ident}_1", **{BAD_PARAMETER[ident][0]: BAD_PARAMETER[ident][1]})
              for ident in order}
    for ident in reversed(order):
        with pytest.raises(FMICallException):
            loaded[ident].slave.exitInitializationMode()
    for ident, fmu in loaded.items():
        name = BAD_PARAMETER[ident][0]
        assert {m[0] for m in fmu.messages} == {f"{ident}_1"}, fmu.messages
        check_message(fmu, ident, f"{ident}_1", "initialisation", f"parameter {name} must be")
