"""Euler-angle kinematics (ZYX convention, the paper's Eq 1).

Angles in rad: phi (roll), theta (pitch), psi (yaw). Matrices are tuples of row tuples so the
hot path stays in plain floats (3-vectors through numpy cost more than they compute).
"""
from __future__ import annotations

from math import cos, sin, pi

# |theta| this close to pi/2 makes J2 (and its inverse) numerically meaningless.
SINGULARITY_MARGIN = 1e-6


class EulerSingularityError(ValueError):
    """theta is at (or numerically at) +-pi/2, where the Euler-rate map J2 is singular."""


def check_not_singular(theta: float) -> float:
    """Return cos(theta), or raise EulerSingularityError if |cos(theta)| < SINGULARITY_MARGIN."""
    ct = cos(theta)
    if abs(ct) < SINGULARITY_MARGIN:
        raise EulerSingularityError(
            f"theta = {theta!r} rad is at the Euler singularity (|theta| = pi/2 = {pi / 2!r}); "
            "the Euler-rate map J2 is undefined there"
        )
    return ct


def body_to_inertial(phi: float, theta: float, psi: float) -> tuple:
    """J1(eta2): rotation from body to inertial frame (3x3, rows), dimensionless.

    The paper's printed third row repeats an entry (typo); the correct ZYX row
    [-s(theta), s(phi) c(theta), c(phi) c(theta)] is used (docs/model.md).
    """
    sf, cf = sin(phi), cos(phi)
    st, ct = sin(theta), cos(theta)
    sp, cp = sin(psi), cos(psi)
    return (
        (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        (-st, sf * ct, cf * ct),
    )


def thrust_axis(phi: float, theta: float, psi: float) -> tuple:
    """J1(eta2) e3: the body z axis in the inertial frame (unit 3-vector)."""
    sf, cf = sin(phi), cos(phi)
    st, ct = sin(theta), cos(theta)
    sp, cp = sin(psi), cos(psi)
    return (cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)


def euler_rate_matrix(phi: float, theta: float) -> tuple:
    """J2(eta2): maps body rates [p q r] (rad/s) to Euler-angle rates (rad/s).

    The paper's printed third row [0, c/c, c/c] is a typo for [0, s(phi)/c(theta), c(phi)/c(theta)].
    Raises EulerSingularityError at theta = +-pi/2.
    """
    ct = check_not_singular(theta)
    sf, cf = sin(phi), cos(phi)
    tt = sin(theta) / ct
    return ((1.0, sf * tt, cf * tt), (0.0, cf, -sf), (0.0, sf / ct, cf / ct))


def euler_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple:
    """J2(eta2) nu2: Euler-angle rates (rad/s) from body rates p, q, r (rad/s)."""
    ct = check_not_singular(theta)
    sf, cf = sin(phi), cos(phi)
    a = (sf * q + cf * r) / ct  # = psi'
    return (p + sin(theta) * a, cf * q - sf * r, a)


def body_rates_from_euler_rates(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float) -> tuple:
    """J2(eta2)^-1 applied to Euler-angle rates (rad/s): body rates (p, q, r) in rad/s.

    J2^-1 = [[1, 0, -s(theta)], [0, c(phi), s(phi) c(theta)], [0, -s(phi), c(phi) c(theta)]] is
    defined everywhere, but the loop that uses it is meaningful only away from the singularity.
    """
    sf, cf = sin(phi), cos(phi)
    st, ct = sin(theta), cos(theta)
    return (dphi - st * dpsi, cf * dtheta + sf * ct * dpsi, -sf * dtheta + cf * ct * dpsi)


def wrap_angle(a: float) -> float:
    """Wrap an angle difference to [-pi, pi) rad, so a yaw error never takes the long way round."""
    return (a + pi) % (2.0 * pi) - pi
