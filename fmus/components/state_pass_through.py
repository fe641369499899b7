"""StatePassThrough FMU: the true state in the estimator's place (for the true-state scenario and
the swap test). Inputs ``<name>_true`` (FMI forbids an input and an output of one name), outputs
the plant's names x ... r; feedthrough: after do_step(t, h) each output equals its input at t,
and at initialisation the input set then."""
from __future__ import annotations

from ..core.plant import STATE_NAMES
from .base import UavComponent
from .plant import STATE_TEXT, STATE_UNITS


class StatePassThrough(UavComponent):
    description = "True-state stand-in for the state estimator: outputs x ... r equal the inputs x_true ... r_true"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.input(f"{name}_true", 0.0, unit, f"True {text} (the plant's {name})")
        for name, unit, text in zip(STATE_NAMES, STATE_UNITS, STATE_TEXT):
            self.output(name, 0.0, unit, f"{text[0].upper() + text[1:]}, passed through", depends_on=(f"{name}_true",))

    def compute_outputs(self) -> None:
        self.step(self.start_time, 0.0)

    def step(self, t: float, h: float) -> None:
        (self.x, self.y, self.z, self.vx, self.vy, self.vz, self.phi, self.theta, self.psi, self.p, self.q,
         self.r) = (self.x_true, self.y_true, self.z_true, self.vx_true, self.vy_true, self.vz_true, self.phi_true,
                    self.theta_true, self.psi_true, self.p_true, self.q_true, self.r_true)
