"""QuadrotorPlant FMU: the 6-DOF model of uavcosim_fmus.core.plant behind FMI.

Communication-step semantics: inputs (thrust, torques) are held over [t, t + h]; the rotor forces
and Omega follow from them through the mixer and are constant over the step. After do_step(t, h)
the pose/rate outputs are the state at t + h and f1..f4, Omega those of the step just taken, so no
output depends on the inputs set at the same instant (ModelStructure dependencies=""). acc_x/y/z
are the specific force of the state at t + h with the thrust of the step just taken (what an
accelerometer sampled at t + h reads while that thrust still acts); at initialisation, like
f1..f4, they use the thrust set before initialisation.
"""
from __future__ import annotations

import math
from math import isfinite

from .base import UavComponent
from ..core import params
from ..core.attitude_model import DISTURBANCE_FREQUENCY, DISTURBANCE_WEIGHTS
from ..core.mixer import forces_from_commands, relative_rotor_speed
from ..core.plant import STATE_NAMES, PlantParams, integrate, specific_force
from ..core.rotations import EulerSingularityError, check_not_singular

STATE_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("rad",) * 3 + ("rad/s",) * 3
STATE_TEXT = (
    "inertial x position", "inertial y position", "inertial z position (up)",
    "inertial x velocity", "inertial y velocity", "inertial z velocity",
    "roll angle (ZYX Euler)", "pitch angle (ZYX Euler)", "yaw angle (ZYX Euler)",
    "body roll rate", "body pitch rate", "body yaw rate",
)

VEHICLE_VARIABLES = (  # name, unit, description
    ("m", "kg", "Vehicle mass (Table 1)"),
    ("g", "m/s2", "Gravitational acceleration (Table 1)"),
    ("k_t", "N.s/m", "Translational drag coefficient (Table 1)"),
    ("k_r", "N.m.s", "Rotational drag coefficient: drag torque -k_r nu2 (Table 1)"),
    ("l", "m", "Arm length, rotor to centre (Table 1)"),
    ("d", "m", "Drag factor: yaw torque per unit rotor force (Table 1)"),
    ("I_R", "kg.m2", "Propeller (rotor) inertia (Table 1 as printed by default; docs/model.md)"),
    ("Ix", "kg.m2", "Moment of inertia about body x (Table 1)"),
    ("Iy", "kg.m2", "Moment of inertia about body y (Table 1)"),
    ("Iz", "kg.m2", "Moment of inertia about body z (Table 1)"),
    ("k_f", "N.s2", "Rotor thrust coefficient f_i = k_f Omega_i^2 (not in Table 1; docs/model.md)"),
    ("delta", "rad/s2", "Disturbance amplitude: nu2' gains h(t) delta (paper: 0.2)"),
)
# Physical bounds of the vehicle parameters (model description min, checked at initialisation).
BOUNDS = {**dict.fromkeys(("m", "Ix", "Iy", "Iz", "k_f", "l", "d"), ">0"), **dict.fromkeys(("g", "k_t", "k_r"), ">=0")}


def declare_disturbance_shape(component: UavComponent) -> None:
    """h(t) = sin(h_omega t) [h_p, h_q, h_r]: the plant applies it, the controllers know it."""
    for axis, w in zip("pqr", DISTURBANCE_WEIGHTS):
        component.parameter(f"h_{axis}", w, "1", f"Disturbance direction, {axis} component of h(t) (paper: 1, 0.8, 0.6)")
    component.parameter("h_omega", DISTURBANCE_FREQUENCY, "rad/s", "Disturbance frequency: h(t) ~ sin(h_omega t) (paper: 1)")


class QuadrotorPlant(UavComponent):
    description = (
        "6-DOF quadrotor (Parrot Mambo class), X configuration, with the disturbance h(t) delta "
        "(Eqs 1-7 of the adaptive-UAV paper, typos corrected); fixed-step RK4 inside each step"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        vehicle = params.vehicle("paper")
        for name, unit, text in VEHICLE_VARIABLES:
            self.parameter(name, vehicle[name], unit, text, bound=BOUNDS.get(name))
        declare_disturbance_shape(self)
        self.parameter("dt_internal", 0.0025, "s", "Maximum RK4 sub-step inside one communication step", bound=">0")
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.parameter(f"{name}0", 0.0, unit, f"Initial {text}")
        self.input("thrust", 0.0, "N", "Collective thrust u, held over the step")
        for axis, about in zip(("p", "q", "r"), ("x", "y", "z")):
            self.input(f"tau_{axis}", 0.0, "N.m", f"Torque about body {about} as applied (after any actuator fault), held over the step")
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.output(name, 0.0, unit, text[0].upper() + text[1:], depends_on=())
        self.output("Omega", 0.0, "rad/s", "Relative rotor speed Omega1 - Omega2 + Omega3 - Omega4 over the last step (Eq 4)", depends_on=())
        for i in range(1, 5):
            self.output(f"f{i}", 0.0, "N", f"Force of rotor {i} over the last step (mixer inverse, Eq 6)", depends_on=())
        for axis in "xyz":
            self.output(f"acc_{axis}", 0.0, "m/s2", f"Specific force along body {axis} at the end of the step, "
                        "(u/m) e3 - (k_t/m) J1^T v with u held over the step: what an ideal accelerometer "
                        "reads (hovering level: 0, 0, g)", depends_on=())
        self._state = (0.0,) * 12
        self._P = None

    state_attributes = ("_state",)  # the integrator's state; outputs are declared variables

    def check_parameters(self) -> None:
        self.require_finite("I_R", "delta", "h_p", "h_q", "h_r", "h_omega", *(f"{n}0" for n in STATE_NAMES))
        self._check_attitude(self.theta0, "theta0")

    def _check_attitude(self, theta: float, name: str) -> None:
        try:
            check_not_singular(theta)
        except ValueError as exc:
            self.fail(f"{name}: {exc}")

    def derive(self) -> None:
        self._P = PlantParams(
            m=self.m, g=self.g, k_t=self.k_t, k_r=self.k_r, I_R=self.I_R, Ix=self.Ix, Iy=self.Iy, Iz=self.Iz,
            delta=self.delta, disturbance_weights=(self.h_p, self.h_q, self.h_r), disturbance_frequency=self.h_omega,
        )

    def compute_outputs(self) -> None:
        self._state = tuple(float(getattr(self, f"{n}0")) for n in STATE_NAMES)
        self._apply_inputs()
        self._publish_state()

    def _apply_inputs(self) -> tuple:
        tau = (self.tau_p, self.tau_q, self.tau_r)
        forces = forces_from_commands(self.thrust, *tau, l=self.l, d=self.d)
        self.f1, self.f2, self.f3, self.f4 = forces
        self.Omega = relative_rotor_speed(forces, k_f=self.k_f)
        return tau

    def _publish_state(self) -> None:
        """The state outputs and the specific force of the state with the thrust of the step."""
        (self.x, self.y, self.z, self.vx, self.vy, self.vz,
         self.phi, self.theta, self.psi, self.p, self.q, self.r) = self._state
        self.acc_x, self.acc_y, self.acc_z = specific_force(self._state, self.thrust, self._P)

    def step(self, t: float, h: float) -> None:
        tau = self._apply_inputs()
        try:
            state = integrate(self._state, t, h, self.dt_internal, self.thrust, tau, self.Omega, self._P)
        except EulerSingularityError as exc:
            self.fail(f"state at t = {t!r} s: {exc}")
        except (ValueError, OverflowError):  # math.sin(inf) etc.: an RK4 stage blew up
            state = (math.inf,) * 12
        for name, value in zip(STATE_NAMES, state):
            if not isfinite(value):
                self.fail(f"the state diverged during the step from t = {t!r} s ({name} = {value!r}; "
                          f"state at t: " + ", ".join(f"{n} = {v:.6g}" for n, v in zip(STATE_NAMES, self._state)) + ")")
        self._state = state
        self._publish_state()
