"""Sensor models (uavcosim_fmus.core.sensors): noise statistics, exact bias/scale/saturation,
sonar floor, pressure, the optical-flow rotation term in FLU, and the seeded generator."""
import math

import numpy as np
import pytest

from uavcosim_fmus.core import sensors as S
from uavcosim_fmus.core.rotations import body_to_inertial

N = 100_000
# a state well inside every range: 2 m up (sonar above its floor), moving, rotating, tilted
STATE = (0.3, -0.4, 2.0, 0.5, -0.3, 0.1, 0.05, -0.04, 0.7, 0.2, -0.3, 0.1)
ACC = (0.4, -0.2, 9.7)


def noiseless(**over) -> S.SensorParams:
    return S.SensorParams(noise_scale=0.0, **over)


def draw_samples(P, n=N, seed=5):
    state = S.seed_state(seed)
    rows = []
    for _ in range(n):
        state, normals = S.gaussians(state, S.N_NOISE)
        rows.append(S.sample(STATE, ACC, normals, P))
    return np.array(rows)


def test_noise_mean_and_sigma_match_the_parameters_within_3_percent_over_1e5_samples():
    sigmas = dict(gyro_sigma=(1.5e-3, 2.0e-3, 1.0e-3), accel_sigma=(0.21, 0.19, 0.27), sonar_sigma=0.02,
                  pressure_sigma=1.5, flow_sigma=0.05)
    P = S.SensorParams(noise_scale=1.0, **sigmas)
    expected_sigma = (*sigmas["gyro_sigma"], *sigmas["accel_sigma"], 0.02, 1.5, 0.05, 0.05)
    clean = np.array(S.sample(STATE, ACC, [0.0] * S.N_NOISE, P))
    rows = draw_samples(P)
    noise = rows - clean
    for ch, name in enumerate(S.NOISE_CHANNELS):
        assert abs(noise[:, ch].mean()) <= 0.03 * expected_sigma[ch], name
        assert noise[:, ch].std() == pytest.approx(expected_sigma[ch], rel=0.03), name
    # ten independent channels: no two of them share a stream
    corr = np.corrcoef(noise.T)
    assert np.max(np.abs(corr - np.eye(S.N_NOISE))) < 0.02


def test_noise_scale_multiplies_every_sigma():
    base = draw_samples(S.SensorParams(), n=2000)
    doubled = draw_samples(S.SensorParams(noise_scale=2.0), n=2000)
    clean = np.array(S.sample(STATE, ACC, [0.0] * S.N_NOISE, S.SensorParams()))
    np.testing.assert_allclose(doubled - clean, 2.0 * (base - clean), rtol=1e-9, atol=1e-9)


def test_gaussians_are_standard_normal_and_tails_are_finite():
    _, z = S.gaussians(S.seed_state(1), 2 * N)
    z = np.array(z)
    assert abs(z.mean()) < 0.01 and z.std() == pytest.approx(1.0, rel=0.01)
    assert np.isfinite(z).all() and abs(np.mean(z ** 4) - 3.0) < 0.1  # kurtosis of a normal
    assert abs(np.mean(np.abs(z) > 2.0) - 0.0455) < 0.003  # two-sided 2-sigma tail


def test_bias_and_scale_are_applied_exactly():
    P = noiseless(gyro_scale=(2.0, 0.5, 1.25), gyro_bias=(0.5, -0.25, 0.125),
                  accel_scale=(1.5, 0.75, 4.0), accel_bias=(-1.0, 2.0, 0.5))
    state = (0.0,) * 9 + (0.25, 1.0, -2.0)
    out = S.sample(state, (2.0, -4.0, 1.0), [1.0] * S.N_NOISE, P)
    assert out[:6] == (1.0, 0.25, -2.375, 2.0, -1.0, 4.5)


def test_imu_saturates_exactly_at_the_limits():
    P = noiseless(gyro_scale=(1.0,) * 3, gyro_bias=(0.0,) * 3, accel_scale=(1.0,) * 3, accel_bias=(0.0,) * 3)
    just_in_g, just_in_a = math.nextafter(10.0, 0.0), math.nextafter(50.0, 0.0)
    for truth_g, truth_a, want_g, want_a in [
        (10.0, 50.0, 10.0, 50.0), (just_in_g, just_in_a, just_in_g, just_in_a),
        (math.nextafter(10.0, 11.0), math.nextafter(50.0, 51.0), 10.0, 50.0), (1e6, 1e6, 10.0, 50.0),
        (-10.0, -50.0, -10.0, -50.0), (-just_in_g, -just_in_a, -just_in_g, -just_in_a), (-1e6, -1e6, -10.0, -50.0),
    ]:
        state = (0.0,) * 9 + (truth_g,) * 3
        out = S.sample(state, (truth_a,) * 3, [0.0] * S.N_NOISE, P)
        assert out[:3] == (want_g,) * 3 and out[3:6] == (want_a,) * 3, (truth_g, truth_a)
    assert S.ACCEL_LIMIT == 50.0 and S.GYRO_LIMIT == 10.0


def test_saturation_applies_after_bias_and_noise():
    assert S.imu_axis(9.0, 1.0, 0.5, 0.6, 10.0) == 10.0  # 10.1 -> 10
    assert S.imu_axis(-9.0, 1.0, -0.5, -0.6, 10.0) == -10.0


def test_sonar_is_floored_at_044_m_and_reads_z_up():
    P = noiseless()
    def at(z):
        return S.sample((0.0, 0.0, z) + (0.0,) * 9, (0.0, 0.0, 9.8), [0.0] * S.N_NOISE, P)[6]
    assert P.sonar_floor == 0.44
    assert at(0.0) == 0.44 and at(-1.0) == 0.44 and at(0.44) == 0.44 and at(0.2) == 0.44
    assert at(0.45) == 0.45 and at(1.7) == 1.7
    assert S.sonar(0.43, 0.02, 0.44) == 0.45  # noise can lift a reading over the floor, never below it
    assert S.sonar(0.5, -0.2, 0.44) == 0.44


def test_pressure_falls_with_altitude():
    assert S.pressure(0.0, 0.0, S.PRESSURE_P0, S.PRESSURE_GRADIENT) == 101270.95
    assert S.pressure(2.0, 0.0, S.PRESSURE_P0, S.PRESSURE_GRADIENT) == pytest.approx(101270.95 - 24.034, abs=1e-9)
    # MathWorks: p0 + 12.017 z_NED, z_NED = -z
    assert S.pressure(1.3, 0.0, S.PRESSURE_P0, S.PRESSURE_GRADIENT) == pytest.approx(101270.95 + 12.017 * (-1.3), abs=1e-9)


def test_optical_flow_is_the_apparent_ground_motion_of_a_downward_camera():
    """Level flight, any heading: the ground point below is r = (0, 0, -h) in body axes; it moves
    relative to the body at r' = -v_b - omega x r; the flow reading is -r' (k = 1)."""
    for psi, p, q in [(0.7, 0.2, -0.3), (-2.0, -1.0, 0.5), (0.0, 0.0, 0.0)]:
        state = (0.0, 0.0, 1.5, 0.4, -0.7, 0.2, 0.0, 0.0, psi, p, q, 0.3)
        R = np.array(body_to_inertial(0.0, 0.0, psi))
        v_b = R.T @ np.array(state[3:6])
        rel = -v_b - np.cross([p, q, 0.3], [0.0, 0.0, -1.5])
        np.testing.assert_allclose(S.optical_flow(state, 1.0), -rel[:2], atol=1e-15)
        np.testing.assert_allclose(S.optical_flow(state, 0.0), v_b[:2], atol=1e-15)


def test_optical_flow_in_flu_is_mathworks_frd_formula_with_each_sign_changed():
    """MathWorks (FRD): (u + 0.8 h q, v - 0.8 h p). FRD -> FLU: u same, v -> -v, p same, q -> -q."""
    state = STATE
    R = np.array(body_to_inertial(*state[6:9]))
    u, v, _ = R.T @ np.array(state[3:6])
    h, p, q = state[2], state[9], state[10]
    u_frd, v_frd, p_frd, q_frd = u, -v, p, -q
    flow_frd = (u_frd + 0.8 * h * q_frd, v_frd - 0.8 * h * p_frd)
    fx, fy = S.optical_flow(state, S.FLOW_ROTATION_GAIN)
    assert (fx, -fy) == pytest.approx(flow_frd, abs=1e-15)


def test_mathworks_numbers_in_our_frame():
    assert S.ACCEL_BIAS == (0.09, 0.06, -0.337) and S.GYRO_BIAS == (-0.0095, 0.0075, -0.0015)
    # sigma = sqrt(P / Ts), Ts = 5 ms: 0.19 ... 0.27 m/s2 and about 1.5e-3 rad/s
    assert S.ACCEL_SIGMA == pytest.approx((0.208806, 0.192873, 0.273130), abs=1e-6)
    assert S.GYRO_SIGMA == pytest.approx((1.46287e-3, 1.61245e-3, 1.54272e-3), rel=1e-5)


def test_splitmix64_matches_the_published_sequence():
    """SplitMix64 from state 0: the reference sequence of Vigna's splitmix64.c."""
    state, outs = 0, []
    for _ in range(3):
        state, z = S.splitmix64(state)
        outs.append(z)
    assert outs == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_same_seed_same_stream_bit_for_bit_and_different_seeds_differ():
    a = draw_samples(S.SensorParams(), n=500, seed=41)
    b = draw_samples(S.SensorParams(), n=500, seed=41)
    c = draw_samples(S.SensorParams(), n=500, seed=42)
    assert a.tobytes() == b.tobytes()
    assert not np.any(a == c)  # every noisy reading differs
    assert S.seed_state(41) != S.seed_state(42) and 0 <= S.seed_state(2**31 - 1) < 2**64


def test_a_generator_state_continues_the_stream():
    s0 = S.seed_state(7)
    s1, first = S.gaussians(s0, 10)
    _, second = S.gaussians(s1, 10)
    _, both = S.gaussians(s0, 20)
    assert both == first + second
