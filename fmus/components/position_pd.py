"""PositionPD FMU: the virtual PD outer loop (uavcosim_fmus.core.position_pd, Eqs 8-23).

Sampled: do_step(t, h) computes thrust and desired angles from the inputs at t; they are held over
[t, t + h]. At initialisation the outputs are computed from the initial inputs.
"""
from __future__ import annotations

from .base import UavComponent
from ..core import params
from ..core.position_pd import position_pd

REF_INPUTS = (
    [(f"{a}_ref", "m", f"Reference {a} position") for a in "xyz"]
    + [(f"v{a}_ref", "m/s", f"Reference {a} velocity") for a in "xyz"]
    + [(f"a{a}_ref", "m/s2", f"Reference {a} acceleration") for a in "xyz"]
    + [("psi_cmd", "rad", "Commanded yaw angle (from the trajectory)")]
)
MEASURED_INPUTS = (
    [(a, "m", f"Measured inertial {a} position") for a in "xyz"]
    + [(f"v{a}", "m/s", f"Measured inertial {a} velocity") for a in "xyz"]
    + [("phi", "rad", "Measured roll angle"), ("theta", "rad", "Measured pitch angle"), ("psi", "rad", "Measured yaw angle")]
)
INPUT_NAMES = tuple(n for n, _, _ in REF_INPUTS + MEASURED_INPUTS)


class PositionPD(UavComponent):
    description = "Virtual PD position controller: thrust and desired roll/pitch/yaw from position errors (Eqs 8-23)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        vehicle, gains = params.vehicle("paper"), params.gains("paper")
        self.parameter("m", vehicle["m"], "kg", "Vehicle mass known to the controller", bound=">0")
        self.parameter("g", vehicle["g"], "m/s2", "Gravitational acceleration")
        self.parameter("k_t", vehicle["k_t"], "N.s/m", "Translational drag coefficient known to the controller")
        for a in "xyz":
            self.parameter(f"Kp_{a}", gains["Kp"], "1/s2", f"Proportional gain, {a} axis (paper: K_P = I)", tunable=True)
        for a in "xyz":
            self.parameter(f"Kd_{a}", gains["Kd"], "1/s", f"Derivative gain, {a} axis (paper: K_D = I)", tunable=True)
        for name, unit, text in REF_INPUTS + MEASURED_INPUTS:
            self.input(name, 0.0, unit, text)
        self.output("thrust", 0.0, "N", "Collective thrust command u (Eq 21)", depends_on=INPUT_NAMES)
        self.output("phi_ref", 0.0, "rad", "Desired roll angle (Eq 22)", depends_on=INPUT_NAMES)
        self.output("theta_ref", 0.0, "rad", "Desired pitch angle (Eq 23)", depends_on=INPUT_NAMES)
        self.output("psi_ref", 0.0, "rad", "Desired yaw angle (= psi_cmd)", depends_on=INPUT_NAMES)

    def check_parameters(self) -> None:
        self.require_finite("g", "k_t", "Kp_x", "Kp_y", "Kp_z", "Kd_x", "Kd_y", "Kd_z")

    def compute_outputs(self) -> None:
        self.thrust, self.phi_ref, self.theta_ref, self.psi_ref = position_pd(
            pos_ref=(self.x_ref, self.y_ref, self.z_ref),
            vel_ref=(self.vx_ref, self.vy_ref, self.vz_ref),
            acc_ref=(self.ax_ref, self.ay_ref, self.az_ref),
            psi_ref=self.psi_cmd,
            pos=(self.x, self.y, self.z),
            vel=(self.vx, self.vy, self.vz),
            att=(self.phi, self.theta, self.psi),
            m=self.m, g=self.g, k_t=self.k_t,
            Kp=(self.Kp_x, self.Kp_y, self.Kp_z),
            Kd=(self.Kd_x, self.Kd_y, self.Kd_z),
        )

    def step(self, t: float, h: float) -> None:
        self.compute_outputs()
