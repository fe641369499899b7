"""The linearly parameterised attitude dynamics (the paper's Eq 7), shared by plant and controllers:

    nu2' = f(nu2) + g1(nu2, Omega) I_R + g2(nu2) k_r + h(t) delta + I_M^-1 tau

nu2 = (p, q, r) body rates in rad/s; inertias Ix, Iy, Iz in kg.m2; Omega in rad/s.
"""
from __future__ import annotations

from math import sin

# The paper's disturbance direction: h(t) = sin(t) [1, 0.8, 0.6].
DISTURBANCE_WEIGHTS = (1.0, 0.8, 0.6)
DISTURBANCE_FREQUENCY = 1.0  # rad/s


def gyroscopic(p: float, q: float, r: float, *, Ix: float, Iy: float, Iz: float) -> tuple:
    """f(nu2) = -I_M^-1 (nu2 x I_M nu2), in rad/s2."""
    return ((Iy - Iz) / Ix * q * r, (Iz - Ix) / Iy * p * r, (Ix - Iy) / Iz * p * q)


def rotor_regressor(p: float, q: float, Omega: float, *, Ix: float, Iy: float) -> tuple:
    """g1(nu2) = Omega [-q/Ix, p/Iy, 0]: rad/s2 per kg.m2 of propeller inertia I_R."""
    return (-Omega * q / Ix, Omega * p / Iy, 0.0)


def drag_regressor(p: float, q: float, r: float, *, Ix: float, Iy: float, Iz: float) -> tuple:
    """g2(nu2) = -[p/Ix, q/Iy, r/Iz]: rad/s2 per N.m.s of rotational drag k_r.

    The paper prints the third entry as 1/Iz (typo): it follows from -k_r I_M^-1 nu2 in Eq 3.
    """
    return (-p / Ix, -q / Iy, -r / Iz)


def disturbance_shape(t: float, weights: tuple = DISTURBANCE_WEIGHTS, frequency: float = DISTURBANCE_FREQUENCY) -> tuple:
    """h(t) = sin(frequency t) weights: dimensionless; the disturbance is h(t) delta (rad/s2). t in s."""
    s = sin(frequency * t)
    return (weights[0] * s, weights[1] * s, weights[2] * s)


def dot3(a: tuple, b: tuple) -> float:
    """a^T b for 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
