"""StateEstimator FMU: the support package's estimator (uavcosim_fmus.core.estimator) behind FMI.

Sampled feedthrough: do_step(t, h) processes the sensor readings set at t (which the sensor FMU
sampled one step earlier) and publishes the estimate at once, so the outputs after do_step(t, h)
depend on the inputs at t (declared per output in ModelStructure: p q r on the gyro only, ...;
``pressure`` reaches no output, the package's altitude filter uses the sonar). At initialisation
the outputs are the initial estimate (x0, y0, z0, psi0, at rest), and so they stay after the
first do_step: its readings are the sensors' initial outputs, which are no sample of a step (the
orchestrator may initialise the sensors before the plant, so they can even hold start values).

The outputs carry the plant's names and units, so controllers connect to ``estimator.x`` where
they connect to ``plant.x``.
"""
from __future__ import annotations

from math import isfinite

from ..core import estimator as E
from ..core.plant import STATE_NAMES
from ..core.rotations import EulerSingularityError
from .base import UavComponent
from .plant import STATE_TEXT, STATE_UNITS
from .sensors import IMU_AXES, SENSOR_OUTPUTS

GYRO = ("gyro_p", "gyro_q", "gyro_r")
ACCEL = ("accel_x", "accel_y", "accel_z")
FLOW = ("flow_vx", "flow_vy")
# Which readings reach which output within one step (the algebraic dependencies).
DEPENDS = {
    **dict.fromkeys(("p", "q", "r"), GYRO),
    **dict.fromkeys(("phi", "theta", "psi"), GYRO + ACCEL),
    **dict.fromkeys(("z", "vz", "alt_update"), GYRO + ACCEL + ("sonar_alt",)),
    **dict.fromkeys(("x", "y", "vx", "vy", "flow_update"), GYRO + ACCEL + ("sonar_alt",) + FLOW),
    "att_update": ACCEL,
}
FLAGS = (
    ("att_update", "1 when this step blended the accelerometer attitude (|a| within att_gate of g), else 0"),
    ("alt_update", "1 when this step used the sonar in the altitude filter (gates passed), else 0"),
    ("flow_update", "1 when this step used the optical flow in the velocity filter (gates passed), else 0"),
)
SETTINGS = (  # name, unit, description, bound
    ("g", "m/s2", "Gravity the estimator assumes (the plant's Table 1 value)", ">0"),
    ("fir_cutoff", "1", "Accelerometer FIR low-pass (order 5, Hamming) cut-off, normalised to Nyquist (package: 0.1)", ">0"),
    ("att_blend", "1", "Accelerometer weight of the complementary filter (package: 0.001)", ">=0"),
    ("att_gate", "1", "Blend only while ||a| - g| <= att_gate g (package: 0.002)", ">=0"),
    ("alt_q", "m2/s2", "Altitude filter process noise on vz per step (package: 5e-4)", ">=0"),
    ("alt_r", "m2", "Altitude filter sonar measurement noise (package: 0.1)", ">0"),
    ("alt_p0", "m2", "Altitude filter initial covariance, both diagonal entries (package: 10)", ">=0"),
    ("alt_gate_min", "m", "Sonar used only when its reading exceeds this (package: 0.44, the sonar floor)", None),
    ("alt_gate_innovation", "m", "Sonar used only when |sonar - z| <= this (package: 0.3)", ">=0"),
    ("vel_q", "m2/s2", "Velocity filter process noise per step and axis (package: 0.09)", ">=0"),
    ("vel_r", "m2/s2", "Velocity filter flow measurement noise (package: 5)", ">0"),
    ("vel_p0", "m2/s2", "Velocity filter initial covariance per axis (not in the facts; our choice 1)", ">=0"),
    ("vel_accel_gain", "1", "Share of the world acceleration the velocity prediction uses (package: 0.2)", None),
    ("vel_gate_alt", "m", "Flow used only above this estimated altitude (package: 0.4)", None),
    ("vel_gate_innovation", "m/s", "Flow used only when |flow - v| <= this on both axes (package: 5)", ">=0"),
    ("vel_gate_angle", "rad", "Flow used only when |phi|, |theta| <= this (package: 0.6)", ">=0"),
    ("vel_gate_rate", "rad/s", "Flow used only when |p|, |q| <= this (package: 7)", ">=0"),
    ("flow_rotation_gain", "1", "Share k of the rotation term removed from the flow: (u + k z q, v - k z p); "
                                "0 = none (the sensor's k is 0.8)", None),
)


class StateEstimator(UavComponent):
    description = (
        "State estimator of MathWorks' Parrot minidrone support package (FLU axes): calibration, FIR "
        "low-pass, complementary attitude filter, altitude and velocity Kalman filters with gating, "
        "position by integration; outputs the plant's state names"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = E.EstimatorParams()
        for kind, axes, unit in IMU_AXES:
            biases, scales = getattr(defaults, f"{kind}_bias"), getattr(defaults, f"{kind}_scale")
            for i, axis in enumerate(axes):
                self.parameter(f"{kind}_bias_{axis}", biases[i], unit, f"Calibration: {kind} bias subtracted, axis {axis}")
                self.parameter(f"{kind}_scale_{axis}", scales[i], "1", f"Calibration: {kind} scale undone, axis {axis}",
                               bound=">0")
        for name, unit, text, bound in SETTINGS:
            start = E.FIR_CUTOFF if name == "fir_cutoff" else (10.0 if name == "alt_p0" else
                                                               (1.0 if name == "vel_p0" else getattr(defaults, name)))
            self.parameter(name, start, unit, text, bound=bound)
        for name, unit, text in zip(("x0", "y0", "z0", "psi0"), ("m", "m", "m", "rad"),
                                    ("x", "y", "z (altitude, up)", "yaw")):
            self.parameter(name, 0.0, unit, f"Initial estimate of {text} (the vehicle starts at rest)")
        for name, unit, text in SENSOR_OUTPUTS:
            self.input(name, 0.0, unit, f"{text} (the sensors' output)")
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.output(name, 0.0, unit, f"Estimated {text}", depends_on=DEPENDS[name])
        for name, text in FLAGS:
            self.output(name, 0.0, "1", text, depends_on=DEPENDS[name])
        self._state = E.initial_state()
        self._fir = ()
        self._P = None

    state_attributes = ("_state", "_fir")  # the filters' state and the FIR history (() before the first step)

    def check_parameters(self) -> None:
        self.require_finite(*(v.name for v in self._decls if v.causality == "parameter"))
        if not self.fir_cutoff < 1.0:
            self.fail(f"parameter fir_cutoff must be in (0, 1) (a fraction of the Nyquist frequency), got {self.fir_cutoff!r}")

    def derive(self) -> None:
        def triple(kind, axes, what):
            return tuple(float(getattr(self, f"{kind}_{what}_{a}")) for a in axes)

        settings = {name: float(getattr(self, name)) for name, *_ in SETTINGS
                    if name not in ("fir_cutoff", "alt_p0", "vel_p0")}
        self._P = E.EstimatorParams(
            accel_bias=triple("accel", "xyz", "bias"), accel_scale=triple("accel", "xyz", "scale"),
            gyro_bias=triple("gyro", "pqr", "bias"), gyro_scale=triple("gyro", "pqr", "scale"),
            fir=E.fir_lowpass(E.FIR_ORDER, float(self.fir_cutoff)), **settings)

    def compute_outputs(self) -> None:
        self._state = E.initial_state(x0=self.x0, y0=self.y0, z0=self.z0, psi0=self.psi0,
                                      alt_p0=self.alt_p0, vel_p0=self.vel_p0)
        self._fir = ()
        s = self._state
        (self.x, self.y, self.z, self.vx, self.vy, self.vz, self.phi, self.theta, self.psi) = s[:9]
        self.p = self.q = self.r = 0.0
        self.att_update = self.alt_update = self.flow_update = 0.0

    def step(self, t: float, h: float) -> None:
        if not self._fir:
            # The first step after initialisation: the readings are the sensors' initial outputs,
            # no sample of a step (and, in a co-simulation, possibly taken before the plant's
            # initial state reached them): the estimate stays at the initial one for this step.
            self._fir = E.fir_fill((0.0, 0.0, self._P.g), self._P.fir)
            return
        readings = (self.gyro_p, self.gyro_q, self.gyro_r, self.accel_x, self.accel_y, self.accel_z,
                    self.sonar_alt, self.pressure, self.flow_vx, self.flow_vy)
        try:
            self._state, self._fir, out, flags = E.estimate_step(self._state, self._fir, readings, h, self._P)
        except EulerSingularityError as exc:
            self.fail(f"the estimate at t = {t!r} s: {exc}")
        if not isfinite(sum(out)):  # one check on the hot path; the message names the culprits
            bad = ", ".join(f"{n} = {v!r}" for n, v in zip(STATE_NAMES, out) if not isfinite(v))
            self.fail(f"the estimate diverged in the step from t = {t!r} s ({bad}); readings: "
                      + ", ".join(f"{n} = {v:.6g}" for (n, *_), v in zip(SENSOR_OUTPUTS, readings)))
        (self.x, self.y, self.z, self.vx, self.vy, self.vz,
         self.phi, self.theta, self.psi, self.p, self.q, self.r) = out
        self.att_update, self.alt_update, self.flow_update = flags
