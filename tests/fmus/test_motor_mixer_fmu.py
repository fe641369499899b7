"""MotorMixer FMU through fmpy: the plant's inputs back to 1e-12, exact clip, lag, cut, interface."""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from uavcosim_fmus.core.mixer import forces_from_commands, relative_rotor_speed
from uavcosim_fmus.core.params import vehicle

from _fmi import model_description, start, step, values

H = 0.005
V = vehicle("mambo_flight")
OUT = ("thrust_out", "tau_p_out", "tau_q_out", "tau_r_out", "cmd1", "cmd2", "cmd3", "cmd4",
       "f1", "f2", "f3", "f4", "Omega", "saturated")


def _mixer(load_fmu, built_fmus, **start_values):
    return start(load_fmu, built_fmus["MotorMixer"], "mixer", **start_values)


def test_below_saturation_the_plant_gets_what_was_asked_to_1e_12(load_fmu, built_fmus):
    fmu = _mixer(load_fmu, built_fmus)
    requests = [(0.62, 0.0, 0.0, 0.0), (0.62, 2e-3, -3e-3, 2e-4), (0.4, -1e-3, 1e-3, -1e-4), (0.9, 0.0, 0.0, 5e-4)]
    for k, (u, tp, tq, tr) in enumerate(requests):
        step(fmu, k * H, H, thrust=u, tau_p=tp, tau_q=tq, tau_r=tr)
        got = values(fmu, *OUT)
        assert got["saturated"] == 0.0
        for want, name in zip((u, tp, tq, tr), OUT[:4]):
            assert abs(got[name] - want) <= 1e-12, (name, got[name], want)
        f = forces_from_commands(u, tp, tq, tr, l=V["l"], d=V["d"])
        assert [got[f"cmd{i}"] for i in range(1, 5)] == [1530.7 * fi for fi in f]
        assert got["Omega"] == relative_rotor_speed(tuple(got[f"f{i}"] for i in range(1, 5)), k_f=V["k_f"])


def test_hover_command_is_about_237(load_fmu, built_fmus):
    fmu = _mixer(load_fmu, built_fmus, thrust=V["m"] * V["g"])
    assert fmu.get("cmd1", "cmd2", "cmd3", "cmd4") == pytest.approx([236.5] * 4, abs=0.5)  # at initialisation


def test_saturation_clips_exactly_at_the_limits_and_says_so(load_fmu, built_fmus):
    fmu = _mixer(load_fmu, built_fmus)
    step(fmu, 0.0, H, thrust=1.0, tau_p=0.02)
    got = values(fmu, *OUT)
    assert got["cmd1"] == got["cmd4"] == 500.0 and 10.0 < got["cmd2"] < 500.0
    assert got["saturated"] == 1.0 and got["f1"] == 500.0 / 1530.7
    assert got["thrust_out"] < 1.0 and got["tau_p_out"] < 0.02
    step(fmu, H, H, thrust=0.0, tau_p=0.0)
    assert fmu.get("cmd1", "cmd2", "cmd3", "cmd4", "saturated") == [10.0] * 4 + [1.0]
    step(fmu, 2 * H, H, thrust=0.62)
    assert fmu.get("saturated") == [0.0]  # per step, not latched


def test_thrust_priority_keeps_the_thrust_when_a_torque_saturates(load_fmu, built_fmus):
    fmu = start(load_fmu, built_fmus["MotorMixer"], "priority", integers={"thrust_priority": 1})
    step(fmu, 0.0, H, thrust=1.0, tau_p=0.02, tau_q=0.0, tau_r=0.0)
    got = values(fmu, *OUT)
    assert got["saturated"] == 1.0 and got["cmd1"] == 500.0 and got["cmd4"] == pytest.approx(500.0, abs=1e-9)
    assert got["thrust_out"] == pytest.approx(1.0, abs=1e-12) and 0.0 < got["tau_p_out"] < 0.02
    assert abs(got["tau_q_out"]) < 1e-15 and abs(got["tau_r_out"]) < 1e-15


def test_motor_enable_below_one_half_cuts_the_motors(load_fmu, built_fmus):
    fmu = _mixer(load_fmu, built_fmus, motor_tau=0.05)
    step(fmu, 0.0, H, thrust=0.62, tau_p=1e-3, motor_enable=0.4999)
    assert fmu.get(*OUT) == [0.0] * len(OUT)
    step(fmu, H, H, motor_enable=0.5)  # back on: from rest, through the lag
    f = fmu.get("f1")[0]
    target = forces_from_commands(0.62, 1e-3, 0, 0, l=V["l"], d=V["d"])[0]
    a = math.exp(-H / 0.05)
    assert f == pytest.approx(target * (1 - (1 - a) * 0.05 / H), rel=1e-12)


def test_motor_lag_follows_the_exact_solution(load_fmu, built_fmus):
    tau = 0.03
    fmu = _mixer(load_fmu, built_fmus, motor_tau=tau, thrust=0.4)
    assert fmu.get("thrust_out") == pytest.approx([0.4], rel=1e-15)  # rotors at the initial command
    means = []
    for k in range(20):
        step(fmu, k * H, H, thrust=0.8)
        means.append(fmu.get("thrust_out")[0])
    # thrust(t) = 0.8 - 0.4 exp(-t/tau): the step means are its averages over [kH, (k+1)H]
    for k, m in enumerate(means):
        exact = 0.8 - 0.4 * tau / H * (math.exp(-k * H / tau) - math.exp(-(k + 1) * H / tau))
        assert m == pytest.approx(exact, rel=1e-12)


def test_cmd_max_not_above_cmd_min_fails_initialisation_naming_both(load_fmu, built_fmus):
    fmu = load_fmu(built_fmus["MotorMixer"], "bad", cmd_min=20.0, cmd_max=20.0)
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "parameter cmd_max must be > cmd_min, got cmd_max = 20.0, cmd_min = 20.0" in fmu.text()


def test_interface(built_fmus):
    md = model_description(built_fmus["MotorMixer"])
    v = {x.name: x for x in md.modelVariables}
    assert [n for n, x in v.items() if x.causality == "input"] == ["thrust", "tau_p", "tau_q", "tau_r", "motor_enable"]
    assert [n for n, x in v.items() if x.causality == "output"] == list(OUT) + ["sat_thrust", "sat_tau_p", "sat_tau_q", "sat_tau_r"]
    units = {"thrust": "N", "tau_p": "N.m", "motor_enable": "1", "thrust_out": "N", "tau_r_out": "N.m", "cmd3": "1",
             "f2": "N", "Omega": "rad/s", "saturated": "1", "cmd_per_newton": "1/N", "motor_tau": "s", "k_f": "N.s2"}
    assert {n: v[n].unit for n in units} == units
    assert v["motor_enable"].start == "1.0"
    assert (v["cmd_per_newton"].start, v["cmd_min"].start, v["cmd_max"].start, v["motor_tau"].start) == ("1530.7", "10.0", "500.0", "0.0")
    assert v["thrust_priority"].type == "Integer" and v["thrust_priority"].start == "0"  # plain clip by default
    assert float(v["d"].start) == V["d"] and float(v["k_f"].start) == V["k_f"] and float(v["l"].start) == V["l"]
    for out in md.outputs:  # feedthrough: every output depends on every input
        assert [d.name for d in out.dependencies] == ["thrust", "tau_p", "tau_q", "tau_r", "motor_enable"]


def test_desaturation_gives_up_yaw_and_reports_it_per_axis(load_fmu, built_fmus):
    hover = V["m"] * V["g"]
    request = dict(thrust=hover, tau_p=0.0, tau_q=4e-3, tau_r=5e-3)  # a yaw four motors cannot give
    sat = ("sat_thrust", "sat_tau_p", "sat_tau_q", "sat_tau_r")
    clip = _mixer(load_fmu, built_fmus)
    step(clip, 0.0, H, **request)
    assert values(clip, "saturated", *sat) == dict(saturated=1.0, sat_thrust=1.0, sat_tau_p=0.0, sat_tau_q=1.0, sat_tau_r=1.0)
    fmu = start(load_fmu, built_fmus["MotorMixer"], "desat", integers={"desaturation": 1})
    step(fmu, 0.0, H, **request)
    got = values(fmu, *OUT, *sat)
    assert (got["saturated"], got["sat_thrust"], got["sat_tau_p"], got["sat_tau_q"], got["sat_tau_r"]) == (1.0, 0.0, 0.0, 0.0, 1.0)
    assert abs(got["thrust_out"] - hover) <= 1e-12 and abs(got["tau_q_out"] - 4e-3) <= 1e-15
    assert 0.0 < got["tau_r_out"] < 5e-3
    step(fmu, H, H, tau_q=0.0, tau_r=1e-4)  # fits: the plain mixer, nothing reported
    assert values(fmu, "saturated", *sat) == dict.fromkeys(("saturated", *sat), 0.0)


def test_thrust_priority_and_desaturation_together_fail_initialisation_naming_both(load_fmu, built_fmus):
    fmu = load_fmu(built_fmus["MotorMixer"], "both")
    for name in ("thrust_priority", "desaturation"):
        fmu.slave.setInteger([fmu.vr[name]], [1])
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "parameters thrust_priority = 1 and desaturation = 1 are two saturation rules" in fmu.text()


@pytest.mark.parametrize("value", [1.5, -0.1])
def test_a_rotor_effectiveness_outside_0_1_fails_initialisation_naming_it(load_fmu, built_fmus, value):
    fmu = load_fmu(built_fmus["MotorMixer"], "bad", rotor3_effectiveness=value)
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "rotor3_effectiveness" in fmu.text()


def test_the_rotor_fault_acts_from_the_first_step_at_or_after_its_time(load_fmu, built_fmus):
    hover = V["m"] * V["g"]
    fmu = _mixer(load_fmu, built_fmus, thrust=hover, rotor_fault_time=2 * H, rotor1_effectiveness=0.5)
    whole = hover / 4.0
    assert fmu.get("f1")[0] == pytest.approx(whole, rel=1e-12)  # not at initialisation
    step(fmu, 0.0, H, thrust=hover)
    assert fmu.get("f1")[0] == pytest.approx(whole, rel=1e-12)
    step(fmu, H, H)
    assert fmu.get("f1")[0] == pytest.approx(whole, rel=1e-12)
    step(fmu, 2 * H - 1e-12, H)  # within 1e-9 h of the fault time: its step
    got = values(fmu, *OUT)
    assert got["f1"] == 0.5 * (1530.7 * whole) / 1530.7 and got["f2"] == pytest.approx(whole, rel=1e-12)
    assert got["cmd1"] == got["cmd2"]  # the commands do not know
    assert got["thrust_out"] == pytest.approx(3.5 * whole, rel=1e-12)
    f = tuple(got[f"f{i}"] for i in range(1, 5))
    assert got["Omega"] == relative_rotor_speed(f, k_f=V["k_f"])
    assert got["tau_r_out"] == pytest.approx(V["d"] * (f[0] - f[1] + f[2] - f[3]), rel=1e-12)


def test_the_new_variables_come_last_so_the_old_value_references_stay(built_fmus):
    md = model_description(built_fmus["MotorMixer"])
    names = [v.name for v in md.modelVariables]
    assert names[-10:] == ["desaturation", "rotor_fault_time", "rotor1_effectiveness", "rotor2_effectiveness",
                           "rotor3_effectiveness", "rotor4_effectiveness", "sat_thrust", "sat_tau_p", "sat_tau_q", "sat_tau_r"]
    v = {x.name: x for x in md.modelVariables}
    assert v["desaturation"].start == "0" and float(v["rotor_fault_time"].start) == 0.0
    assert {float(v[f"rotor{i}_effectiveness"].start) for i in range(1, 5)} == {1.0}
