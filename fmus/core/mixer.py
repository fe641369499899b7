"""X-configuration mixer (the paper's Eq 6) and rotor speeds (Eqs 4-5).

Rotor order 1..4 with spin signs s = (+1, -1, +1, -1). With c = l sqrt(2)/2:

    [u, tau_p, tau_q, tau_r]^T = M [f1, f2, f3, f4]^T,
    M = [[1, 1, 1, 1], [c, -c, -c, c], [c, c, -c, -c], [d, -d, d, -d]]

The printed matrix has typos (first row "1 l 1 1"; rows 2-3 lost their 4th entry); every torque row
must sum to zero, which fixes them (docs/model.md). The rows are orthogonal, so
M^-1 = M^T diag(1/4, 1/(4c^2), 1/(4c^2), 1/(4d^2)).
"""
from __future__ import annotations

from math import sqrt

ROLL_SIGNS = (1.0, -1.0, -1.0, 1.0)
PITCH_SIGNS = (1.0, 1.0, -1.0, -1.0)
SPIN_SIGNS = (1.0, -1.0, 1.0, -1.0)  # also the yaw-torque signs


def arm_moment(l: float) -> float:
    """c = l sqrt(2)/2 (m): moment arm of each rotor about the body x and y axes."""
    return l * sqrt(2.0) / 2.0


def mixer_matrix(*, l: float, d: float) -> tuple:
    """M (4x4 rows): rotor forces f_i (N) -> (u [N], tau_p, tau_q, tau_r [N.m]). l, d in m."""
    c = arm_moment(l)
    return (
        (1.0, 1.0, 1.0, 1.0),
        tuple(c * s for s in ROLL_SIGNS),
        tuple(c * s for s in PITCH_SIGNS),
        tuple(d * s for s in SPIN_SIGNS),
    )


def commands_from_forces(f: tuple, *, l: float, d: float) -> tuple:
    """(u, tau_p, tau_q, tau_r) in (N, N.m, N.m, N.m) from rotor forces f (N): M f."""
    c = arm_moment(l)
    f1, f2, f3, f4 = f
    return (f1 + f2 + f3 + f4, c * (f1 - f2 - f3 + f4), c * (f1 + f2 - f3 - f4), d * (f1 - f2 + f3 - f4))


def forces_from_commands(u: float, tau_p: float, tau_q: float, tau_r: float, *, l: float, d: float) -> tuple:
    """Rotor forces (f1..f4) in N that produce thrust u (N) and torques tau (N.m): M^-1 [u, tau]."""
    c = arm_moment(l)
    a = u / 4.0
    bp = tau_p / (4.0 * c)
    bq = tau_q / (4.0 * c)
    br = tau_r / (4.0 * d)
    return (a + bp + bq + br, a - bp + bq - br, a - bp - bq + br, a + bp - bq - br)


def rotor_speeds(f: tuple, *, k_f: float) -> tuple:
    """Rotor speeds Omega_i = sqrt(max(f_i, 0) / k_f) in rad/s, from f_i = k_f Omega_i^2 (Eq 5).

    A negative commanded force cannot be produced by a fixed-pitch rotor; it is clipped to zero
    speed here. k_f in N.s2 (N per (rad/s)^2).
    """
    return tuple(sqrt(fi / k_f) if fi > 0.0 else 0.0 for fi in f)


def relative_rotor_speed(f: tuple, *, k_f: float) -> float:
    """Omega = Omega_1 - Omega_2 + Omega_3 - Omega_4 (rad/s), the paper's Eq 4."""
    w1, w2, w3, w4 = rotor_speeds(f, k_f=k_f)
    return w1 - w2 + w3 - w4
