"""ReferenceTrajectory FMU: minimum-jerk moves per axis (uavcosim_fmus.core.trajectory).

A source (no inputs): after do_step(t, h) its outputs are the reference at t + h, after
initialisation at the start time. Defaults are the paper experiment's: 1 m moves of z at 0 s,
x at 10 s and y at 20 s, each lasting 4 s; yaw held at 0.
"""
from __future__ import annotations


from .base import UavComponent
from ..core.trajectory import Move, axis_reference

DEFAULT_MOVES = {"x": (10.0, 1.0), "y": (20.0, 1.0), "z": (0.0, 1.0), "psi": (0.0, 0.0)}  # axis -> (start s, size)
DEFAULT_DURATION = 4.0


class ReferenceTrajectory(UavComponent):
    description = "Position and yaw references from minimum-jerk moves, with first and second derivatives"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for axis, (start, size) in DEFAULT_MOVES.items():
            unit = "rad" if axis == "psi" else "m"
            self.parameter(f"{axis}_initial", 0.0, unit, f"Reference {axis} before any move")
            self.parameter(f"{axis}_move_start", start, "s", f"Time the {axis} move begins")
            self.parameter(f"{axis}_move_size", size, unit, f"Size of the {axis} move (0: no move)")
            self.parameter(f"{axis}_move_duration", DEFAULT_DURATION, "s", f"Duration of the {axis} move (0: a step)",
                           bound=">=0")
        for axis in "xyz":
            self.output(f"{axis}_ref", 0.0, "m", f"Reference {axis} position", depends_on=())
        for axis in "xyz":
            self.output(f"v{axis}_ref", 0.0, "m/s", f"Reference {axis} velocity (first derivative)", depends_on=())
        for axis in "xyz":
            self.output(f"a{axis}_ref", 0.0, "m/s2", f"Reference {axis} acceleration (second derivative)", depends_on=())
        self.output("psi_ref", 0.0, "rad", "Reference yaw angle", depends_on=())
        self._moves = {}

    def check_parameters(self) -> None:
        for axis in DEFAULT_MOVES:
            names = [f"{axis}_initial", f"{axis}_move_start", f"{axis}_move_size", f"{axis}_move_duration"]
            self.require_finite(*names)

    def derive(self) -> None:
        self._moves = {
            axis: (getattr(self, f"{axis}_initial"), (Move(start=getattr(self, f"{axis}_move_start"),
                                                           size=getattr(self, f"{axis}_move_size"),
                                                           duration=getattr(self, f"{axis}_move_duration")),))
            for axis in DEFAULT_MOVES
        }

    def compute_outputs(self) -> None:
        self._evaluate(self.start_time)

    def _evaluate(self, t: float) -> None:
        m = self._moves
        self.x_ref, self.vx_ref, self.ax_ref = axis_reference(t, *m["x"])
        self.y_ref, self.vy_ref, self.ay_ref = axis_reference(t, *m["y"])
        self.z_ref, self.vz_ref, self.az_ref = axis_reference(t, *m["z"])
        self.psi_ref = axis_reference(t, *m["psi"])[0]

    def step(self, t: float, h: float) -> None:
        self._evaluate(t + h)
