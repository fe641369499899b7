"""6-DOF quadrotor plant (the paper's Eqs 1-3 and 7) and its fixed-step integrator.

State (12 floats, SI): x, y, z (m, inertial); vx, vy, vz (m/s, inertial); phi, theta, psi (rad,
ZYX Euler); p, q, r (rad/s, body). Inputs held over a step: thrust u (N), applied torques
tau (N.m), relative rotor speed Omega (rad/s).

    eta1'' = -g e3 + (u/m) J1(eta2) e3 - (k_t/m) eta1'
    eta2'  = J2(eta2) nu2
    nu2'   = f(nu2) + g1 I_R + g2 k_r + h(t) delta + I_M^-1 tau
"""
from __future__ import annotations

from dataclasses import dataclass
from math import ceil, cos, sin

from .attitude_model import DISTURBANCE_FREQUENCY, DISTURBANCE_WEIGHTS
from .rotations import body_to_inertial, check_not_singular

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


@dataclass(frozen=True, kw_only=True)
class PlantParams:
    """Physical parameters of the plant (SI units).

    m [kg], g [m/s2], k_t [N.s/m], k_r [N.m.s], I_R [kg.m2], Ix/Iy/Iz [kg.m2],
    delta [rad/s2] (disturbance amplitude), disturbance_weights [-], disturbance_frequency [rad/s].
    """

    m: float
    g: float
    k_t: float
    k_r: float
    I_R: float
    Ix: float
    Iy: float
    Iz: float
    delta: float
    disturbance_weights: tuple = DISTURBANCE_WEIGHTS
    disturbance_frequency: float = DISTURBANCE_FREQUENCY


def state_derivative(state: tuple, t: float, thrust: float, tau: tuple, Omega: float, P: PlantParams) -> tuple:
    """Time derivative of the 12-state (SI units per STATE_NAMES, per second).

    Raises rotations.EulerSingularityError if theta is at +-pi/2.
    """
    _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = state
    sf, cf = sin(phi), cos(phi)
    st = sin(theta)
    ct = check_not_singular(theta)
    sp, cp = sin(psi), cos(psi)

    a = thrust / P.m
    kt = P.k_t / P.m
    ax = a * (cf * st * cp + sf * sp) - kt * vx
    ay = a * (cf * st * sp - sf * cp) - kt * vy
    az = a * cf * ct - P.g - kt * vz

    w = (sf * q + cf * r) / ct
    dphi = p + st * w
    dtheta = cf * q - sf * r
    dpsi = w

    Ix, Iy, Iz = P.Ix, P.Iy, P.Iz
    hs = sin(P.disturbance_frequency * t) * P.delta
    hw = P.disturbance_weights
    IR_Omega = P.I_R * Omega
    kr = P.k_r
    dp = ((Iy - Iz) * q * r - IR_Omega * q - kr * p + tau[0]) / Ix + hw[0] * hs
    dq = ((Iz - Ix) * p * r + IR_Omega * p - kr * q + tau[1]) / Iy + hw[1] * hs
    dr = ((Ix - Iy) * p * q - kr * r + tau[2]) / Iz + hw[2] * hs
    return (vx, vy, vz, ax, ay, az, dphi, dtheta, dpsi, dp, dq, dr)


def rk4_step(state: tuple, t: float, h: float, thrust: float, tau: tuple, Omega: float, P: PlantParams) -> tuple:
    """One classical Runge-Kutta (4th order) step of length h (s) with inputs held."""
    # List comprehensions rather than tuple(generator): this is the hot path of every run.
    f = state_derivative
    hh = 0.5 * h
    k1 = f(state, t, thrust, tau, Omega, P)
    k2 = f([s + hh * k for s, k in zip(state, k1)], t + hh, thrust, tau, Omega, P)
    k3 = f([s + hh * k for s, k in zip(state, k2)], t + hh, thrust, tau, Omega, P)
    k4 = f([s + h * k for s, k in zip(state, k3)], t + h, thrust, tau, Omega, P)
    h6 = h / 6.0
    return tuple([s + h6 * (a + 2.0 * (b + c) + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)])


def substeps(step: float, max_substep: float) -> int:
    """Number of equal RK4 sub-steps so that none is longer than max_substep (both in s)."""
    return max(1, ceil(step / max_substep - 1e-9))


def integrate(state: tuple, t: float, step: float, max_substep: float, thrust: float, tau: tuple, Omega: float, P: PlantParams) -> tuple:
    """Advance the state from t to t + step (s) with inputs held, by equal RK4 sub-steps <= max_substep.

    Bit for bit :func:`rk4_step` repeated (tests/core/test_plant.py checks it), only faster: what
    the inputs and parameters fix for the step is computed once (:func:`_held_derivative`), and
    the disturbance's sine once per distinct stage time (RK4's second and third stages share one)."""
    n = substeps(step, max_substep)
    h = step / n
    f = _held_derivative(thrust, tau, Omega, P)
    freq, delta = P.disturbance_frequency, P.delta
    for i in range(n):
        ti = t + i * h
        hh = 0.5 * h
        k1 = f(state, sin(freq * ti) * delta)
        hs = sin(freq * (ti + hh)) * delta
        k2 = f([s + hh * k for s, k in zip(state, k1)], hs)
        k3 = f([s + hh * k for s, k in zip(state, k2)], hs)
        k4 = f([s + h * k for s, k in zip(state, k3)], sin(freq * (ti + h)) * delta)
        h6 = h / 6.0
        state = tuple([s + h6 * (a + 2.0 * (b + c) + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4)])
    return state


def _held_derivative(thrust: float, tau: tuple, Omega: float, P: PlantParams):
    """:func:`state_derivative` for inputs held over a step, as ``f(state, hs)`` where ``hs`` is
    sin(disturbance_frequency t) delta: the same operations on the same operands, in the same
    order, with the step's constants (u/m, k_t/m, I_R Omega, the inertia differences) computed
    once."""
    a = thrust / P.m
    kt = P.k_t / P.m
    g = P.g
    Ix, Iy, Iz = P.Ix, P.Iy, P.Iz
    Iyz, Izx, Ixy = Iy - Iz, Iz - Ix, Ix - Iy
    hw0, hw1, hw2 = P.disturbance_weights[0], P.disturbance_weights[1], P.disturbance_weights[2]
    IR_Omega = P.I_R * Omega
    kr = P.k_r
    tau0, tau1, tau2 = tau[0], tau[1], tau[2]

    def f(state, hs: float) -> tuple:
        _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = state
        sf, cf = sin(phi), cos(phi)
        st = sin(theta)
        ct = check_not_singular(theta)
        sp, cp = sin(psi), cos(psi)
        w = (sf * q + cf * r) / ct
        return (vx, vy, vz,
                a * (cf * st * cp + sf * sp) - kt * vx,
                a * (cf * st * sp - sf * cp) - kt * vy,
                a * cf * ct - g - kt * vz,
                p + st * w, cf * q - sf * r, w,
                (Iyz * q * r - IR_Omega * q - kr * p + tau0) / Ix + hw0 * hs,
                (Izx * p * r + IR_Omega * p - kr * q + tau1) / Iy + hw1 * hs,
                (Ixy * p * q - kr * r + tau2) / Iz + hw2 * hs)

    return f


def specific_force(state: tuple, thrust: float, P: PlantParams) -> tuple:
    """What an ideal accelerometer reads (m/s2, body axes x y z): the specific force
    (u/m) e3 - (k_t/m) J1^T eta1', i.e. J1^T (eta1'' + g e3), gravity being no force on the proof
    mass. Hovering level (u = m g, at rest) it is (0, 0, g): body z is up (FLU), so the reading is +g.
    """
    R = body_to_inertial(state[6], state[7], state[8])
    vx, vy, vz = state[3], state[4], state[5]
    kt = P.k_t / P.m
    # J1^T v: the columns of J1 dotted with v
    return (-kt * (R[0][0] * vx + R[1][0] * vy + R[2][0] * vz),
            -kt * (R[0][1] * vx + R[1][1] * vy + R[2][1] * vz),
            thrust / P.m - kt * (R[0][2] * vx + R[1][2] * vy + R[2][2] * vz))
