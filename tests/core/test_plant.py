import math
import random

import numpy as np
import pytest

from uavcosim_fmus.core import plant, rotations
from uavcosim_fmus.core.params import vehicle

V = vehicle("paper")


def params(**over):
    kw = {k: V[k] for k in ("m", "g", "k_t", "k_r", "I_R", "Ix", "Iy", "Iz", "delta")}
    kw.update(over)
    return plant.PlantParams(**kw)


def reference_derivative(state, t, thrust, tau, Omega, P):
    """Eq 1-3 written independently, in matrix/cross-product form with numpy."""
    s = np.array(state)
    vel, att, nu = s[3:6], s[6:9], s[9:12]
    J1 = np.array(rotations.body_to_inertial(*att))
    e3 = np.array([0, 0, 1.0])
    acc = -P.g * e3 + thrust / P.m * J1 @ e3 - P.k_t / P.m * vel
    phi, theta, _ = att
    J2 = np.array([[1, math.sin(phi) * math.tan(theta), math.cos(phi) * math.tan(theta)],
                   [0, math.cos(phi), -math.sin(phi)],
                   [0, math.sin(phi) / math.cos(theta), math.cos(phi) / math.cos(theta)]])
    I = np.diag([P.Ix, P.Iy, P.Iz])
    h = math.sin(t) * np.array([1.0, 0.8, 0.6])
    nudot = np.linalg.solve(I, -np.cross(nu, I @ nu) - P.I_R * np.cross(nu, e3) * Omega - P.k_r * nu + np.array(tau)) + h * P.delta
    return np.concatenate([vel, acc, J2 @ nu, nudot])


def test_state_derivative_matches_independent_transcription():
    rng = random.Random(7)
    for P in (params(), params(k_t=0.01, I_R=1.0209e-7)):
        for _ in range(300):
            state = tuple(rng.uniform(-2, 2) for _ in range(6)) + (rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3), rng.uniform(-3, 3)) + tuple(rng.uniform(-5, 5) for _ in range(3))
            t, thrust = rng.uniform(0, 30), rng.uniform(0, 1.5)
            tau = tuple(rng.uniform(-1e-3, 1e-3) for _ in range(3))
            Omega = rng.uniform(-50, 50)
            got = plant.state_derivative(state, t, thrust, tau, Omega, P)
            np.testing.assert_allclose(got, reference_derivative(state, t, thrust, tau, Omega, P), rtol=1e-12, atol=1e-12)


def test_hover_is_an_equilibrium_at_thrust_mg():
    P = params(delta=0.0)
    d = plant.state_derivative((0.0,) * 12, 0.0, P.m * P.g, (0, 0, 0), 0.0, P)
    assert d == pytest.approx((0.0,) * 12, abs=1e-15)
    s = plant.integrate((0.0,) * 12, 0.0, 1.0, 0.0025, P.m * P.g, (0, 0, 0), 0.0, P)
    assert s == pytest.approx((0.0,) * 12, abs=1e-12)


def test_free_fall_matches_minus_g_t2_over_2():
    P = params(delta=0.0)
    s = (0.0,) * 12
    for k in range(200):  # 1 s in 5 ms steps
        s = plant.integrate(s, k * 0.005, 0.005, 0.0025, 0.0, (0, 0, 0), 0.0, P)
    assert s[2] == pytest.approx(-P.g * 1.0 ** 2 / 2, rel=1e-12)
    assert s[5] == pytest.approx(-P.g, rel=1e-12)


def test_pure_roll_torque_gives_tau_over_Ix():
    P = params(delta=0.0)
    d = plant.state_derivative((0.0,) * 12, 0.0, P.m * P.g, (2e-4, 0, 0), 0.0, P)
    assert d[9] == pytest.approx(2e-4 / P.Ix, rel=1e-14)
    assert d[10] == d[11] == 0.0
    # with a rate present the drag term -k_r p / Ix adds, exactly
    s = (0.0,) * 9 + (1.5, 0.0, 0.0)
    d = plant.state_derivative(s, 0.0, P.m * P.g, (2e-4, 0, 0), 0.0, P)
    assert d[9] == pytest.approx((2e-4 - P.k_r * 1.5) / P.Ix, rel=1e-14)


def test_rk4_is_fourth_order():
    P = params()
    s0 = (0, 0, 0, 0.1, 0, 0, 0.1, -0.1, 0.2, 1.0, -0.5, 0.3)
    tau = (1e-4, -5e-5, 2e-5)
    ref = plant.integrate(s0, 0.0, 0.02, 1e-5, 0.7, tau, 3.0, P)
    errs = [max(abs(a - b) for a, b in zip(plant.integrate(s0, 0.0, 0.02, hs, 0.7, tau, 3.0, P), ref)) for hs in (0.0005, 0.00025)]
    assert 12 < errs[0] / errs[1] < 20  # 2^4 = 16


def test_substeps_divide_the_step_evenly():
    assert plant.substeps(0.005, 0.0025) == 2
    assert plant.substeps(0.005, 0.001) == 5
    assert plant.substeps(0.0001, 0.0025) == 1
    assert plant.substeps(0.005, 0.003) == 2


def test_singular_attitude_raises():
    s = (0.0,) * 7 + (math.pi / 2,) + (0.0,) * 4
    with pytest.raises(rotations.EulerSingularityError):
        plant.state_derivative(s, 0.0, 0.6, (0, 0, 0), 0.0, params())


# ------------------------------------------------------------------ specific force (accelerometer truth)
def test_specific_force_hovering_level_is_plus_g_on_body_z():
    P = params(delta=0.0)
    assert plant.specific_force((0.0,) * 12, P.m * P.g, P) == (0.0, 0.0, P.g)


def test_specific_force_in_a_tilted_hover_is_thrust_over_m_along_body_z():
    """Tilted and at rest the proof mass feels only the thrust: (0, 0, u/m) whatever the attitude;
    its inertial direction J1 e3 is what tilts, which the reference check below covers."""
    P = params(delta=0.0)
    phi, theta, psi = 0.3, -0.2, 1.1
    u = P.m * P.g / (math.cos(phi) * math.cos(theta))  # vertical balance
    state = (1.0, 2.0, 3.0, 0.0, 0.0, 0.0, phi, theta, psi, 0.0, 0.0, 0.0)
    f = plant.specific_force(state, u, P)
    assert f[0] == 0.0 and f[1] == 0.0 and f[2] == pytest.approx(u / P.m, rel=1e-15)
    R = np.array(rotations.body_to_inertial(phi, theta, psi))
    assert (R @ np.array(f))[2] == pytest.approx(P.g, rel=1e-14)  # the vertical part carries the weight


def test_specific_force_is_body_acceleration_plus_gravity_with_drag():
    """f = J1^T (eta1'' + g e3), eta1'' from the independent transcription, with drag k_t > 0."""
    rng = random.Random(11)
    P = params(k_t=0.05, delta=0.0)
    for _ in range(200):
        state = tuple(rng.uniform(-2, 2) for _ in range(6)) + (rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3),
                                                                 rng.uniform(-3, 3)) + (0.0,) * 3
        thrust = rng.uniform(0, 1.5)
        acc = reference_derivative(state, 0.0, thrust, (0, 0, 0), 0.0, P)[3:6]
        R = np.array(rotations.body_to_inertial(*state[6:9]))
        expected = R.T @ (acc + np.array([0, 0, P.g]))
        np.testing.assert_allclose(plant.specific_force(state, thrust, P), expected, rtol=1e-12, atol=1e-13)


def test_specific_force_drag_term_opposes_body_velocity():
    P = params(k_t=0.1, delta=0.0)
    state = (0.0,) * 3 + (2.0, 0.0, 0.0) + (0.0,) * 6  # level, moving along +x at 2 m/s, no thrust
    assert plant.specific_force(state, 0.0, P) == pytest.approx((-0.1 / P.m * 2.0, 0.0, 0.0), abs=1e-15)


def test_integrate_is_rk4_step_repeated_bit_for_bit():
    """integrate's hoisted constants (issue 23) change no bit of the result: the same operations."""
    rng = random.Random(23)
    for _ in range(200):
        P = params(Ix=V["Ix"] * rng.uniform(0.8, 1.25), delta=rng.uniform(0, 0.3))
        s = tuple(rng.uniform(-2, 2) for _ in range(6)) + tuple(rng.uniform(-1.2, 1.2) for _ in range(3)) \
            + tuple(rng.uniform(-1, 1) for _ in range(3))
        t, thrust, Omega = rng.uniform(0, 50), rng.uniform(0, 2), rng.uniform(-0.5, 0.5)
        tau = tuple(rng.uniform(-1e-3, 1e-3) for _ in range(3))
        step, sub = rng.choice([(0.005, 0.0025), (0.005, 0.001), (0.0001, 0.0025)])
        n = plant.substeps(step, sub)
        expected = s
        for i in range(n):
            expected = plant.rk4_step(expected, t + i * (step / n), step / n, thrust, tau, Omega, P)
        assert plant.integrate(s, t, step, sub, thrust, tau, Omega, P) == expected
