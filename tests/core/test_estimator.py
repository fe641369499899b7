"""State estimator (uavcosim_fmus.core.estimator): FIR design, calibration, gates at their bounds,
and convergence on synthetic flights whose truth is the plant model (core.plant) sampled by the
sensor model (core.sensors). The error bounds stated here are the ones docs/flight-test.md quotes.
"""
import math

import pytest

from uavcosim_fmus.core import estimator as E
from uavcosim_fmus.core import plant
from uavcosim_fmus.core import sensors as S
from uavcosim_fmus.core.params import vehicle

H = 0.005
V = vehicle("paper")
PLANT = plant.PlantParams(**{k: V[k] for k in ("m", "g", "k_t", "k_r", "I_R", "Ix", "Iy", "Iz")}, delta=0.0)
MG = PLANT.m * PLANT.g
HOVER = (0.0, 0.0, 1.0) + (0.0,) * 9
NAMES = plant.STATE_NAMES


def fly(thrust_of, tau_of, seconds, sensor_params, est_params, z0_est, seed=3, start=HOVER):
    """Fly the plant, sample it each step, estimate; return [(t, estimate - truth, flags)].
    The estimator is fed the sample of t_k and its output compared with the truth at t_k (the
    sensors' one-step delay is the FMU's; here the estimator's own error is measured)."""
    truth, est, fir, rng = start, E.initial_state(z0=z0_est), (), S.seed_state(seed)
    rows = []
    for k in range(int(round(seconds / H))):
        t = k * H
        u, tau = thrust_of(t, truth), tau_of(t)
        rng, normals = S.gaussians(rng, S.N_NOISE)
        reading = S.sample(truth, plant.specific_force(truth, u, PLANT), normals, sensor_params)
        est, fir, out, flags = E.estimate_step(est, fir, reading, H, est_params)
        rows.append((t, [o - s for o, s in zip(out, truth)], flags))
        truth = plant.integrate(truth, t, H, 0.0025, u, tau, 0.0, PLANT)
    return rows


def worst(rows, t_from=0.0):
    return {n: max(abs(e[i]) for t, e, _ in rows if t >= t_from) for i, n in enumerate(NAMES)}


def within(errors, bounds):
    return {n: (errors[n], b) for n, b in bounds.items() if not errors[n] <= b}


# ------------------------------------------------------------------ FIR
def test_fir_is_matlab_fir1_5_01_with_dc_gain_one():
    taps = E.fir_lowpass(5, 0.1)
    assert len(taps) == 6 and sum(taps) == pytest.approx(1.0, abs=1e-15)
    assert taps == pytest.approx(tuple(reversed(taps)), abs=1e-15)  # linear phase
    # fir1(5, 0.1) (= scipy.signal.firwin(6, 0.1), an independent implementation)
    assert taps == pytest.approx((0.02640772, 0.14053136, 0.33306091, 0.33306091, 0.14053136, 0.02640772), abs=5e-9)


def test_fir_passes_a_constant_and_attenuates_fast_noise():
    taps = E.fir_lowpass(5, 0.1)
    history, out = E.fir_fill((1.0, 2.0, 3.0), taps), None
    for _ in range(10):
        history, out = E.fir_push(history, (1.0, 2.0, 3.0), taps)
    assert out == pytest.approx((1.0, 2.0, 3.0), abs=1e-15)
    nyquist = sum(t * (-1) ** k for k, t in enumerate(taps))  # gain at the Nyquist frequency
    assert abs(nyquist) < 0.01


def test_fir_step_response_reaches_the_step_after_the_taps():
    taps = E.fir_lowpass(5, 0.1)
    history = E.fir_fill((0.0, 0.0, 0.0), taps)
    outs = []
    for _ in range(8):
        history, out = E.fir_push(history, (1.0, 0.0, 0.0), taps)
        outs.append(out[0])
    assert outs[0] == pytest.approx(taps[0]) and outs[2] == pytest.approx(sum(taps[:3]))
    assert outs[5] == pytest.approx(1.0, abs=1e-15) and outs[7] == pytest.approx(1.0, abs=1e-15)


def test_fir_design_refuses_a_cutoff_outside_0_1():
    with pytest.raises(ValueError, match="cutoff must be in"):
        E.fir_lowpass(5, 1.0)


# ------------------------------------------------------------------ calibration
def test_calibration_inverts_the_sensor_scale_and_bias():
    for truth in (-3.0, 0.0, 0.7, 9.8):
        reading = tuple(S.imu_axis(truth, s, b, 0.0, 50.0) for s, b in zip(S.ACCEL_SCALE, S.ACCEL_BIAS))
        assert E.calibrate(reading, S.ACCEL_BIAS, S.ACCEL_SCALE) == pytest.approx((truth,) * 3, abs=1e-14)


def test_accelerometer_attitude_in_flu():
    for phi, theta in [(0.3, -0.2), (-0.5, 0.4), (0.0, 0.0)]:
        state = (0.0,) * 6 + (phi, theta, 0.7) + (0.0,) * 3
        a = plant.specific_force(state, MG / (math.cos(phi) * math.cos(theta)), PLANT)  # at rest, thrust along body z
        # at rest J1^T g e3 is the reading: use it directly
        g_body = (-math.sin(theta) * 9.8, math.sin(phi) * math.cos(theta) * 9.8, math.cos(phi) * math.cos(theta) * 9.8)
        assert E.accel_attitude(g_body, 9.8) == pytest.approx((phi, theta), abs=1e-12)
        assert a[2] > 0.0  # body z up: the thrust reads positive


# ------------------------------------------------------------------ gates at their bounds
def test_accelerometer_gate_at_its_bound():
    g, gate = 8.0, 0.25  # |a| in [6, 10] passes; (6, 0, 8) has |a| = 10 exactly
    assert E.accel_gate_open((6.0, 0.0, 8.0), g, gate)
    assert not E.accel_gate_open((6.0, 0.0, math.nextafter(8.0, 9.0)), g, gate)
    assert E.accel_gate_open((0.0, 0.0, 6.0), g, gate)
    assert not E.accel_gate_open((0.0, 0.0, math.nextafter(6.0, 0.0)), g, gate)
    P = E.EstimatorParams()
    assert P.att_gate == 0.002 and P.att_blend == 0.001


def test_sonar_gate_at_its_bounds():
    P = E.EstimatorParams(alt_gate_min=0.5, alt_gate_innovation=0.25)
    assert E.sonar_gate_open(1.25, 1.0, P) and E.sonar_gate_open(0.75, 1.0, P)
    assert not E.sonar_gate_open(math.nextafter(1.25, 2.0), 1.0, P)
    assert not E.sonar_gate_open(math.nextafter(0.75, 0.0), 1.0, P)
    assert not E.sonar_gate_open(0.5, 0.5, P)  # at the floor: no information
    assert E.sonar_gate_open(math.nextafter(0.5, 1.0), 0.5, P)
    D = E.EstimatorParams()
    assert (D.alt_gate_min, D.alt_gate_innovation) == (0.44, 0.3)


@pytest.mark.parametrize("name, bound, value_at, value_beyond", [
    ("z", "vel_gate_alt", None, None),
    ("innov_x", "vel_gate_innovation", 5.0, math.nextafter(5.0, 6.0)),
    ("innov_y", "vel_gate_innovation", -5.0, math.nextafter(-5.0, -6.0)),
    ("phi", "vel_gate_angle", 0.5, math.nextafter(0.5, 1.0)),
    ("theta", "vel_gate_angle", -0.5, math.nextafter(-0.5, -1.0)),
    ("p", "vel_gate_rate", 7.0, math.nextafter(7.0, 8.0)),
    ("q", "vel_gate_rate", -7.0, math.nextafter(-7.0, -8.0)),
])
def test_flow_gate_at_each_bound(name, bound, value_at, value_beyond):
    P = E.EstimatorParams(vel_gate_angle=0.5)
    tame = dict(z=1.0, innov_x=0.0, innov_y=0.0, phi=0.0, theta=0.0, p=0.0, q=0.0)
    assert E.flow_gate_open(P=P, **tame)
    if name == "z":  # "above 0.4 m": strictly
        assert not E.flow_gate_open(P=P, **{**tame, "z": 0.4})
        assert E.flow_gate_open(P=P, **{**tame, "z": math.nextafter(0.4, 1.0)})
        return
    assert E.flow_gate_open(P=P, **{**tame, name: value_at}), (name, bound)
    assert not E.flow_gate_open(P=P, **{**tame, name: value_beyond}), (name, bound)


def test_gates_decide_the_updates_in_a_step():
    P = E.EstimatorParams(accel_bias=(0.0,) * 3, gyro_bias=(0.0,) * 3, accel_scale=(1.0,) * 3, gyro_scale=(1.0,) * 3)
    level = (0.0, 0.0, 0.0, 0.0, 0.0, 9.8)
    state = E.initial_state(z0=1.0)
    _, _, out, flags = E.estimate_step(state, (), level + (1.0, 0.0, 0.0, 0.0), H, P)
    assert flags == (1.0, 1.0, 1.0)
    _, _, out, flags = E.estimate_step(state, (), level + (1.5, 0.0, 0.0, 0.0), H, P)  # sonar 0.5 m off
    assert flags[1] == 0.0 and out[2] == 1.0  # z predicted only (at rest: unchanged)
    _, _, out, flags = E.estimate_step(state, (), level + (1.0, 0.0, 6.0, 0.0), H, P)  # flow 6 m/s off
    assert flags[2] == 0.0 and out[3] == 0.0
    low = E.initial_state(z0=0.3)
    _, _, out, flags = E.estimate_step(low, (), level + (0.44, 0.0, 0.3, 0.0), H, P)  # sonar at its floor, low
    assert flags[1:] == (0.0, 0.0) and out[3] == 0.0
    _, _, out, flags = E.estimate_step(state, (), (0.0, 0.0, 0.0, 0.0, 0.0, 9.0) + (1.0, 0.0, 0.0, 0.0), H, P)
    assert flags[0] == 0.0  # |a| = 9 is not g: no accelerometer blend


# ------------------------------------------------------------------ synthetic flights
HOVER_BOUNDS = dict(x=0.06, y=0.06, z=0.015, vx=0.1, vy=0.1, vz=0.06, phi=2e-3, theta=2e-3, psi=2e-3,
                    p=0.01, q=0.01, r=0.01)


def test_converges_on_a_noisy_hover_with_bias():
    """Hover at 1 m with the default noise, biases and calibration (cancelling), the altitude
    estimate starting 0.2 m low: after 5 s every error is within HOVER_BOUNDS (10 s)."""
    rows = fly(lambda t, s: MG, lambda t: (0.0, 0.0, 0.0), 10.0, S.SensorParams(), E.EstimatorParams(), 0.8)
    assert not within(worst(rows, 5.0), HOVER_BOUNDS)
    assert all(f[1] == 1.0 and f[2] == 1.0 for t, _, f in rows)  # sonar and flow within their gates


def test_converges_on_a_noisy_altitude_step():
    """A thrust pulse (+20 % for 0.5 s, -20 % for 0.5 s from t = 1 s) lifts the vehicle by 0.49 m:
    during the step the altitude error stays below 0.05 m, from t = 4 s within HOVER_BOUNDS."""
    def thrust(t, s):
        return MG * (1.2 if 1.0 <= t < 1.5 else (0.8 if 1.5 <= t < 2.0 else 1.0))
    rows = fly(thrust, lambda t: (0.0, 0.0, 0.0), 8.0, S.SensorParams(), E.EstimatorParams(), 1.0)
    assert max(abs(e[2]) for _, e, _ in rows) < 0.05
    assert not within(worst(rows, 4.0), HOVER_BOUNDS)


def test_calibration_error_shows_as_a_bounded_attitude_offset():
    """An accelerometer x bias the estimator does not know (0.098 m/s2 = 0.01 g) tilts the
    accelerometer attitude by 0.01 rad: the complementary filter follows it slowly (the gate is
    open only while |a| ~ g), and the estimate must move towards it, not away."""
    sensor = S.SensorParams(noise_scale=0.0, accel_bias=(S.ACCEL_BIAS[0] + 0.098, *S.ACCEL_BIAS[1:]))
    rows = fly(lambda t, s: MG, lambda t: (0.0, 0.0, 0.0), 10.0, sensor, E.EstimatorParams(), 1.0)
    theta_err = [e[7] for _, e, _ in rows]
    assert -0.0101 < theta_err[-1] < -0.005  # asin(-0.01) = -0.0100: about 0.7 of the way after 10 s
    assert all(b <= a + 1e-12 for a, b in zip(theta_err, theta_err[1:]))


# The package's velocity prediction uses 0.2 of the measured acceleration, so in a manoeuvre the
# velocity lags the truth until the flow corrects it (about 0.8 a h (1 - K) / K, K ~ 0.13): about
# 0.1 m/s at 2 m/s2. With the whole acceleration (vel_accel_gain = 1) the lag is the filter's own.
MANOEUVRE_BOUNDS = dict(x=0.15, y=0.15, z=0.005, vx=0.12, vy=0.12, vz=0.01, phi=4e-3, theta=4e-3, psi=2e-3,
                        p=1e-12, q=1e-12, r=1e-12)
MANOEUVRE_BOUNDS_FULL_ACCEL = {**MANOEUVRE_BOUNDS, "x": 0.015, "y": 0.015, "vx": 0.01, "vy": 0.01}


def _manoeuvre(vel_accel_gain):
    k_r = PLANT.k_r  # the rate follows tau / k_r within a few ms

    def tau(t):
        if t < 1.0:
            return (0.0, 0.0, 0.0)
        s = t - 1.0
        return (k_r * 0.4 * math.cos(2 * s), k_r * 0.225 * math.cos(1.5 * s), k_r * 0.3 * math.sin(s))

    sensor = S.SensorParams(noise_scale=0.0, accel_bias=(0.0,) * 3, gyro_bias=(0.0,) * 3)
    est = E.EstimatorParams(accel_bias=(0.0,) * 3, gyro_bias=(0.0,) * 3, vel_accel_gain=vel_accel_gain)
    return fly(lambda t, s: MG / (math.cos(s[6]) * math.cos(s[7])), tau, 10.0, sensor, est, 1.0)


@pytest.mark.parametrize("gain, bounds", [(0.2, MANOEUVRE_BOUNDS), (1.0, MANOEUVRE_BOUNDS_FULL_ACCEL)])
def test_zero_noise_zero_bias_estimate_tracks_a_manoeuvre(gain, bounds):
    """Roll 0.2 sin(2t), pitch 0.15 sin(1.5t), yaw rate 0.3 sin(t) rad/s from t = 1 s, thrust
    holding the altitude: with no noise and no bias the estimate stays within the bounds of the
    truth for 10 s (rates exact: the calibrated gyro is the truth; the angles lag by the forward
    Euler step, about h x 0.4 rad/s)."""
    rows = _manoeuvre(gain)
    errors = worst(rows)
    assert not within(errors, bounds), errors
    flags = [f for t, _, f in rows if t > 2.0]
    assert {f[0] for f in flags} == {0.0, 1.0}  # the accelerometer gate opened and closed
    assert all(f[2] == 1.0 for f in flags)  # flow used throughout (angles, rates within the gates)


def test_the_fir_starts_from_the_at_rest_reading_not_the_first_sample():
    """In a co-simulation the first sample is often taken before any thrust acts (a free-fall
    reading of 0): only the first tap's share of it reaches the altitude filter."""
    P = E.EstimatorParams(accel_bias=(0.0,) * 3, gyro_bias=(0.0,) * 3, accel_scale=(1.0,) * 3, gyro_scale=(1.0,) * 3)
    _, history, out, _ = E.estimate_step(E.initial_state(z0=0.0), (), (0.0,) * 6 + (0.44, 0.0, 0.0, 0.0), H, P)
    taps = E.fir_lowpass(5, 0.1)
    assert out[5] == pytest.approx(-H * P.g * taps[0], rel=1e-12)  # vz after one step
    assert history == (0.0, 0.0, 0.0) + (0.0, 0.0, P.g) * 5


def test_the_kalman_filters_are_the_textbook_equations():
    """Level, no rotation (no gyro, no blend: the attitude stays exactly 0): the altitude filter against the
    matrix form x = A x + B u, P = A P A^T + G Q G^T, K = P C^T (C P C^T + R)^-1, x += K (y - C x),
    P = (I - K C) P, and the velocity filter (x axis) against its scalar form, written with numpy;
    inputs: the FIR of the accelerometer (history at rest: g)."""
    import numpy as np

    P = E.EstimatorParams(accel_bias=(0.0,) * 3, gyro_bias=(0.0,) * 3, accel_scale=(1.0,) * 3, gyro_scale=(1.0,) * 3,
                          att_blend=0.0)  # no accelerometer attitude: the angles stay exactly 0
    taps = np.array(E.fir_lowpass(5, 0.1))
    n = 300
    t = np.arange(n) * H
    acc_x, acc_z = 0.3 * np.sin(3 * t), P.g + 0.5 * np.cos(2 * t)
    sonar = 1.0 + 0.1 * np.sin(1.3 * t)  # inside the 0.3 m gate, above the floor
    flow = 0.2 * np.cos(0.7 * t)
    state, fir = E.initial_state(z0=1.0, alt_p0=10.0, vel_p0=1.0), ()
    got = []
    for k in range(n):
        readings = (0.0, 0.0, 0.0, acc_x[k], 0.0, acc_z[k], sonar[k], 0.0, flow[k], 0.0)
        state, fir, out, flags = E.estimate_step(state, fir, readings, H, P)
        assert flags == (flags[0], 1.0, 1.0) and out[6] == 0.0 and out[7] == 0.0
        got.append((out[2], out[5], out[3], state[9], state[10], state[11], state[12]))
    got = np.array(got)

    def filtered(signal, rest):
        padded = np.concatenate([np.full(len(taps) - 1, rest), signal])
        return np.convolve(padded, taps, mode="valid")

    a, b = np.array([[1.0, H], [0.0, 1.0]]), np.array([0.0, H])
    c, gqg = np.array([[1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, P.alt_q]])
    x, cov = np.array([1.0, 0.0]), 10.0 * np.eye(2)
    v, pv = 0.0, 1.0
    expected = []
    for u, ax, y, f in zip(filtered(acc_z, P.g) - P.g, filtered(acc_x, 0.0), sonar, flow):
        x, cov = a @ x + b * u, a @ cov @ a.T + gqg
        gain = cov @ c.T @ np.linalg.inv(c @ cov @ c.T + P.alt_r)
        x, cov = x + (gain @ (np.array([y]) - c @ x)), (np.eye(2) - gain @ c) @ cov
        v, pv = v + H * P.vel_accel_gain * ax, pv + P.vel_q
        kv = pv / (pv + P.vel_r)
        v, pv = v + kv * (f - v), (1.0 - kv) * pv
        expected.append((x[0], x[1], v, cov[0, 0], cov[0, 1], cov[1, 1], pv))
    np.testing.assert_allclose(got, np.array(expected), rtol=1e-10, atol=1e-12)
