"""MamboSensors FMU: IMU, sonar, pressure and optical flow of uavcosim_fmus.core.sensors behind FMI.

Sampling and the one-step delay: do_step(t, h) takes one sample of the inputs set at t (the
plant's true state and specific force at t) and publishes it as the outputs, which then hold over
[t + h, t + 2h): a consumer stepping at t + h sees the sample of t. So no output depends on an
input set at the same instant (ModelStructure dependencies=""). At initialisation the outputs are
a sample of the inputs set then (the plant's initial state; noise drawn as for any sample), as the
plant's f1..f4 and acc_* are computed from its initial inputs.

Noise: ``seed`` starts our own generator (core.sensors.splitmix64), whose state is part of the
FMU state: a run is reproducible bit for bit for a seed, also across get/set FMU state. Every
sample draws all ten normals, so the streams do not depend on ``flow_rate`` or on zero sigmas.
The sigmas are per-sample standard deviations; ``noise_scale`` multiplies all of them.

Optical-flow hold: ``flow_rate`` > 0 [1/s] takes a new flow sample only at the first step with
t >= the next sample time (the real sensor runs at about 60 Hz); 0 samples it every step.
"""
from __future__ import annotations

from ..core import sensors as S
from ..core.plant import STATE_NAMES
from .base import UavComponent
from .plant import STATE_TEXT, STATE_UNITS

SENSOR_OUTPUTS = (  # name, unit, description
    ("gyro_p", "rad/s", "Gyro reading about body x (scale, bias, noise, +-gyro_limit)"),
    ("gyro_q", "rad/s", "Gyro reading about body y (FLU)"),
    ("gyro_r", "rad/s", "Gyro reading about body z (FLU: up)"),
    ("accel_x", "m/s2", "Accelerometer reading along body x: specific force (scale, bias, noise, +-accel_limit)"),
    ("accel_y", "m/s2", "Accelerometer reading along body y (FLU)"),
    ("accel_z", "m/s2", "Accelerometer reading along body z (FLU: +g hovering level)"),
    ("sonar_alt", "m", "Sonar altitude: z + noise, floored at sonar_floor"),
    ("pressure", "Pa", "Static pressure: pressure_p0 - pressure_gradient z + noise"),
    ("flow_vx", "m/s", "Optical-flow body x velocity u - k h q + noise (k = flow_rotation_gain, h = z)"),
    ("flow_vy", "m/s", "Optical-flow body y velocity v + k h p + noise"),
)
IMU_AXES = (("gyro", "pqr", "rad/s"), ("accel", "xyz", "m/s2"))


class MamboSensors(UavComponent):
    description = (
        "Parrot Mambo sensors (MathWorks' minidrone model in FLU axes): gyro and accelerometer with "
        "scale, bias, seeded Gaussian noise and range limits, sonar altitude, pressure, optical-flow "
        "velocity; sampled each step, published with a one-step delay"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = S.SensorParams()
        self.integer_parameter("seed", S.MATHWORKS_SEED, "Seed of the noise generator (MathWorks: 41)",
                               allowed=(0, 2**31 - 1))
        self.parameter("noise_scale", 1.0, "1", "Multiplies every noise sigma (0: noiseless)", bound=">=0")
        source = {"scale": "MathWorks sensorsVars.m", "bias": "MathWorks, FRD (x, y, z) -> FLU (x, -y, -z)"}
        for kind, axes, unit in IMU_AXES:
            scales, biases, sigmas = (getattr(defaults, f"{kind}_{a}") for a in ("scale", "bias", "sigma"))
            powers = S.GYRO_NOISE_POWER if kind == "gyro" else S.ACCEL_NOISE_POWER
            for i, axis in enumerate(axes):
                self.parameter(f"{kind}_scale_{axis}", scales[i], "1", f"{kind} scale factor, axis {axis} ({source['scale']})",
                               bound=">0")
                self.parameter(f"{kind}_bias_{axis}", biases[i], unit,
                               f"{kind} bias, axis {axis}, as the estimator calibrates it ({source['bias']})")
                self.parameter(f"{kind}_cal_err_{axis}", 0.0, unit,
                               f"{kind} calibration error, axis {axis}: added to the bias the sensor has, "
                               "not known to the estimator")
                self.parameter(f"{kind}_sigma_{axis}", sigmas[i], unit,
                               f"{kind} noise sigma per sample, axis {axis}: sqrt(P/Ts), MathWorks' power "
                               f"P = {powers[i]!r} at Ts = {S.SAMPLE_TIME!r} s", bound=">=0")
            limit = defaults.gyro_limit if kind == "gyro" else defaults.accel_limit
            self.parameter(f"{kind}_limit", limit, unit, f"{kind} range: readings saturate at +-{kind}_limit", bound=">0")
        self.parameter("sonar_floor", defaults.sonar_floor, "m", "Lowest sonar reading (MathWorks: 0.44)", bound=">=0")
        self.parameter("sonar_sigma", defaults.sonar_sigma, "m", "Sonar noise sigma (not in MathWorks' model; our default)",
                       bound=">=0")
        self.parameter("pressure_p0", defaults.pressure_p0, "Pa", "Static pressure at z = 0 (MathWorks)", bound=">0")
        self.parameter("pressure_gradient", defaults.pressure_gradient, "Pa/m",
                       "Pressure drop per metre of altitude (MathWorks: 12.017)", bound=">=0")
        self.parameter("pressure_sigma", defaults.pressure_sigma, "Pa",
                       "Pressure noise sigma (not in MathWorks' model; our default)", bound=">=0")
        self.parameter("flow_rotation_gain", defaults.flow_rotation_gain, "1",
                       "Share k of the rotation term in the flow reading (u - k h q, v + k h p) (MathWorks: 0.8)")
        self.parameter("flow_sigma", defaults.flow_sigma, "m/s", "Optical-flow noise sigma (not in MathWorks' model; our default)",
                       bound=">=0")
        self.parameter("flow_rate", 0.0, "1/s", "Optical-flow sample rate, held between samples (0: every step; "
                       "the real sensor: about 60)", bound=">=0")
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.input(name, 0.0, unit, f"True {text} (the plant's output)")
        for axis in "xyz":
            self.input(f"acc_{axis}", 0.0, "m/s2", f"True specific force along body {axis} (the plant's acc_{axis})")
        for name, unit, text in SENSOR_OUTPUTS:
            self.output(name, 0.0, unit, text + "; the sample of the previous step", depends_on=())
        self._rng = 0
        self._flow_next = 0.0
        self._flow = (0.0, 0.0)
        self._P = None
        self._period = 0.0

    # the generator, the flow hold's next sample time and held value
    state_attributes = ("_rng", "_flow_next", "_flow")

    def check_parameters(self) -> None:
        self.require_finite(*(v.name for v in self._decls if v.causality == "parameter" and v.type == "Real"))

    def derive(self) -> None:
        def triple(kind, axes, what):
            return tuple(float(getattr(self, f"{kind}_{what}_{a}")) for a in axes)

        def biases(kind, axes):
            return tuple(b + e for b, e in zip(triple(kind, axes, "bias"), triple(kind, axes, "cal_err")))

        self._P = S.SensorParams(
            accel_scale=triple("accel", "xyz", "scale"), accel_bias=biases("accel", "xyz"),
            accel_sigma=triple("accel", "xyz", "sigma"), accel_limit=float(self.accel_limit),
            gyro_scale=triple("gyro", "pqr", "scale"), gyro_bias=biases("gyro", "pqr"),
            gyro_sigma=triple("gyro", "pqr", "sigma"), gyro_limit=float(self.gyro_limit),
            sonar_floor=float(self.sonar_floor), sonar_sigma=float(self.sonar_sigma),
            pressure_p0=float(self.pressure_p0), pressure_gradient=float(self.pressure_gradient),
            pressure_sigma=float(self.pressure_sigma), flow_rotation_gain=float(self.flow_rotation_gain),
            flow_sigma=float(self.flow_sigma), noise_scale=float(self.noise_scale),
        )
        self._period = 1.0 / self.flow_rate if self.flow_rate > 0.0 else 0.0

    def compute_outputs(self) -> None:
        self._rng = S.seed_state(self.seed)
        self._flow_next = self.start_time
        self._sample(self.start_time, 0.0)

    def step(self, t: float, h: float) -> None:
        self._sample(t, h)

    def _sample(self, t: float, h: float) -> None:
        state = (self.x, self.y, self.z, self.vx, self.vy, self.vz,
                 self.phi, self.theta, self.psi, self.p, self.q, self.r)
        self._rng, normals = S.gaussians(self._rng, S.N_NOISE)
        (self.gyro_p, self.gyro_q, self.gyro_r, self.accel_x, self.accel_y, self.accel_z,
         self.sonar_alt, self.pressure, fx, fy) = S.sample(state, (self.acc_x, self.acc_y, self.acc_z), normals, self._P)
        period = self._period
        if period == 0.0:
            self.flow_vx, self.flow_vy = fx, fy
            return
        if t >= self._flow_next - 1e-9 * max(h, period):
            self._flow = (fx, fy)
            # the next sample one period on; after a gap (a restart at a later time) from now
            nxt = self._flow_next + period
            self._flow_next = nxt if nxt > t else t + period
        self.flow_vx, self.flow_vy = self._flow
