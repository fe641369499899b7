import math
import random

import numpy as np
import pytest

from uavcosim_fmus.core import attitude_control as ac
from uavcosim_fmus.core.params import vehicle
from uavcosim_fmus.core.rotations import euler_rates

V = vehicle("paper")
INERTIA = dict(Ix=V["Ix"], Iy=V["Iy"], Iz=V["Iz"])
I = np.array([V["Ix"], V["Iy"], V["Iz"]])


def regressors(nu, Omega):
    p, q, r = nu
    f = np.array([(I[1] - I[2]) / I[0] * q * r, (I[2] - I[0]) / I[1] * p * r, (I[0] - I[1]) / I[2] * p * q])
    g1 = Omega * np.array([-q / I[0], p / I[1], 0.0])
    g2 = -np.array(nu) / I
    return f, g1, g2


def test_angle_to_rate_gives_J2_inverse_of_scaled_angle_error():
    att, ref = (0.1, -0.2, 0.3), (0.15, -0.1, 0.2)
    nu2d = ac.angle_to_rate(ref, att, 10.0)
    # J2 nu2d must equal the commanded Euler-angle rates K (ref - att)
    assert euler_rates(att[0], att[1], *nu2d) == pytest.approx(tuple(10.0 * (r - a) for r, a in zip(ref, att)), rel=1e-12)


def test_angle_to_rate_takes_the_short_way_round_in_yaw():
    nu2d = ac.angle_to_rate((0, 0, math.pi - 0.1), (0, 0, -math.pi + 0.1), 1.0)
    assert nu2d[2] == pytest.approx(-0.2)


def test_effective_alpha():
    assert ac.effective_alpha(1000.0, 0.005, ac.ALPHA_AS_GIVEN) == 1000.0
    assert ac.effective_alpha(1000.0, 0.005, ac.ALPHA_ZOH_EXACT) == pytest.approx((1 - math.exp(-5)) / 0.005)
    assert ac.effective_alpha(1000.0, 0.005, ac.ALPHA_ZOH_EXACT) == pytest.approx(198.65, abs=0.01)
    # in the continuous limit both agree
    assert ac.effective_alpha(1000.0, 1e-7, ac.ALPHA_ZOH_EXACT) == pytest.approx(1000.0, rel=1e-3)
    with pytest.raises(ValueError):
        ac.effective_alpha(1.0, 0.005, 2)


def random_case(rng):
    nu = tuple(rng.uniform(-2, 2) for _ in range(3))
    nud = tuple(rng.uniform(-2, 2) for _ in range(3))
    return nu, nud, rng.uniform(-20, 20), tuple(rng.uniform(-1, 1) for _ in range(3)), (rng.uniform(0, 0.02), rng.uniform(0, 0.05), rng.uniform(0, 0.5))


def test_cas_torque_against_eq27():
    rng = random.Random(3)
    for _ in range(100):
        nu, nud, Omega, h, est = random_case(rng)
        f, g1, g2 = regressors(nu, Omega)
        expected = I * (-300.0 * (np.array(nu) - nud) - f - g1 * est[0] - g2 * est[1] - np.array(h) * est[2])
        got = ac.cas_torque(nu2=nu, nu2d=nud, estimates=est, Omega=Omega, h=h, alpha=300.0, **INERTIA)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-16)


def test_nas_torque_uses_hat_minus_rho():
    rng = random.Random(4)
    lam = (1e-4, 3e-5, 20.0)
    for _ in range(100):
        nu, nud, Omega, h, est = random_case(rng)
        rho = ac.nas_rho(nu2=nu, Omega=Omega, h=h, lam=lam, **INERTIA)
        f, g1, g2 = regressors(nu, Omega)
        eff = np.array(est) - rho
        expected = I * (-300.0 * (np.array(nu) - nud) - f - g1 * eff[0] - g2 * eff[1] - np.array(h) * eff[2])
        got = ac.nas_torque(nu2=nu, nu2d=nud, estimates=est, rho=rho, Omega=Omega, h=h, alpha=300.0, **INERTIA)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-16)


def test_known_parameters_cancel_the_model_exactly():
    # With true parameters as estimates, plant rate derivative under the CAS torque is -alpha e.
    nu, nud, Omega, h = (0.4, -0.3, 0.2), (0.1, 0.0, -0.1), 7.0, (0.5, 0.4, 0.3)
    true = (V["I_R"], V["k_r"], V["delta"])
    tau = np.array(ac.cas_torque(nu2=nu, nu2d=nud, estimates=true, Omega=Omega, h=h, alpha=300.0, **INERTIA))
    f, g1, g2 = regressors(nu, Omega)
    nudot = f + g1 * true[0] + g2 * true[1] + np.array(h) * true[2] + tau / I
    np.testing.assert_allclose(nudot, -300.0 * (np.array(nu) - nud), rtol=1e-10)


def test_cas_adaptation_moves_estimates_toward_the_truth():
    # Plant with true delta > estimate: nu2 runs ahead of the reference model along h, so nu~^T h > 0.
    h = (0.8, 0.64, 0.48)
    nu_model = (0.0, 0.0, 0.0)
    nu = tuple(0.01 * x for x in h)  # the error the under-estimate produces, along +h
    rates = ac.cas_estimate_rates(nu2=nu, nu2_model=nu_model, Omega=5.0, h=h, gamma=(1.0, 1.0, 1.0), **INERTIA)
    assert rates[2] > 0
    # drag under-estimated: measured rates decay faster than the model -> nu~ opposite to nu -> k_r^ grows
    nu, nu_model = (0.9, 0.0, 0.0), (1.0, 0.0, 0.0)
    assert ac.cas_estimate_rates(nu2=nu, nu2_model=nu_model, Omega=0.0, h=(0, 0, 0), gamma=(1, 1, 1), **INERTIA)[1] > 0


def test_nas_adaptation_moves_estimates_toward_the_truth():
    # delta under-estimated -> nu2 above nu2d along h -> e^T h > 0 -> delta^ grows
    h = (0.8, 0.64, 0.48)
    rates = ac.nas_estimate_rates(nu2=tuple(0.01 * x for x in h), nu2d=(0, 0, 0), Omega=0.0, h=h, alpha=300.0, lam=(1, 1, 1), **INERTIA)
    assert rates[2] > 0
    # drag under-estimated -> rates fall short of a positive demand -> e < 0 along nu -> k_r^ grows
    rates = ac.nas_estimate_rates(nu2=(0.9, 0, 0), nu2d=(1.0, 0, 0), Omega=0.0, h=(0, 0, 0), alpha=300.0, lam=(1, 1, 1), **INERTIA)
    assert rates[1] > 0


def numeric_gradient(fun, nu, eps=1e-6):
    return np.array([(fun(tuple(np.add(nu, eps * e))) - fun(tuple(np.subtract(nu, eps * e)))) / (2 * eps) for e in np.eye(3)])


def test_rho2_and_rho3_satisfy_eq36_exactly():
    lam = (1e-4, 3e-5, 20.0)
    h, Omega = (0.3, 0.24, 0.18), 4.0
    for nu in [(0.3, -0.2, 0.5), (1.5, 0.7, -0.9)]:
        rho = lambda i: (lambda v: ac.nas_rho(nu2=v, Omega=Omega, h=h, lam=lam, **INERTIA)[i])
        _, _, g2 = regressors(nu, Omega)
        np.testing.assert_allclose(numeric_gradient(rho(1), nu), -lam[1] * g2, rtol=1e-6)
        np.testing.assert_allclose(numeric_gradient(rho(2), nu), -lam[2] * np.array(h), rtol=1e-6)


def test_rho1_is_the_gradient_part_of_minus_lambda1_g1():
    """g1 has nonzero curl, so no rho1 satisfies Eq 36; ours matches its symmetric (gradient) part."""
    lam, Omega = (100.0, 1e-5, 2.0), 3.0
    nu = (0.4, -0.6, 0.2)
    grad = numeric_gradient(lambda v: ac.nas_rho(nu2=v, Omega=Omega, h=(0, 0, 0), lam=lam, **INERTIA)[0], nu)
    _, g1, _ = regressors(nu, Omega)
    target = -lam[0] * g1  # = lam1 Omega (q/Ix, -p/Iy, 0)
    # the target field (a q, -b p) has curl -(a + b) != 0: not a gradient
    a, b = lam[0] * Omega / I[0], lam[0] * Omega / I[1]
    assert target[0] == pytest.approx(a * nu[1]) and target[1] == pytest.approx(-b * nu[0])
    # our rho1 = ((a - b)/2) p q: gradient ((a-b)/2 q, (a-b)/2 p, 0), the symmetric part of the field
    np.testing.assert_allclose(grad, [(a - b) / 2 * nu[1], (a - b) / 2 * nu[0], 0.0], rtol=1e-6, atol=1e-9)


def test_reference_model_step_decays_as_the_sampled_loop():
    m = ac.reference_model_step((1.0, 0.0, -1.0), (0.0, 0.0, 0.0), 198.65, 0.005)
    assert m == pytest.approx((1 - 198.65 * 0.005, 0.0, -(1 - 198.65 * 0.005)))


# ------------------------------------------------------------------ saturation-aware options
def test_advance_is_forward_euler_and_a_held_step_keeps_the_estimates_exactly():
    est, rates, T = (1.2e-7, 0.013, 0.31), (3e-9, -0.4, 25.0), 0.005
    assert ac.advance_estimates(est, rates, T) == tuple(e + T * d for e, d in zip(est, rates))  # the paper's law
    assert ac.advance_estimates(est, rates, T, hold=False) == ac.advance_estimates(est, rates, T)
    assert ac.advance_estimates(est, rates, T, hold=True) == est


def test_projection_leaves_an_estimate_in_its_range_bit_for_bit():
    rng = random.Random(3)
    for _ in range(1000):
        est = (rng.uniform(0.0, 1e-6), rng.uniform(0.0, 0.04), rng.uniform(-2.0, 2.0))
        assert ac.project_estimates(est, 0.04, 2.0) == est
    assert ac.project_estimates((0.0, 0.0, -2.0), 0.04, 2.0) == (0.0, 0.0, -2.0)  # the bounds belong to the range
    assert ac.project_estimates((0.0, 0.04, 2.0), 0.04, 2.0) == (0.0, 0.04, 2.0)


def test_projection_clips_what_leaves_the_range_to_its_bound():
    assert ac.project_estimates((-1e-9, -0.015, 530.0), 0.04, 2.0) == (0.0, 0.0, 2.0)  # the fault flight's runaways
    assert ac.project_estimates((5e-7, 3.0, -45.0), 0.04, 2.0) == (5e-7, 0.04, -2.0)


def test_a_projected_estimate_never_leaves_its_range_under_any_adaptation():
    """Projected after every step of a random, wild adaptation, CAS-style (the estimates the law
    uses are the state) and NAS-style (the effective estimate hat - rho, rho moving each step)."""
    rng = random.Random(11)
    cas = (0.0, 0.0, 0.0)
    nas = (0.0, 0.0, 0.0)
    for _ in range(5000):
        cas = ac.project_estimates(cas, 0.04, 2.0)
        rho = (rng.gauss(0, 1e-7), abs(rng.gauss(0, 0.05)), rng.gauss(0, 3.0))
        eff = ac.project_estimates(tuple(e - r for e, r in zip(nas, rho)), 0.04, 2.0)
        for value in (cas, eff):
            assert value[0] >= 0.0 and 0.0 <= value[1] <= 0.04 and -2.0 <= value[2] <= 2.0
        nas = tuple(e + r for e, r in zip(eff, rho))
        rates = (rng.gauss(0, 1e-4), rng.gauss(0, 5.0), rng.gauss(0, 500.0))
        cas = ac.advance_estimates(cas, rates, 0.005)
        nas = ac.advance_estimates(nas, rates, 0.005)


@pytest.mark.parametrize("k_r_max,delta_max,bad", [(-0.01, 2.0, "k_r_max"), (0.04, -1.0, "delta_max"),
                                                    (math.nan, 2.0, "k_r_max"), (0.04, math.inf, "delta_max")])
def test_an_inverted_or_non_finite_projection_range_is_an_error_naming_it(k_r_max, delta_max, bad):
    with pytest.raises(ValueError, match=f"^{bad} must be a finite number >= 0"):
        ac.check_projection_range(k_r_max, delta_max)
    ac.check_projection_range(0.0, 0.0)  # a range of one point is not inverted


def test_the_adaptive_torque_is_cas_and_nas_torque():
    nu2, nu2d, h = (0.4, -0.3, 0.2), (0.1, 0.05, -0.1), (0.3, 0.2, 0.1)
    est, rho = (1e-7, 0.015, 0.3), (1e-9, 0.002, -0.05)
    kw = dict(nu2=nu2, nu2d=nu2d, Omega=30.0, h=h, alpha=70.0, **INERTIA)
    assert ac.adaptive_torque(params_used=est, **kw) == ac.cas_torque(estimates=est, **kw)
    eff = tuple(e - r for e, r in zip(est, rho))
    assert ac.adaptive_torque(params_used=eff, **kw) == ac.nas_torque(estimates=est, rho=rho, **kw)
