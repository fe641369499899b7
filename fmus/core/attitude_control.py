"""Attitude-rate controllers: the angle-to-rate loop, CAS (Theorem 1) and NAS (Theorem 2).

Vectors are 3-tuples of floats: nu2 = (p, q, r) and nu2d (rad/s), e = nu2 - nu2d. Estimates are
ordered (I_R [kg.m2], k_r [N.m.s], delta [rad/s2]). Inertias in kg.m2, Omega in rad/s, t in s.

Sampled data: a controller runs once per step T. It computes its torque from the inputs at t_k and
the current estimates, then advances its own states (estimates, CAS reference model) by forward
Euler over T. `effective_alpha` chooses how the continuous gain alpha becomes a per-step gain.

Saturation-aware options (off by default; the paper's law is the default): `advance_estimates`
with ``hold`` keeps the estimates of a step whose torque the actuators did not deliver (the
adaptive laws assume the commanded torque acts; while it does not, the error they integrate is the
actuators', not the parameters'), and `project_estimates` keeps them in a physical range
(I_R >= 0, 0 <= k_r <= k_r_max, |delta| <= delta_max), the textbook robust-adaptive projection.
"""
from __future__ import annotations

from math import exp, isfinite

from .attitude_model import dot3, drag_regressor, gyroscopic, rotor_regressor
from .rotations import body_rates_from_euler_rates, wrap_angle

ALPHA_AS_GIVEN = 0
ALPHA_ZOH_EXACT = 1


def effective_alpha(alpha: float, T: float, mode: int) -> float:
    """The rate-loop gain (1/s) the controller applies at step T (s).

    mode ALPHA_AS_GIVEN (0): alpha itself (the paper's law, right in continuous time).
    mode ALPHA_ZOH_EXACT (1): alpha read as a continuous rate; alpha_d = (1 - exp(-alpha T)) / T,
      which makes the sampled error shrink by exp(-alpha T) per step, as the continuous loop would.
      At T = 5 ms, alpha = 1000 gives 198.7 (stable), where alpha = 1000 itself diverges.
    """
    if mode == ALPHA_AS_GIVEN:
        return alpha
    if mode == ALPHA_ZOH_EXACT:
        return (1.0 - exp(-alpha * T)) / T if T > 0.0 else alpha
    raise ValueError(f"alpha_discretisation must be {ALPHA_AS_GIVEN} or {ALPHA_ZOH_EXACT}, got {mode!r}")


def angle_to_rate(att_ref: tuple, att: tuple, K_eta: float) -> tuple:
    """Desired body rates nu2d = J2(eta2)^-1 K_eta (eta2d - eta2) (rad/s).

    Not in the paper (its controllers track rates; something must turn the outer loop's desired
    angles into desired rates). K_eta in 1/s; the yaw error is wrapped to [-pi, pi).
    """
    phi, theta, _ = att
    return body_rates_from_euler_rates(
        phi,
        theta,
        K_eta * (att_ref[0] - att[0]),
        K_eta * (att_ref[1] - att[1]),
        K_eta * wrap_angle(att_ref[2] - att[2]),
    )


def _torque(nu2: tuple, nu2d: tuple, params_used: tuple, Omega: float, h: tuple, alpha: float, Ix: float, Iy: float, Iz: float) -> tuple:
    """tau = I_M (-alpha e - f - g1 I_R' - g2 k_r' - h delta') for the parameter values used."""
    p, q, r = nu2
    IR, kr, dl = params_used
    f = gyroscopic(p, q, r, Ix=Ix, Iy=Iy, Iz=Iz)
    g1 = rotor_regressor(p, q, Omega, Ix=Ix, Iy=Iy)
    g2 = drag_regressor(p, q, r, Ix=Ix, Iy=Iy, Iz=Iz)
    inertia = (Ix, Iy, Iz)
    return tuple(
        inertia[i] * (-alpha * (nu2[i] - nu2d[i]) - f[i] - g1[i] * IR - g2[i] * kr - h[i] * dl)
        for i in range(3)
    )


def cas_torque(*, nu2: tuple, nu2d: tuple, estimates: tuple, Omega: float, h: tuple, alpha: float, Ix: float, Iy: float, Iz: float) -> tuple:
    """CAS control law, Eq 27 (N.m): certainty equivalence with the raw estimates."""
    return _torque(nu2, nu2d, estimates, Omega, h, alpha, Ix, Iy, Iz)


def cas_estimate_rates(*, nu2: tuple, nu2_model: tuple, Omega: float, h: tuple, gamma: tuple, Ix: float, Iy: float, Iz: float) -> tuple:
    """CAS adaptation laws, Eq 28: (I_R^', k_r^', delta^') = gamma_i nu~^T (g1, g2, h), nu~ = nu2 - nu^2."""
    p, q, r = nu2
    err = (p - nu2_model[0], q - nu2_model[1], r - nu2_model[2])
    g1 = rotor_regressor(p, q, Omega, Ix=Ix, Iy=Iy)
    g2 = drag_regressor(p, q, r, Ix=Ix, Iy=Iy, Iz=Iz)
    return (gamma[0] * dot3(err, g1), gamma[1] * dot3(err, g2), gamma[2] * dot3(err, h))


def reference_model_step(nu2_model: tuple, nu2d: tuple, alpha: float, T: float) -> tuple:
    """CAS reference model, Eq 24 (nu^2' = alpha (nu2d - nu^2)), advanced by one step T.

    alpha here is the effective per-step gain the control law uses, so the model decays exactly as
    the sampled closed loop would (with ALPHA_ZOH_EXACT this is the exact discretisation).
    """
    k = alpha * T
    return tuple(m + k * (d - m) for m, d in zip(nu2_model, nu2d))


def nas_rho(*, nu2: tuple, Omega: float, h: tuple, lam: tuple, Ix: float, Iy: float, Iz: float) -> tuple:
    """NAS rho functions (rho1 [kg.m2], rho2 [N.m.s], rho3 [rad/s2]), Eq 36 and Remark 2 corrected.

    rho2 = (lambda2/2)(p^2/Ix + q^2/Iy + r^2/Iz) solves d rho2/d nu2 = -lambda2 g2^T exactly
      (Remark 2's -lambda2 g2^T nu2 has twice that gradient).
    rho1: g1 has nonzero curl, so no function satisfies Eq 36. The gradient closest to
      -lambda1 g1^T, -(lambda1/2) Omega p q (1/Iy - 1/Ix) with Omega held, cancels its symmetric
      part; Theorem 2 then holds only approximately for I_R (Remark 2's literal rho1 diverges).
    rho3 = -lambda3 h(t)^T nu2 (Remark 2's "[t t t]" read as nu2); its explicit time dependence is
      left uncompensated, as in the paper's law.
    """
    p, q, r = nu2
    rho1 = -0.5 * lam[0] * Omega * p * q * (1.0 / Iy - 1.0 / Ix)
    rho2 = 0.5 * lam[1] * (p * p / Ix + q * q / Iy + r * r / Iz)
    rho3 = -lam[2] * dot3(h, nu2)
    return (rho1, rho2, rho3)


def nas_torque(*, nu2: tuple, nu2d: tuple, estimates: tuple, rho: tuple, Omega: float, h: tuple, alpha: float, Ix: float, Iy: float, Iz: float) -> tuple:
    """NAS control law, Eq 34 (N.m): the effective estimates (hat - rho) replace the parameters."""
    eff = (estimates[0] - rho[0], estimates[1] - rho[1], estimates[2] - rho[2])
    return _torque(nu2, nu2d, eff, Omega, h, alpha, Ix, Iy, Iz)


def nas_estimate_rates(*, nu2: tuple, nu2d: tuple, Omega: float, h: tuple, alpha: float, lam: tuple, Ix: float, Iy: float, Iz: float) -> tuple:
    """NAS adaptation laws, Eq 35: (I_R^', k_r^', delta^') = alpha lambda_i (g1, g2, h)^T e."""
    p, q, r = nu2
    e = (p - nu2d[0], q - nu2d[1], r - nu2d[2])
    g1 = rotor_regressor(p, q, Omega, Ix=Ix, Iy=Iy)
    g2 = drag_regressor(p, q, r, Ix=Ix, Iy=Iy, Iz=Iz)
    return (alpha * lam[0] * dot3(g1, e), alpha * lam[1] * dot3(g2, e), alpha * lam[2] * dot3(h, e))


def advance_estimates(estimates: tuple, rates: tuple, T: float, hold: bool = False) -> tuple:
    """The estimates one forward-Euler step T [s] on, e + T e' (units of each estimate); with
    ``hold`` (the step's torque was not delivered) the estimates themselves, unchanged."""
    if hold:
        return estimates
    return tuple(e + T * d for e, d in zip(estimates, rates))


def check_projection_range(k_r_max: float, delta_max: float) -> None:
    """ValueError naming the bound when a projection range is inverted or not a finite number:
    k_r in [0, k_r_max] needs k_r_max >= 0 [N.m.s]; delta in [-delta_max, delta_max] needs
    delta_max >= 0 [rad/s2]."""
    for name, value, what in (("k_r_max", k_r_max, "k_r in [0, k_r_max]"),
                              ("delta_max", delta_max, "delta in [-delta_max, delta_max]")):
        if not (isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0 (the projection keeps {what}), got {value!r}")


def project_estimates(estimates: tuple, k_r_max: float, delta_max: float) -> tuple:
    """(I_R, k_r, delta) clipped to I_R >= 0 [kg.m2], 0 <= k_r <= k_r_max [N.m.s] and
    |delta| <= delta_max [rad/s2]; a value in its range is returned unchanged (bit for bit)."""
    IR, kr, dl = estimates
    return (IR if IR >= 0.0 else 0.0,
            0.0 if kr < 0.0 else k_r_max if kr > k_r_max else kr,
            -delta_max if dl < -delta_max else delta_max if dl > delta_max else dl)


def adaptive_torque(*, nu2: tuple, nu2d: tuple, params_used: tuple, Omega: float, h: tuple, alpha: float, Ix: float, Iy: float, Iz: float) -> tuple:
    """The torque of both laws (N.m) for given parameter values (I_R, k_r, delta): CAS's Eq 27 with
    its estimates, NAS's Eq 34 with its effective estimates (hat - rho)."""
    return _torque(nu2, nu2d, params_used, Omega, h, alpha, Ix, Iy, Iz)
