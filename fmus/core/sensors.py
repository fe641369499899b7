"""Sensor models of the Parrot Mambo (MathWorks' minidrone model, read in our FLU frame).

Frames: inertial z up, body x forward, y left, z up (FLU), as the plant. MathWorks states its
numbers in NED/FRD; each is applied per axis of our frame (docs/flight-test.md, "Sensors"):

* IMU (gyro, accelerometer): reading = clamp(scale * truth + bias + sigma * n, -limit, limit),
  n ~ N(0, 1), per axis. Truth: body rates p, q, r (rad/s); specific force in body axes (m/s2,
  hovering level (0, 0, +g)). FRD -> FLU flips y and z, so MathWorks' biases (bx, by, bz) become
  (bx, -by, -bz) here; scale factors and noise levels are per axis and keep their values.
* Sonar: altitude z (m, z up: MathWorks' -z_NED) plus noise, floored at ``sonar_floor``.
* Pressure: p0 - gradient * z (Pa): MathWorks' p0 + 12.017 z_NED, z_NED = -z.
* Optical flow: body horizontal velocity plus the rotation term a downward camera sees, in FLU
  (u - k h q, v + k h p), k = 0.8 (MathWorks' (u + 0.8 h q, v - 0.8 h p) in FRD); see
  :func:`optical_flow`.

Noise: a generator of our own (SplitMix64, state one int < 2^64) so that a run is reproducible
bit for bit for a given seed and the generator state can be saved and restored with the FMU state.
Gaussians by Box-Muller, two per draw. Standard library only; plain floats.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import cos, log, sin, sqrt, tau

from .rotations import body_to_inertial

MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_TWO_POW_M32 = 1.0 / (1 << 32)

# MathWorks' sensorsVars.m, stated in FRD; converted to FLU by flu_from_frd below.
SAMPLE_TIME = 0.005  # s: the model's sample time, at which the noise powers were stated
ACCEL_SCALE = (1.00596, 1.00383, 0.99454)
GYRO_SCALE = (0.99861, 1.00644, 0.99997)
ACCEL_BIAS_FRD = (0.09, -0.06, 0.337)  # m/s2
GYRO_BIAS_FRD = (-0.0095, -0.0075, 0.0015)  # rad/s
ACCEL_NOISE_POWER = (2.18e-4, 1.86e-4, 3.73e-4)  # (m/s2)^2 s, band-limited white noise "power"
GYRO_NOISE_POWER = (1.07e-8, 1.30e-8, 1.19e-8)  # (rad/s)^2 s
ACCEL_LIMIT = 50.0  # m/s2
GYRO_LIMIT = 10.0  # rad/s
SONAR_FLOOR = 0.44  # m
PRESSURE_P0 = 101270.95  # Pa at z = 0
PRESSURE_GRADIENT = 12.017  # Pa/m: the pressure falls by this per metre up
FLOW_ROTATION_GAIN = 0.8  # 1
MATHWORKS_SEED = 41
# Not in MathWorks' model (its sonar, pressure and flow are noiseless); a real sensor has noise.
# Uncertain values of our choosing (docs/flight-test.md): about 1 cm for an ultrasonic ranger,
# about 1 Pa (8 cm) for a MEMS barometer, 0.05 m/s for the flow velocity.
SONAR_SIGMA = 0.01  # m
PRESSURE_SIGMA = 1.0  # Pa
FLOW_SIGMA = 0.05  # m/s


def flu_from_frd(v: tuple) -> tuple:
    """A body vector given in FRD (x forward, y right, z down) in our FLU axes: (x, -y, -z)."""
    return (v[0], -v[1], -v[2])


def sigma_from_power(power: float, sample_time: float = SAMPLE_TIME) -> float:
    """Per-sample standard deviation of Simulink's band-limited white noise of ``power`` (PSD
    height, unit^2 s) sampled every ``sample_time`` s: sigma = sqrt(power / sample_time)."""
    return sqrt(power / sample_time)


ACCEL_BIAS = flu_from_frd(ACCEL_BIAS_FRD)
GYRO_BIAS = flu_from_frd(GYRO_BIAS_FRD)
ACCEL_SIGMA = tuple(sigma_from_power(p) for p in ACCEL_NOISE_POWER)
GYRO_SIGMA = tuple(sigma_from_power(p) for p in GYRO_NOISE_POWER)


# ---------------------------------------------------------------------------- noise generator
def seed_state(seed: int) -> int:
    """The generator state (int in [0, 2^64)) for an integer seed (any int; taken mod 2^64)."""
    return splitmix64(seed & MASK64)[1]  # one round, so that nearby seeds start far apart


def splitmix64(state: int) -> tuple[int, int]:
    """One SplitMix64 step (Steele, Lea, Flood 2014): (new state, 64-bit output)."""
    state = (state + _GOLDEN) & MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return state, z ^ (z >> 31)


def gaussians(state: int, count: int) -> tuple[int, list]:
    """``count`` (even) independent N(0, 1) samples and the new generator state (Box-Muller).

    One SplitMix64 draw per pair: its high 32 bits give u1 in (0, 1] (so log(u1) is finite; the
    largest |sample| is sqrt(-2 ln 2^-32) = 6.66), its low 32 bits u2 in [0, 1). SplitMix64 is
    inlined: this is the sensors' hot path.
    """
    out = []
    append = out.append
    for _ in range(count // 2):
        state = (state + _GOLDEN) & MASK64
        z = ((state ^ (state >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        z ^= z >> 31
        radius = sqrt(-2.0 * log(((z >> 32) + 1) * _TWO_POW_M32))
        angle = tau * ((z & 0xFFFFFFFF) * _TWO_POW_M32)
        append(radius * cos(angle))
        append(radius * sin(angle))
    return state, out


# ---------------------------------------------------------------------------- sensor models
@dataclass(frozen=True, kw_only=True)
class SensorParams:
    """Sensor parameters (SI). Per-axis triples in body x, y, z (FLU) order.

    accel_scale/gyro_scale [1]; accel_bias [m/s2], gyro_bias [rad/s] (what the sensor adds: the
    estimator's calibration plus any calibration error); accel_sigma [m/s2], gyro_sigma [rad/s],
    sonar_sigma [m], pressure_sigma [Pa], flow_sigma [m/s]: per-sample standard deviations before
    ``noise_scale`` [1]; accel_limit [m/s2], gyro_limit [rad/s] (> 0, symmetric saturation);
    sonar_floor [m]; pressure_p0 [Pa], pressure_gradient [Pa/m]; flow_rotation_gain [1].
    """

    accel_scale: tuple = ACCEL_SCALE
    accel_bias: tuple = ACCEL_BIAS
    accel_sigma: tuple = ACCEL_SIGMA
    accel_limit: float = ACCEL_LIMIT
    gyro_scale: tuple = GYRO_SCALE
    gyro_bias: tuple = GYRO_BIAS
    gyro_sigma: tuple = GYRO_SIGMA
    gyro_limit: float = GYRO_LIMIT
    sonar_floor: float = SONAR_FLOOR
    sonar_sigma: float = SONAR_SIGMA
    pressure_p0: float = PRESSURE_P0
    pressure_gradient: float = PRESSURE_GRADIENT
    pressure_sigma: float = PRESSURE_SIGMA
    flow_rotation_gain: float = FLOW_ROTATION_GAIN
    flow_sigma: float = FLOW_SIGMA
    noise_scale: float = 1.0


# Order of the standard normals drawn per sample (always all of them, so that the stream, and with
# it every IMU reading, does not depend on the flow hold or on which sigmas are zero).
NOISE_CHANNELS = ("gyro_p", "gyro_q", "gyro_r", "accel_x", "accel_y", "accel_z", "sonar_alt", "pressure",
                  "flow_vx", "flow_vy")
N_NOISE = len(NOISE_CHANNELS)


def saturate(value: float, limit: float) -> float:
    """value clamped to [-limit, limit]."""
    return limit if value > limit else (-limit if value < -limit else value)


def imu_axis(truth: float, scale: float, bias: float, noise: float, limit: float) -> float:
    """One IMU axis: clamp(scale * truth + bias + noise, -limit, limit) (noise already scaled)."""
    return saturate(scale * truth + bias + noise, limit)


def sonar(z: float, noise: float, floor: float) -> float:
    """Sonar altitude (m): max(z + noise, floor); z up (MathWorks: -z_NED)."""
    value = z + noise
    return value if value > floor else floor


def pressure(z: float, noise: float, p0: float, gradient: float) -> float:
    """Static pressure (Pa) at altitude z (m, up): p0 - gradient z + noise."""
    return p0 - gradient * z + noise


def optical_flow(state: tuple, gain: float) -> tuple:
    """Optical-flow body velocity (m/s) in FLU: (u - k h q, v + k h p), k = ``gain``.

    A downward camera at height h (= z) over flat ground sees a ground point at r = (0, 0, -h) in
    body axes move, relative to the rotating body, at r' = -v_b - omega x r; omega x r =
    (-h q, h p, 0) in FLU, so r' = (-(u - h q), -(v + h p), .): a pitch rate looks like forward
    motion of -h q, a roll rate like sideways motion of +h p. MathWorks keeps k = 0.8 of that
    term; in FRD (q_FRD = -q, p_FRD = p, v_FRD = -v) it reads (u + k h q, v - k h p) there.
    """
    vx, vy, vz, phi, theta, psi, p, q = state[3], state[4], state[5], state[6], state[7], state[8], state[9], state[10]
    R = body_to_inertial(phi, theta, psi)
    u = R[0][0] * vx + R[1][0] * vy + R[2][0] * vz  # J1^T v, first two rows
    v = R[0][1] * vx + R[1][1] * vy + R[2][1] * vz
    kh = gain * state[2]
    return (u - kh * q, v + kh * p)


def sample(state: tuple, acc: tuple, normals: list, P: SensorParams) -> tuple:
    """One sample of every sensor from the true plant state (12 floats, plant.STATE_NAMES) and the
    body specific force ``acc`` (m/s2), with standard normals ``normals`` (N_NOISE floats in
    NOISE_CHANNELS order). Returns (gyro p q r, accel x y z, sonar, pressure, flow vx vy).
    """
    k = P.noise_scale
    gs, gb, gn, gl = P.gyro_scale, P.gyro_bias, P.gyro_sigma, P.gyro_limit
    as_, ab, an, al = P.accel_scale, P.accel_bias, P.accel_sigma, P.accel_limit
    fx, fy = optical_flow(state, P.flow_rotation_gain)
    return (
        imu_axis(state[9], gs[0], gb[0], k * gn[0] * normals[0], gl),
        imu_axis(state[10], gs[1], gb[1], k * gn[1] * normals[1], gl),
        imu_axis(state[11], gs[2], gb[2], k * gn[2] * normals[2], gl),
        imu_axis(acc[0], as_[0], ab[0], k * an[0] * normals[3], al),
        imu_axis(acc[1], as_[1], ab[1], k * an[1] * normals[4], al),
        imu_axis(acc[2], as_[2], ab[2], k * an[2] * normals[5], al),
        sonar(state[2], k * P.sonar_sigma * normals[6], P.sonar_floor),
        pressure(state[2], k * P.pressure_sigma * normals[7], P.pressure_p0, P.pressure_gradient),
        fx + k * P.flow_sigma * normals[8],
        fy + k * P.flow_sigma * normals[9],
    )
