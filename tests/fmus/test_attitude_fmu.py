"""AttitudeCAS / AttitudeNAS FMUs through fmpy: interface, angle-to-rate loop, Eq 27 / Eq 34
torques, NAS's rho and effective estimates, adaptation-law signs, alpha_discretisation.

Expectations are the equations of docs/model.md written out again with numpy: J2 as a matrix
(inverted by numpy), f(nu2) in cross-product form -I_M^-1 (nu2 x I_M nu2), g1, g2, h(t) and rho
as printed there. Torques are O(1e-2) N.m built from terms up to ~1e-2; the FMU and numpy do a few
dozen roundings differently, so they agree to ~1e-17 N.m; the checks use 1e-12 relative (and a
1e-16 N.m floor for components near zero).

Sampled-data semantics (docs/model.md): doStep(t, h) outputs the torque computed from the inputs
at t with the estimates current at t, together with those estimates, and then advances the
estimates by forward Euler over h. So an adaptation step shows in the outputs one step later.
Tests that need h(t) != 0 at the first output start the experiment at t0 > 0 (setupExperiment).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from _fmi import J2, STEP, fmu_instances, model_description  # noqa: F401 (fixture)

SCHEMES = ("AttitudeCAS", "AttitudeNAS")
GAINS = {"AttitudeCAS": ("gamma1", "gamma2", "gamma3"), "AttitudeNAS": ("lambda1", "lambda2", "lambda3")}
TORQUES = ("tau_p", "tau_q", "tau_r")
RATE_REFS = ("p_ref", "q_ref", "r_ref")
HATS = ("I_R_hat", "k_r_hat", "delta_hat")
EFFS = ("I_R_eff", "k_r_eff", "delta_eff")

# Non-default controller parameters, so the FMU must use what it is given.
PARAMS = dict(Ix=7.0e-5, Iy=9.5e-5, Iz=1.4e-4, h_p=1.0, h_q=0.8, h_r=0.6, h_omega=1.3, K_eta=8.0,
              alpha=250.0, I_R_hat0=0.012, k_r_hat0=0.018, delta_hat0=0.15)
INPUTS = dict(phi_ref=0.1, theta_ref=-0.05, psi_ref=0.2, phi=0.03, theta=0.02, psi=0.25,
              p=0.4, q=-0.3, r=0.2, Omega=0.05)
T0 = 0.7  # s: start time, so that h(t) = sin(h_omega t) [h_p h_q h_r] is not zero


# ------------------------------------------------------------------ the equations, by hand
def inertia(P):
    return np.array([P["Ix"], P["Iy"], P["Iz"]])


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def desired_rates(u, K_eta):
    """nu2d = J2(eta2)^-1 K_eta (eta2d - eta2), yaw error wrapped to [-pi, pi)."""
    err = np.array([u["phi_ref"] - u["phi"], u["theta_ref"] - u["theta"], wrap(u["psi_ref"] - u["psi"])])
    return np.linalg.solve(J2(u["phi"], u["theta"]), K_eta * err)


def nu(u):
    return np.array([u["p"], u["q"], u["r"]])


def regressors(u, P):
    """f(nu2) = -I^-1 (nu2 x I nu2); g1 = Omega [-q/Ix, p/Iy, 0]; g2 = -[p/Ix, q/Iy, r/Iz]."""
    I, w = inertia(P), nu(u)
    f = -np.cross(w, I * w) / I
    g1 = u["Omega"] * np.array([-w[1] / I[0], w[0] / I[1], 0.0])
    g2 = -w / I
    return f, g1, g2


def h_of(t, P):
    return math.sin(P["h_omega"] * t) * np.array([P["h_p"], P["h_q"], P["h_r"]])


def torque(u, P, t, used, alpha):
    """tau = I_M (-alpha e - f - g1 I_R' - g2 k_r' - h delta') with the parameter values used
    (Eq 27 with the raw estimates; Eq 34 with hat - rho)."""
    f, g1, g2 = regressors(u, P)
    e = nu(u) - desired_rates(u, P["K_eta"])
    return inertia(P) * (-alpha * e - f - g1 * used[0] - g2 * used[1] - h_of(t, P) * used[2])


def rho(u, P, t):
    """docs/model.md, NAS: rho1 = -(lambda1/2) Omega p q (1/Iy - 1/Ix);
    rho2 = (lambda2/2)(p^2/Ix + q^2/Iy + r^2/Iz); rho3 = -lambda3 h(t)^T nu2."""
    I, w = inertia(P), nu(u)
    return np.array([-0.5 * P["lambda1"] * u["Omega"] * w[0] * w[1] * (1 / I[1] - 1 / I[0]),
                     0.5 * P["lambda2"] * np.sum(w * w / I),
                     -P["lambda3"] * h_of(t, P) @ w])


def alpha_d(alpha, T):
    return (1 - math.exp(-alpha * T)) / T


def hat0(P):
    return np.array([P["I_R_hat0"], P["k_r_hat0"], P["delta_hat0"]])


def close(got, want, rel=1e-12, floor=1e-16):
    np.testing.assert_allclose(np.asarray(got, dtype=float), want, rtol=rel, atol=floor)


# ------------------------------------------------------------------ interface
def test_cas_and_nas_interfaces_are_swappable(built_fmus):
    def table(identifier):
        md = model_description(built_fmus[identifier])
        return [(v.name, v.causality, v.variability, v.type, v.unit, v.initial, v.valueReference)
                for v in md.modelVariables]

    cas, nas = table("AttitudeCAS"), table("AttitudeNAS")
    assert len(cas) == len(nas)
    gain_pairs = dict(zip(GAINS["AttitudeCAS"], GAINS["AttitudeNAS"]))
    for c, n in zip(cas, nas):
        if c[0] in gain_pairs:  # only the adaptation gains are named by scheme (both tunable parameters)
            assert n[0] == gain_pairs[c[0]] and c[1:4] == n[1:4] == ("parameter", "tunable", "Real"), (c, n)
        else:
            assert c == n
    ports = [v for v in cas if v[1] in ("input", "output")]
    assert [v[0] for v in ports if v[1] == "input"] == [*INPUTS, "saturated"]  # saturated: added last, optional
    assert [v[0] for v in ports if v[1] == "output"] == [*TORQUES, *RATE_REFS, *HATS, *EFFS]
    # The same model structure: every output depends on exactly the same inputs.
    deps = {i: {u.variable.name: sorted(d.name for d in u.dependencies)
                for u in model_description(built_fmus[i]).outputs} for i in SCHEMES}
    assert deps["AttitudeCAS"] == deps["AttitudeNAS"]


# ------------------------------------------------------------------ angle-to-rate loop
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("angles", [
    dict(phi_ref=0.1, theta_ref=-0.05, psi_ref=0.2, phi=0.03, theta=0.02, psi=0.25),
    dict(phi_ref=-0.3, theta_ref=0.4, psi_ref=0.5, phi=0.6, theta=-0.7, psi=-0.2),   # large tilt
    dict(phi_ref=0.0, theta_ref=0.0, psi_ref=3.0, phi=0.2, theta=0.3, psi=-3.0),     # yaw wraps: -0.28 rad, not 6
])
def test_rate_references_are_J2_inverse_K_eta_angle_error(built_fmus, fmu_instances, scheme, angles):
    u = {**INPUTS, **angles}
    fmu = fmu_instances(built_fmus[scheme], f"angles_{scheme}", **PARAMS, **u)
    want = desired_rates(u, PARAMS["K_eta"])
    close(fmu.get(*RATE_REFS), want)
    fmu.slave.doStep(0.0, STEP)  # sampled at t = 0 with the same inputs: unchanged
    close(fmu.get(*RATE_REFS), want)
    if angles["psi_ref"] == 3.0:  # the FMU's own r_ref takes the short way round (|error| 0.28 rad, not 6)
        assert abs(fmu.get(*RATE_REFS)[2]) < 3.0 * PARAMS["K_eta"]


# ------------------------------------------------------------------ control laws
def test_cas_torque_is_eq27_with_the_raw_estimates(built_fmus, fmu_instances):
    P = {**PARAMS, "gamma1": 5.0, "gamma2": 1e-3, "gamma3": 10.0}
    fmu = fmu_instances(built_fmus["AttitudeCAS"], "cas27", start_time=T0, **P, **INPUTS)
    est = hat0(P)
    want = torque(INPUTS, P, T0, est, P["alpha"])
    close(fmu.get(*TORQUES), want)
    close(fmu.get(*HATS), est)
    close(fmu.get(*EFFS), est)  # CAS: effective = raw
    fmu.slave.doStep(T0, STEP)  # same inputs at T0, estimates still the initial ones
    close(fmu.get(*TORQUES), want)
    # each term really contributes (the case is not degenerate)
    f, g1, g2 = regressors(INPUTS, P)
    assert min(np.min(np.abs(g1[:2] * est[0])), np.min(np.abs(g2 * est[1])), np.min(np.abs(h_of(T0, P) * est[2]))) > 0.05


def test_nas_torque_is_eq34_with_hat_minus_rho(built_fmus, fmu_instances):
    P = {**PARAMS, "lambda1": 2e-2, "lambda2": 3e-5, "lambda3": 0.5}
    fmu = fmu_instances(built_fmus["AttitudeNAS"], "nas34", start_time=T0, **P, **INPUTS)
    est = hat0(P)
    r = rho(INPUTS, P, T0)
    assert np.all(np.abs(r) > 1e-3 * np.abs(est))  # rho visibly shifts every estimate
    eff = est - r
    want = torque(INPUTS, P, T0, eff, P["alpha"])
    close(fmu.get(*HATS), est)
    close(fmu.get(*EFFS), eff)
    close(fmu.get(*TORQUES), want)
    # Using the raw estimates instead would be a different torque (Eq 27 is not Eq 34 here).
    assert np.max(np.abs(torque(INPUTS, P, T0, est, P["alpha"]) - want)) > 1e-6
    fmu.slave.doStep(T0, STEP)
    close(fmu.get(*TORQUES), want)
    close(fmu.get(*EFFS), eff)


# ------------------------------------------------------------------ adaptation laws through the FMU
SIMPLE = dict(phi_ref=0.0, theta_ref=0.0, psi_ref=0.0, phi=0.0, theta=0.0, psi=0.0, q=0.1, r=-0.05, Omega=0.02)
T_SIGN = 0.5  # s: sin(h_omega t) > 0


@pytest.mark.parametrize("p", [0.3, -0.3])
def test_nas_adaptation_step_and_sign(built_fmus, fmu_instances, p):
    """NAS, Eq 35: hat' = alpha lambda_i (g1, g2, h)^T e, e = nu2 - nu2d (here nu2d = 0, level).
    With p - p_ref > 0 in the direction of h(t) (sin t > 0), the rate is pushed above its reference
    by more than the estimated disturbance explains: delta_hat must grow; with p < 0 it shrinks."""
    P = {**PARAMS, "lambda1": 2e-2, "lambda2": 3e-5, "lambda3": 0.5}
    u = {**SIMPLE, "p": p}
    fmu = fmu_instances(built_fmus["AttitudeNAS"], f"nas_adapt_{p}", start_time=T_SIGN, **P, **u)
    fmu.slave.doStep(T_SIGN, STEP)
    close(fmu.get(*HATS), hat0(P))  # the torque of the first step used the initial estimates
    fmu.slave.doStep(T_SIGN + STEP, STEP)
    _, g1, g2 = regressors(u, P)
    e = nu(u) - desired_rates(u, P["K_eta"])
    rates = P["alpha"] * np.array([P["lambda1"] * g1 @ e, P["lambda2"] * g2 @ e, P["lambda3"] * h_of(T_SIGN, P) @ e])
    want = hat0(P) + STEP * rates
    close(fmu.get(*HATS), want)
    delta_change = fmu.get("delta_hat")[0] - P["delta_hat0"]
    assert np.sign(delta_change) == np.sign(p) and abs(delta_change) > 1e-3
    # and the effective estimate is hat - rho at the new time
    close(fmu.get(*EFFS), want - rho(u, P, T_SIGN + STEP))


@pytest.mark.parametrize("p", [0.3, -0.3])
@pytest.mark.parametrize("mode", [0, 1])
def test_cas_adaptation_step_and_sign(built_fmus, fmu_instances, p, mode):
    """CAS, Eqs 24 and 28: the reference model starts at the measured rates (nu~ = 0, so the first
    step adapts nothing), then moves toward nu2d = 0 by the per-step gain k = alpha_used T
    (alpha T, or 1 - exp(-alpha T) with alpha_discretisation = 1). With the rates held, the second
    step sees nu~ = nu2 - (1 - k) nu2 = k nu2, and hat' = gamma_i nu~^T (g1, g2, h). p above its
    reference (p - p_ref > 0) in the direction of h: delta_hat grows."""
    P = {**PARAMS, "alpha": 1000.0 if mode else 150.0, "gamma1": 5.0, "gamma2": 1e-3, "gamma3": 10.0}
    u = {**SIMPLE, "p": p}
    fmu = fmu_instances(built_fmus["AttitudeCAS"], f"cas_adapt_{p}_{mode}", start_time=T_SIGN,
                        integers={"alpha_discretisation": mode}, **P, **u)
    fmu.slave.doStep(T_SIGN, STEP)
    fmu.slave.doStep(T_SIGN + STEP, STEP)
    close(fmu.get(*HATS), hat0(P))  # nu~ was 0 in the first step
    fmu.slave.doStep(T_SIGN + 2 * STEP, STEP)
    k = alpha_d(P["alpha"], STEP) * STEP if mode else P["alpha"] * STEP
    nu_tilde = k * nu(u)
    _, g1, g2 = regressors(u, P)
    t2 = T_SIGN + STEP
    rates = np.array([P["gamma1"] * nu_tilde @ g1, P["gamma2"] * nu_tilde @ g2, P["gamma3"] * nu_tilde @ h_of(t2, P)])
    want = hat0(P) + STEP * rates
    close(fmu.get(*HATS), want, rel=1e-11)  # the model state is a difference of O(1) numbers
    close(fmu.get(*EFFS), want, rel=1e-11)  # CAS: effective = raw
    delta_change = fmu.get("delta_hat")[0] - P["delta_hat0"]
    assert np.sign(delta_change) == np.sign(p) and abs(delta_change) > 1e-4


# ------------------------------------------------------------------ alpha_discretisation
@pytest.mark.parametrize("scheme", SCHEMES)
def test_alpha_discretisation_scales_only_the_alpha_term(built_fmus, fmu_instances, scheme):
    """alpha_discretisation = 1 replaces alpha by alpha_d = (1 - exp(-alpha h))/h in -alpha e
    (h: the step being taken; at initialisation the default step, 5 ms). Everything else in the
    torque is the same, so (tau_1 - tau_rest) = alpha_d/alpha (tau_0 - tau_rest), tau_rest being
    the torque without the alpha term."""
    P = {**PARAMS, "alpha": 1000.0, **dict(zip(GAINS[scheme], (2e-2, 3e-5, 0.5)))}
    runs = {mode: fmu_instances(built_fmus[scheme], f"{scheme}_mode{mode}", start_time=T0,
                                integers={"alpha_discretisation": mode}, **P, **INPUTS) for mode in (0, 1)}
    used = hat0(P) - (rho(INPUTS, P, T0) if scheme == "AttitudeNAS" else 0.0)
    rest = torque(INPUTS, P, T0, used, 0.0)
    assert alpha_d(1000.0, 0.005) == pytest.approx(198.6524, abs=1e-4)  # docs/model.md: 198.7 at 5 ms
    for T, when in ((STEP, "initialisation"), (0.004, "doStep(t0, 4 ms)")):
        if when != "initialisation":
            for fmu in runs.values():
                fmu.slave.doStep(T0, T)
        tau0, tau1 = (np.array(runs[m].get(*TORQUES)) for m in (0, 1))
        close(tau0, torque(INPUTS, P, T0, used, 1000.0))
        close(tau1, torque(INPUTS, P, T0, used, alpha_d(1000.0, T)))
        close(tau1 - rest, alpha_d(1000.0, T) / 1000.0 * (tau0 - rest), rel=1e-11)
        assert np.all(np.abs(tau1 - tau0) > 1e-4)  # the setting matters: ~80 % of the alpha term


# ------------------------------------------------------------------ saturation-aware options
OPTIONS_GAINS = {"AttitudeCAS": dict(gamma1=1e-6, gamma2=3e-2, gamma3=50.0),
                 "AttitudeNAS": dict(lambda1=1e-5, lambda2=3e-4, lambda3=20.0)}


def _wobble(k: int) -> dict:
    """Inputs that keep the adaptation busy: rates away from their references, changing each step."""
    return dict(p=0.5 * math.sin(0.3 * k), q=-0.4 * math.cos(0.2 * k), r=0.3 * math.sin(0.5 * k + 1.0),
                phi=0.05 * math.sin(0.1 * k), theta=-0.04 * math.sin(0.15 * k), Omega=40.0 + 5.0 * math.sin(0.05 * k))


def _run(fmu, steps: int, saturated=lambda k: 0.0) -> list:
    rows = []
    for k in range(steps):
        t = T0 + k * STEP
        fmu.set(**_wobble(k), saturated=saturated(k))
        fmu.slave.doStep(t, STEP)
        rows.append(fmu.get(*TORQUES, *RATE_REFS, *HATS, *EFFS))
    return rows


def _instance(built_fmus, fmu_instances, scheme, name, integers=None, **extra):
    return fmu_instances(built_fmus[scheme], name, start_time=T0, integers=integers,
                         **{**PARAMS, **OPTIONS_GAINS[scheme], **INPUTS, **extra})


def test_the_options_are_off_by_default_and_the_input_defaults_to_never_saturated(built_fmus):
    for scheme in SCHEMES:
        v = {x.name: x for x in model_description(built_fmus[scheme]).modelVariables}
        assert (v["saturation_hold"].type, v["saturation_hold"].start) == ("Integer", "0")
        assert (v["estimate_projection"].type, v["estimate_projection"].start) == ("Integer", "0")
        assert (float(v["k_r_max"].start), v["k_r_max"].unit, float(v["delta_max"].start), v["delta_max"].unit) == (
            0.04, "N.m.s", 2.0, "rad/s2")
        assert (v["saturated"].causality, float(v["saturated"].start), v["saturated"].unit) == ("input", 0.0, "1")


@pytest.mark.parametrize("scheme", SCHEMES)
def test_hold_never_saturated_and_a_range_never_reached_are_the_papers_law_bit_for_bit(built_fmus, fmu_instances, scheme):
    # the flight's adaptation gains from a large k_r_hat0: k_r and I_R stay positive, delta moves both ways
    gains = dict(gamma1=0.0, gamma2=3e-4) if scheme == "AttitudeCAS" else dict(lambda1=0.0, lambda2=3e-6)
    frozen_IR = dict(gains, k_r_hat0=10.0)
    plain = _run(_instance(built_fmus, fmu_instances, scheme, "plain", **frozen_IR), 60)
    hold = _run(_instance(built_fmus, fmu_instances, scheme, "hold", integers={"saturation_hold": 1}, **frozen_IR), 60)
    wide = _run(_instance(built_fmus, fmu_instances, scheme, "wide", integers={"estimate_projection": 1},
                          k_r_max=1e6, delta_max=1e6, **frozen_IR), 60)
    assert hold == plain and wide == plain
    assert plain[-1][6:9] != plain[0][6:9]  # the estimates did move


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_step_the_mixer_reports_saturated_holds_the_estimates_exactly(built_fmus, fmu_instances, scheme):
    """The mixer's report read at step k + 1 is its verdict on the torque of step k: that step's
    adaptation is dropped, so the estimates published at k + 1 are those of step k."""
    held = {10, 11, 12, 30}
    rows = _run(_instance(built_fmus, fmu_instances, scheme, "held", integers={"saturation_hold": 1}), 40,
                saturated=lambda k: 1.0 if k in held else 0.0)
    plain = _run(_instance(built_fmus, fmu_instances, scheme, "free"), 40)
    assert rows[:10] == plain[:10]
    for k in range(1, 40):
        same = rows[k][6:9] == rows[k - 1][6:9]
        assert same == (k in held), k
    assert rows[13][6:9] != plain[13][6:9]  # the held steps' adaptation is gone for good


@pytest.mark.parametrize("scheme", SCHEMES)
def test_projected_estimates_the_law_uses_never_leave_their_range(built_fmus, fmu_instances, scheme):
    """Large gains and a narrow range: unprojected the estimates leave it at once; projected, what
    the torque uses (CAS: the estimates; NAS: the effective estimates) stays inside every step."""
    narrow = dict(k_r_max=0.005, delta_max=0.05, I_R_hat0=0.0, k_r_hat0=0.0, delta_hat0=0.0)
    free = _run(_instance(built_fmus, fmu_instances, scheme, "free_narrow", **narrow), 80)
    rows = _run(_instance(built_fmus, fmu_instances, scheme, "projected", integers={"estimate_projection": 1}, **narrow), 80)
    used = slice(9, 12) if scheme == "AttitudeNAS" else slice(6, 9)
    outside = [r for r in free if not (r[used][0] >= 0 and 0 <= r[used][1] <= 0.005 and abs(r[used][2]) <= 0.05)]
    assert len(outside) > 20
    for r in rows:
        IR, kr, dl = r[used]
        assert IR >= 0.0 and 0.0 <= kr <= 0.005 and -0.05 <= dl <= 0.05, r
    if scheme == "AttitudeCAS":
        assert all(r[6:9] == r[9:12] for r in rows)  # CAS: effective = raw
    assert any(abs(r[used][2]) == 0.05 for r in rows)  # the bound is reached, not avoided


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("bad,value", [("k_r_max", -0.01), ("delta_max", -1.0)])
def test_an_inverted_projection_range_fails_initialisation_naming_it(built_fmus, fmu_instances, scheme, bad, value):
    fmu = fmu_instances(built_fmus[scheme], "inverted", initialize=False, **{bad: value})
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert f"parameter {bad} must be a finite number >= 0" in fmu.text()


@pytest.mark.parametrize("scheme", SCHEMES)
def test_an_unknown_option_mode_fails_initialisation_naming_it(built_fmus, fmu_instances, scheme):
    fmu = fmu_instances(built_fmus[scheme], "unknown", initialize=False, integers={"saturation_hold": 2})
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "saturation_hold" in fmu.text()
