"""Virtual PD position controller (outer loop, the paper's Eqs 8-23).

    U = eta1d'' + K_D (eta1d' - eta1') + K_P (eta1d - eta1)        [m/s2]
    a = U + g e3 + (k_t/m) eta1'                                    [m/s2]
    u = m a^T J1(eta2) e3                                           [N]   (Eq 21, measured attitude)
    phi_d   = asin((a_x s(psi_d) - a_y c(psi_d)) / |a|)             (Eq 22)
    theta_d = atan2(a_x c(psi_d) + a_y s(psi_d), a_z)               (Eq 23)

Eq 22-23 print eta1d' in the drag term; the derivation (Eq 12) has the measured eta1'. k_t = 0 in
Table 1, so the choice has no effect on the paper's runs. atan2 equals the paper's atan for a_z > 0
(thrust up) and stays defined when a_z <= 0.
"""
from __future__ import annotations

from math import asin, atan2, cos, sin, sqrt

from .rotations import thrust_axis


def position_pd(
    *,
    pos_ref: tuple,
    vel_ref: tuple,
    acc_ref: tuple,
    psi_ref: float,
    pos: tuple,
    vel: tuple,
    att: tuple,
    m: float,
    g: float,
    k_t: float,
    Kp: tuple,
    Kd: tuple,
) -> tuple:
    """(thrust [N], phi_ref [rad], theta_ref [rad], psi_ref [rad]).

    pos_ref/pos in m, vel_ref/vel in m/s (inertial), acc_ref in m/s2, att = (phi, theta, psi) in
    rad, psi_ref in rad; m in kg, g in m/s2, k_t in N.s/m, Kp in 1/s2 and Kd in 1/s per axis.
    """
    kt = k_t / m
    a = [
        acc_ref[i] + Kd[i] * (vel_ref[i] - vel[i]) + Kp[i] * (pos_ref[i] - pos[i]) + kt * vel[i]
        for i in range(3)
    ]
    a[2] += g
    b3 = thrust_axis(*att)
    thrust = m * (a[0] * b3[0] + a[1] * b3[1] + a[2] * b3[2])
    norm = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    sp, cp = sin(psi_ref), cos(psi_ref)
    if norm > 0.0:
        s = (a[0] * sp - a[1] * cp) / norm
        phi_ref = asin(min(1.0, max(-1.0, s)))
    else:  # free fall commanded: no direction to point the thrust axis
        phi_ref = 0.0
    theta_ref = atan2(a[0] * cp + a[1] * sp, a[2])
    return (thrust, phi_ref, theta_ref, psi_ref)
