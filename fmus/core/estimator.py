"""State estimator of MathWorks' Parrot minidrone support package, in our FLU frame.

One call of :func:`estimate_step` per sample (step h, s) turns the ten sensor readings of
core.sensors (gyro p q r [rad/s], accel x y z [m/s2], sonar [m], pressure [Pa, unused], flow vx vy
[m/s]) into the plant's twelve state names (x y z [m], vx vy vz [m/s], phi theta psi [rad], p q r
[rad/s]):

1. Calibration: subtract the biases, undo the scale factors: (reading - bias) / scale.
2. Accelerometers through a 5th-order FIR low-pass (Hamming-windowed sinc, normalised cut-off 0.1
   of Nyquist, DC gain 1: MATLAB's fir1(5, 0.1)); its history starts at the at-rest reading
   (0, 0, g).
3. Attitude: the Euler angles integrated from the calibrated gyro through J2 (forward Euler);
   while | |a| - g | <= gate g, phi and theta are blended (1 - w) integrated + w accelerometer
   (w = 0.001). The accelerometer angles in FLU (at rest a = g (-s(theta), s(phi) c(theta),
   c(phi) c(theta))): theta = asin(-a_x / g), phi = atan2(a_y, a_z). Yaw: gyro integration only.
4. Altitude Kalman filter, state (z, vz): predict with the world vertical acceleration
   (J1 a - g e3)_z; update with the sonar when it is plausible: reading > the gate's minimum
   (the sonar floor: a floored reading says nothing) and |sonar - z| <= the innovation gate.
5. Horizontal velocity Kalman filter, state (vx, vy) inertial, one scalar filter per axis
   (A = 1, B = h, the package's): predict with 0.2 x the world acceleration; measurement the
   flow velocity with its rotation term removed (u + k z q, v - k z p) rotated to the inertial
   frame with the estimated attitude (body vertical velocity from the estimate); update only
   when z > 0.4 m, |flow - v| <= 5 m/s on both axes, |phi|, |theta| <= 0.6 rad, |p|, |q| <= 7 rad/s.
6. Position x, y: integral of the (updated) inertial velocity; z from the altitude filter.
Body rates out: the calibrated gyro, not low-passed (a filter would add lag to the rate loop).
Plain floats; standard library only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from math import asin, atan2, cos, pi, sin, sqrt
from operator import mul

from .rotations import body_to_inertial, check_not_singular
from .sensors import ACCEL_BIAS, ACCEL_SCALE, GYRO_BIAS, GYRO_SCALE

FIR_ORDER = 5
FIR_CUTOFF = 0.1


def fir_lowpass(order: int, cutoff: float) -> tuple:
    """Taps (order + 1) of a linear-phase low-pass FIR: the ideal impulse response of cut-off
    ``cutoff`` (normalised to Nyquist, 0 < cutoff < 1) times a Hamming window, scaled to DC gain 1
    (what MATLAB's fir1(order, cutoff) gives)."""
    if not 0.0 < cutoff < 1.0 or order < 1:
        raise ValueError(f"fir_lowpass: cutoff must be in (0, 1) and order >= 1, got {cutoff!r}, {order!r}")
    middle = order / 2.0
    taps = []
    for n in range(order + 1):
        x = n - middle
        ideal = cutoff if x == 0 else sin(pi * cutoff * x) / (pi * x)
        window = 0.54 - 0.46 * cos(2.0 * pi * n / order)
        taps.append(ideal * window)
    total = sum(taps)
    return tuple(t / total for t in taps)


@dataclass(frozen=True, kw_only=True)
class EstimatorParams:
    """Estimator settings (SI), the support package's defaults.

    Calibration: accel_bias [m/s2], gyro_bias [rad/s], accel_scale, gyro_scale [1] (FLU triples).
    g [m/s2]; fir taps [1]; att_blend [1] (accelerometer weight), att_gate [1] (relative band of
    |a| around g). Altitude KF: alt_q [(m/s)^2 per step on vz], alt_r [m^2], alt_gate_min [m],
    alt_gate_innovation [m]. Velocity KF: vel_q [(m/s)^2], vel_r [(m/s)^2], vel_accel_gain [1],
    vel_gate_alt [m], vel_gate_innovation [m/s], vel_gate_angle [rad], vel_gate_rate [rad/s].
    flow_rotation_gain [1]: the share k of the rotation term removed from the flow.
    """

    accel_bias: tuple = ACCEL_BIAS
    accel_scale: tuple = ACCEL_SCALE
    gyro_bias: tuple = GYRO_BIAS
    gyro_scale: tuple = GYRO_SCALE
    g: float = 9.8
    fir: tuple = field(default_factory=lambda: fir_lowpass(FIR_ORDER, FIR_CUTOFF))
    att_blend: float = 0.001
    att_gate: float = 0.002
    alt_q: float = 5e-4
    alt_r: float = 0.1
    alt_gate_min: float = 0.44
    alt_gate_innovation: float = 0.3
    vel_q: float = 0.09
    vel_r: float = 5.0
    vel_accel_gain: float = 0.2
    vel_gate_alt: float = 0.4
    vel_gate_innovation: float = 5.0
    vel_gate_angle: float = 0.6
    vel_gate_rate: float = 7.0
    flow_rotation_gain: float = 0.8


# The estimator's state, a flat tuple of floats (saved with the FMU state):
STATE_LAYOUT = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi",
                "alt_p11", "alt_p12", "alt_p22", "vel_px", "vel_py")
N_STATE = len(STATE_LAYOUT)


def initial_state(*, x0=0.0, y0=0.0, z0=0.0, psi0=0.0, alt_p0=10.0, vel_p0=1.0) -> tuple:
    """Estimator state at rest at (x0, y0, z0) [m], heading psi0 [rad]; covariances P0 (alt_p0
    [m^2 and (m/s)^2] on the diagonal, vel_p0 [(m/s)^2] per axis)."""
    return (x0, y0, z0, 0.0, 0.0, 0.0, 0.0, 0.0, psi0, alt_p0, 0.0, alt_p0, vel_p0, vel_p0)


def calibrate(readings: tuple, bias: tuple, scale: tuple) -> tuple:
    """(reading - bias) / scale per axis."""
    return ((readings[0] - bias[0]) / scale[0], (readings[1] - bias[1]) / scale[1], (readings[2] - bias[2]) / scale[2])


def fir_push(history: tuple, sample: tuple, taps: tuple) -> tuple:
    """Push a 3-vector ``sample`` into ``history`` (the last len(taps) samples, newest first,
    flattened: 3 floats each); return (new history, filtered 3-vector)."""
    history = sample + history[:-3]
    return history, (sum(map(mul, taps, history[0::3])), sum(map(mul, taps, history[1::3])),
                     sum(map(mul, taps, history[2::3])))


def fir_fill(sample: tuple, taps: tuple) -> tuple:
    """A history as if ``sample`` had always been read."""
    return sample * len(taps)


def accel_attitude(a: tuple, g: float) -> tuple:
    """Roll and pitch (rad) of a vehicle at rest whose accelerometer reads ``a`` (FLU, m/s2)."""
    s = -a[0] / g
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    return atan2(a[1], a[2]), asin(s)


def accel_gate_open(a: tuple, g: float, gate: float) -> bool:
    """| |a| - g | <= gate g: the accelerometer sees (nearly) gravity alone."""
    return abs(sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) - g) <= gate * g


def sonar_gate_open(sonar: float, z: float, P: EstimatorParams) -> bool:
    """The sonar is used when above its floor (> alt_gate_min) and within alt_gate_innovation of z."""
    return sonar > P.alt_gate_min and abs(sonar - z) <= P.alt_gate_innovation


def flow_gate_open(z: float, innov_x: float, innov_y: float, phi: float, theta: float, p: float, q: float,
                   P: EstimatorParams) -> bool:
    """The flow is used above vel_gate_alt, innovations within vel_gate_innovation, and a tame
    attitude (|phi|, |theta| <= vel_gate_angle, |p|, |q| <= vel_gate_rate)."""
    return (z > P.vel_gate_alt and abs(innov_x) <= P.vel_gate_innovation and abs(innov_y) <= P.vel_gate_innovation
            and abs(phi) <= P.vel_gate_angle and abs(theta) <= P.vel_gate_angle
            and abs(p) <= P.vel_gate_rate and abs(q) <= P.vel_gate_rate)


def estimate_step(state: tuple, fir_history: tuple, readings: tuple, h: float, P: EstimatorParams) -> tuple:
    """One sample: (new state, new FIR history, outputs, flags).

    ``readings``: gyro p q r, accel x y z, sonar, pressure, flow vx vy (core.sensors.sample order).
    Raises rotations.EulerSingularityError if the estimated theta is at +-pi/2 (J2 undefined).
    ``fir_history``: () before the first sample: then as if the vehicle had been at rest and level,
    reading (0, 0, g), as the initial estimate assumes (not the first sample: in a co-simulation
    that is often taken before the thrust acts, and it would feed a free fall to the altitude
    filter for the FIR's length). ``outputs``: the plant's
    x y z vx vy vz phi theta psi p q r. ``flags``: (attitude blended, sonar used, flow used) 0/1.
    """
    x, y, z, vx, vy, vz, phi, theta, psi, a11, a12, a22, pvx, pvy = state
    p, q, r = calibrate(readings[0:3], P.gyro_bias, P.gyro_scale)
    acc = calibrate(readings[3:6], P.accel_bias, P.accel_scale)
    if not fir_history:
        fir_history = fir_fill((0.0, 0.0, P.g), P.fir)
    fir_history, a = fir_push(fir_history, acc, P.fir)
    g = P.g

    # attitude: gyro through J2, then the accelerometer blend when |a| ~ g
    sf, cf, ct = sin(phi), cos(phi), check_not_singular(theta)
    w = (sf * q + cf * r) / ct
    phi += h * (p + sin(theta) * w)
    theta += h * (cf * q - sf * r)
    psi += h * w
    blended = accel_gate_open(a, g, P.att_gate)
    if blended:
        roll, pitch = accel_attitude(a, g)
        b = P.att_blend
        phi = (1.0 - b) * phi + b * roll
        theta = (1.0 - b) * theta + b * pitch

    # world acceleration J1 a - g e3 with the new attitude
    R = body_to_inertial(phi, theta, psi)
    awx = R[0][0] * a[0] + R[0][1] * a[1] + R[0][2] * a[2]
    awy = R[1][0] * a[0] + R[1][1] * a[1] + R[1][2] * a[2]
    awz = R[2][0] * a[0] + R[2][1] * a[1] + R[2][2] * a[2] - g

    # altitude KF: x = (z, vz), A = [1 h; 0 1], B = [0; h], G Q G^T = diag(0, alt_q)
    z, vz = z + h * vz, vz + h * awz
    a11, a12, a22 = a11 + h * (2.0 * a12 + h * a22), a12 + h * a22, a22 + P.alt_q
    sonar = readings[6]
    alt_used = sonar_gate_open(sonar, z, P)
    if alt_used:
        s = a11 + P.alt_r
        k1, k2 = a11 / s, a12 / s
        innov = sonar - z
        z, vz = z + k1 * innov, vz + k2 * innov
        a11, a12, a22 = (1.0 - k1) * a11, (1.0 - k1) * a12, a22 - k2 * a12

    # horizontal velocity KF (inertial), measurement: the de-rotated flow turned to inertial axes
    vx, vy = vx + h * P.vel_accel_gain * awx, vy + h * P.vel_accel_gain * awy
    pvx, pvy = pvx + P.vel_q, pvy + P.vel_q
    kh = P.flow_rotation_gain * z
    fu, fv = readings[8] + kh * q, readings[9] - kh * p
    fw = R[0][2] * vx + R[1][2] * vy + R[2][2] * vz  # body vertical velocity of the estimate
    mx = R[0][0] * fu + R[0][1] * fv + R[0][2] * fw
    my = R[1][0] * fu + R[1][1] * fv + R[1][2] * fw
    flow_used = flow_gate_open(z, mx - vx, my - vy, phi, theta, p, q, P)
    if flow_used:
        kx, ky = pvx / (pvx + P.vel_r), pvy / (pvy + P.vel_r)
        vx, vy = vx + kx * (mx - vx), vy + ky * (my - vy)
        pvx, pvy = (1.0 - kx) * pvx, (1.0 - ky) * pvy

    x, y = x + h * vx, y + h * vy
    new_state = (x, y, z, vx, vy, vz, phi, theta, psi, a11, a12, a22, pvx, pvy)
    outputs = (x, y, z, vx, vy, vz, phi, theta, psi, p, q, r)
    return new_state, fir_history, outputs, (float(blended), float(alt_used), float(flow_used))
