"""Motors behind the mixer (uavcosim_fmus.core.motors): round trip, saturation, lag, cut."""
import math

import numpy as np
import pytest

from uavcosim_fmus.core import mixer, motors
from uavcosim_fmus.core.params import vehicle

V = vehicle("mambo_flight")
P = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"])
H = 0.005


def sample(thrust, tp=0.0, tq=0.0, tr=0.0, *, enable=True, state=(0.0,) * 4, h=H, params=P):
    return motors.motor_sample(thrust, tp, tq, tr, enable=enable, state=state, h=h, P=params)


def test_defaults_are_the_minidrone_models():
    assert (P.cmd_per_newton, P.cmd_min, P.cmd_max, P.motor_tau) == (1530.7, 10.0, 500.0, 0.0)


def test_below_saturation_thrust_and_torques_round_trip_to_1e_12():
    rng = np.random.default_rng(17)
    hover = V["m"] * V["g"]
    checked = 0
    for _ in range(2000):
        req = (hover * rng.uniform(0.3, 1.6), *(rng.normal(size=3) * [2e-3, 2e-3, 2e-4]))
        raw = motors.commands(*req, P)
        if not all(P.cmd_min < c < P.cmd_max for c in raw):
            continue
        out = sample(*req)
        assert not out.saturated and out.commands == raw
        got = (out.thrust, *out.torques)
        for want, have in zip(req, got):
            assert abs(have - want) <= 1e-12 * max(1.0, abs(want)) and abs(have - want) <= 1e-12
        checked += 1
    assert checked > 1000


def test_commands_are_the_mixer_forces_times_1530_7():
    req = (0.62, 1e-3, -5e-4, 1e-4)
    f = mixer.forces_from_commands(*req, l=V["l"], d=V["d"])
    assert sample(*req).commands == tuple(1530.7 * fi for fi in f)


def test_hover_command_is_about_237():
    out = sample(V["m"] * V["g"])
    assert out.commands == pytest.approx((236.5,) * 4, abs=0.5)
    assert out.forces == pytest.approx((0.1545,) * 4, abs=1e-4)


@pytest.mark.parametrize("cmd", [10.0, 500.0, 10.0 + 1e-12, 500.0 - 1e-10])
def test_a_command_at_or_inside_a_limit_is_not_clipped(cmd):
    assert motors.saturate(cmd, 10.0, 500.0) == cmd


@pytest.mark.parametrize("cmd, clipped", [(math.nextafter(500.0, 1e9), 500.0), (1e6, 500.0),
                                          (math.nextafter(10.0, 0.0), 10.0), (-3.0, 10.0)])
def test_a_command_beyond_a_limit_is_clipped_to_it_exactly(cmd, clipped):
    assert motors.saturate(cmd, 10.0, 500.0) == clipped


def test_saturation_holds_exactly_at_the_limits_and_is_flagged():
    out = sample(1.0, 0.02)  # rotors 1 and 4 above cmd_max
    raw = motors.commands(1.0, 0.02, 0.0, 0.0, P)
    assert raw[0] > 500.0 and raw[3] > 500.0 and 10.0 < raw[1] < 500.0
    assert out.commands[0] == out.commands[3] == 500.0 and out.commands[1:3] == raw[1:3]
    assert out.saturated
    assert out.forces[0] == 500.0 / 1530.7
    assert out.thrust < 1.0 and out.torques[0] < 0.02  # a plain clip costs thrust and torque
    low = sample(0.0)  # zero thrust: every motor at cmd_min
    assert low.commands == (10.0,) * 4 and low.saturated and low.thrust == pytest.approx(40.0 / 1530.7)
    top = sample(100.0)
    assert top.commands == (500.0,) * 4 and top.thrust == pytest.approx(4 * 500.0 / 1530.7)


def test_a_command_exactly_at_a_limit_is_not_flagged():
    exact = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], cmd_per_newton=1000.0)  # binary-exact products
    top = sample(2.0, params=exact)  # 0.5 N per rotor: command 500 exactly
    assert top.commands == (500.0,) * 4 and not top.saturated
    bottom = sample(0.04, params=exact)  # 0.01 N per rotor: command 10 (to rounding), not below
    assert bottom.commands == pytest.approx((10.0,) * 4, rel=1e-15) and not bottom.saturated
    assert not sample(0.5).saturated


def test_cut_motors_give_no_thrust_and_reset_the_lag():
    lagged = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], motor_tau=0.05)
    out = sample(0.62, 1e-3, enable=False, state=(0.15,) * 4, params=lagged)
    assert out.commands == out.forces == out.state == (0.0,) * 4
    assert (out.thrust, *out.torques, out.Omega) == (0.0,) * 5 and not out.saturated


def test_lag_is_the_exact_solution_of_the_first_order_ode():
    tau, h, f0, fc = 0.03, 0.005, 0.1, 0.2
    mean, end = motors.lag_step(f0, fc, h, tau)
    assert end == pytest.approx(fc + (f0 - fc) * math.exp(-h / tau), rel=1e-15)
    # mean = (1/h) * integral over the step, by a fine quadrature of the closed form
    s = np.linspace(0.0, h, 20001)
    integral = np.trapezoid(fc + (f0 - fc) * np.exp(-s / tau), s)
    assert mean == pytest.approx(integral / h, rel=1e-9)
    assert motors.lag_step(f0, fc, h, 0.0) == (fc, fc)
    assert motors.lag_factor(h, 0.0) == 0.0 and motors.lag_factor(h, tau) == pytest.approx(math.exp(-h / tau))


def test_lagged_impulse_over_many_steps_equals_the_continuous_response():
    """From rest (state 0) towards a held command: the sum of step-mean forces x h equals
    integral_0^T f_c (1 - exp(-t/tau)) dt = f_c (T - tau (1 - exp(-T/tau)))."""
    tau = 0.04
    lagged = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], motor_tau=tau)
    state, impulse, n = (0.0,) * 4, 0.0, 40
    for _ in range(n):
        out = sample(0.62, state=state, params=lagged)
        state, impulse = out.state, impulse + out.forces[0] * H
    fc, T = 0.62 / 4, n * H
    assert impulse == pytest.approx(fc * (T - tau * (1 - math.exp(-T / tau))), rel=1e-12)
    assert state[0] == pytest.approx(fc * (1 - math.exp(-T / tau)), rel=1e-12)


def test_no_lag_or_initialisation_delivers_the_command_at_once():
    lagged = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], motor_tau=0.05)
    at_init = sample(0.62, h=0.0, params=lagged)
    assert at_init.forces == at_init.state == pytest.approx((0.155,) * 4, rel=1e-12)
    plain = sample(0.62)
    assert plain.forces == plain.state


def test_omega_is_the_plants():
    req = (0.62, 1e-3, -5e-4, 2e-4)
    out = sample(*req)
    plant_forces = mixer.forces_from_commands(out.thrust, *out.torques, l=V["l"], d=V["d"])
    assert out.Omega == pytest.approx(mixer.relative_rotor_speed(plant_forces, k_f=V["k_f"]), rel=1e-9, abs=1e-9)
    assert out.Omega == mixer.relative_rotor_speed(out.forces, k_f=V["k_f"])


PRIORITY = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], thrust_priority=True)


@pytest.mark.parametrize("req", [(1.0, 0.02, 0.0, 0.0), (0.62, 0.01, -0.012, 3e-4), (0.3, -0.01, 0.006, -5e-4),
                                 (1.2, 0.0, 0.0, 1e-3)])
def test_thrust_priority_keeps_the_thrust_and_the_torque_direction(req):
    assert sample(*req).saturated  # each request saturates
    out = sample(*req, params=PRIORITY)
    assert out.saturated
    assert out.thrust == pytest.approx(req[0], abs=1e-12)  # feasible thrust: kept
    assert min(out.commands) >= 10.0 and max(out.commands) <= 500.0
    assert 500.0 in out.commands or 10.0 in out.commands  # the binding motor exactly at its limit
    scale = [t / r for t, r in zip(out.torques, req[1:]) if r != 0.0]
    assert 0.0 < scale[0] < 1.0 and scale == pytest.approx([scale[0]] * len(scale), rel=1e-9)


def test_thrust_priority_with_infeasible_thrust_clips_the_thrust_and_drops_the_torques():
    out = sample(2.0, 0.001, params=PRIORITY)
    assert out.commands == (500.0,) * 4 and out.torques == (0.0, 0.0, 0.0) and out.saturated
    low = sample(0.0, 0.001, params=PRIORITY)
    assert low.commands == (10.0,) * 4


def test_thrust_priority_below_saturation_is_the_plain_mixer():
    req = (0.62, 2e-3, -3e-3, 2e-4)
    assert sample(*req, params=PRIORITY) == sample(*req)


# ------------------------------------------------------------------ desaturation (yaw last)
DESAT = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], desaturation=True)
HOVER = V["m"] * V["g"]


def test_desaturation_and_thrust_priority_are_two_rules_not_one():
    with pytest.raises(ValueError, match="thrust_priority and desaturation"):
        motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], thrust_priority=True, desaturation=True)


def test_desaturation_below_saturation_is_the_plain_mixer():
    req = (0.62, 2e-3, -3e-3, 2e-4)
    assert sample(*req, params=DESAT) == sample(*req)
    assert sample(*req).unmet == (False,) * 4


def test_a_yaw_that_does_not_fit_costs_only_yaw():
    """The flight's failure (docs/flight-test.md): a saturated yaw with per-motor clipping leaves
    no pitch torque; yaw last keeps thrust and pitch exactly and gives yaw what is left."""
    req = (HOVER, 0.0, 4e-3, 5e-3)  # 5e-3 N.m of yaw is three times what four motors can give
    clipped = sample(*req)
    assert clipped.saturated and abs(clipped.torques[1]) < 1e-3 * 4e-3  # pitch lost
    assert clipped.unmet == (True, False, True, True)  # the clip also costs thrust
    out = sample(*req, params=DESAT)
    assert out.saturated and out.unmet == (False, False, False, True)
    assert out.thrust == pytest.approx(HOVER, abs=1e-12)
    assert out.torques[0] == pytest.approx(0.0, abs=1e-15) and out.torques[1] == pytest.approx(4e-3, abs=1e-15)
    assert 0.0 < out.torques[2] < 5e-3  # yaw: what fits, in its direction
    assert 500.0 in out.commands or 10.0 in out.commands  # as much yaw as fits: a motor at its limit
    assert min(out.commands) >= 10.0 and max(out.commands) <= 500.0


def test_a_tilt_that_does_not_fit_keeps_the_thrust_and_its_direction_and_drops_the_yaw():
    req = (HOVER, 0.03, -0.02, 1e-4)
    out = sample(*req, params=DESAT)
    assert out.unmet == (False, True, True, True)
    assert out.thrust == pytest.approx(HOVER, abs=1e-12)
    s = out.torques[0] / req[1]
    assert 0.0 < s < 1.0 and out.torques[1] / req[2] == pytest.approx(s, rel=1e-12)
    assert out.torques[2] == pytest.approx(0.0, abs=1e-15)  # a tilt motor at its limit leaves no room for this yaw


def test_desaturation_keeps_its_priorities_over_random_requests():
    rng = np.random.default_rng(5)
    k = P.cmd_per_newton
    for _ in range(3000):
        req = (HOVER * rng.uniform(0.0, 3.5), *(rng.normal(size=3) * [0.015, 0.015, 1.5e-3]))
        out = sample(*req, params=DESAT)
        assert all(10.0 <= c <= 500.0 for c in out.commands)
        thrust = motors.saturate(k * req[0] / 4.0, 10.0, 500.0) * 4.0 / k
        assert out.thrust == pytest.approx(thrust, abs=1e-12)
        tilt = out.torques[0] / req[1]
        assert -1e-12 <= tilt <= 1.0 + 1e-12 and out.torques[1] == pytest.approx(tilt * req[2], abs=1e-14)
        yaw = out.torques[2] / req[3]
        assert -1e-12 <= yaw <= 1.0 + 1e-12
        if yaw < 1.0 - 1e-9:  # yaw given up only when no more fits: a motor at a limit
            assert 500.0 in out.commands or 10.0 in out.commands
        assert out.unmet[3] == (abs(out.torques[2] - req[3]) > 1e-9 * 4 * 500 / k * V["d"])


def test_per_motor_clipping_reports_every_axis_it_changes():
    out = sample(1.0, 0.02)  # two motors at 500: thrust and roll lost, pitch and yaw leak
    assert out.saturated and out.unmet[0] and out.unmet[1]
    assert out.unmet == motors.unmet_axes((1.0, 0.02, 0.0, 0.0), out.commands, P)


# ------------------------------------------------------------------ rotor effectiveness
def test_a_weak_rotor_delivers_its_share_of_the_commanded_force():
    req = (HOVER, 1e-3, -1e-3, 1e-4)
    whole = sample(*req)
    weak = motors.motor_sample(*req, enable=True, state=(0.0,) * 4, h=H, P=P, effectiveness=(0.5, 1.0, 1.0, 1.0))
    assert weak.commands == whole.commands  # the flight code does not know
    assert weak.forces == (0.5 * whole.forces[0], *whole.forces[1:])
    assert (weak.thrust, *weak.torques) == mixer.commands_from_forces(weak.forces, l=V["l"], d=V["d"])
    assert weak.Omega == mixer.relative_rotor_speed(weak.forces, k_f=V["k_f"])
    assert weak.thrust == pytest.approx(whole.thrust - 0.5 * whole.forces[0], abs=1e-15)


def test_whole_rotors_are_no_rotor_fault_bit_for_bit():
    req = (0.7, 2e-3, 1e-3, -2e-4)
    lagged = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], motor_tau=0.02)
    state = (0.15, 0.16, 0.17, 0.18)
    for params in (P, lagged):
        plain = motors.motor_sample(*req, enable=True, state=state, h=H, P=params)
        assert motors.motor_sample(*req, enable=True, state=state, h=H, P=params, effectiveness=(1.0,) * 4) == plain


def test_a_weak_rotor_behind_the_lag_keeps_the_lag_state_of_its_motor():
    lagged = motors.MotorParams(l=V["l"], d=V["d"], k_f=V["k_f"], motor_tau=0.02)
    state = (0.15, 0.16, 0.17, 0.18)
    whole = motors.motor_sample(HOVER, 0.0, 0.0, 0.0, enable=True, state=state, h=H, P=lagged)
    weak = motors.motor_sample(HOVER, 0.0, 0.0, 0.0, enable=True, state=state, h=H, P=lagged,
                               effectiveness=(1.0, 0.25, 1.0, 1.0))
    assert weak.state == whole.state and weak.forces[1] == 0.25 * whole.forces[1]
