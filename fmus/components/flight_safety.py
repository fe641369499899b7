"""FlightSafety FMU: the crash monitor (uavcosim_fmus.core.safety) that cuts the motors.

Sampled feedthrough: do_step(t, h) checks the inputs at t; crash_flag and motor_enable then hold
over [t, t + h), so safety.motor_enable -> mixer.motor_enable cuts the motors in the same step.
A raised flag is latched: crash_flag keeps the first flag raised and motor_enable stays 0 until
the instance is reset. At initialisation nothing is checked (the flags start at 0, motors on).

With stop_on_crash = 1 (the default) the step that raises a flag logs, at WARNING,
"crash flag N (name): <what crossed which bound> at t = ... s" and do_step returns False:
pythonfmu makes that fmi2Discard with fmi2Terminated = true, and since nothing was logged at
ERROR, an importer such as uavcosim ends the run as terminated (the vehicle crashed; the tool did
not fail). Later steps of the same instance are discarded again with the same line. With
stop_on_crash = 0 the run goes on with the motors cut.
"""
from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from .base import UavComponent
from ..core.safety import FLAG_NAMES, SafetyBounds, check, fence_margin

INPUTS = ("x", "y", "vx", "vy", "vz", "z_true", "flow_vx", "flow_vy", "x_true", "y_true")
FLAG_LIST = ", ".join(f"{n} {name}" for n, name in FLAG_NAMES.items())


class FlightSafety(UavComponent):
    description = ("Crash monitor of the flight test: geofence, position rate, floor contact and optical-flow "
                   "error flags of the flight code, and the gazebo's ceiling and nets on the true position "
                   "(latched); a raised flag cuts the motors and, with stop_on_crash, ends the run")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        b = SafetyBounds()
        self.parameter("x_max", b.x_max, "m", "Geofence: flag 1 when |x| of the estimate exceeds it (gazebo 3 m wide)", bound=">0")
        self.parameter("y_max", b.y_max, "m", "Geofence: flag 1 when |y| of the estimate exceeds it (gazebo 3 m deep)", bound=">0")
        self.parameter("rate_max", b.rate_max, "m/s", "Flag 2 when |vx|, |vy| or |vz| of the estimate exceeds it", bound=">0")
        self.parameter("floor_z", b.floor_z, "m", "Floor height: flag 3 when the true z is below it after take-off")
        self.parameter("takeoff_height", b.takeoff_height, "m",
                       "Take-off: the floor check is armed once the true z was above this height")
        self.parameter("flow_error_max", b.flow_error_max, "m/s",
                       "Flag 99 when |flow_vx - vx| or |flow_vy - vy| exceeds it (MathWorks: 6 m/s)", bound=">0")
        self.integer_parameter("stop_on_crash", 1, "1: a raised flag ends the run (do_step discards, terminated); "
                                                   "0: the run goes on with the motors cut", allowed=(0, 1))
        for axis in "xy":
            self.input(axis, 0.0, "m", f"Estimated inertial {axis} position")
        for axis in "xyz":
            self.input(f"v{axis}", 0.0, "m/s", f"Estimated inertial {axis} velocity")
        self.input("z_true", 0.0, "m", "True altitude z (up), for floor contact and the gazebo's ceiling")
        self.input("flow_vx", 0.0, "m/s", "Optical-flow velocity, body x")
        self.input("flow_vy", 0.0, "m/s", "Optical-flow velocity, body y")
        self.output("crash_flag", 0.0, "1", f"First crash flag raised, latched: 0 none, {FLAG_LIST}", depends_on=INPUTS)
        self.output("motor_enable", 1.0, "1", "1 motors on, 0 cut (latched once a flag is raised)", depends_on=INPUTS)
        self.output("fence_margin", 0.0, "m", "min(x_max - |x|, y_max - |y|): distance inside the geofence (negative: out)",
                    depends_on=("x", "y"))
        # the gazebo (declared last: the older variables keep their value references)
        self.parameter("gazebo_half_x", b.gazebo_half_x, "m", "Gazebo net: flag 12 when the true |x| exceeds it "
                       "(the paper's 3 m x 3 m gazebo)", bound=">0")
        self.parameter("gazebo_half_y", b.gazebo_half_y, "m", "Gazebo net: flag 13 when the true |y| exceeds it", bound=">0")
        self.parameter("gazebo_height", b.gazebo_height, "m", "Gazebo ceiling: flag 11 when the true z exceeds it "
                       "(the paper's 2.4 m)", bound=">0")
        self.input("x_true", 0.0, "m", "True x position, for the gazebo's nets")
        self.input("y_true", 0.0, "m", "True y position, for the gazebo's nets")
        self._airborne = False
        self._crash = None  # the logged line of the raised flag
        self._B = None

    state_attributes = ("_airborne", "_crash")

    def check_parameters(self) -> None:
        self.require_finite("floor_z", "takeoff_height")
        if not self.takeoff_height >= self.floor_z:
            self.fail(f"parameter takeoff_height must be >= floor_z, got takeoff_height = {self.takeoff_height!r}, "
                      f"floor_z = {self.floor_z!r}")

    def derive(self) -> None:
        self._B = SafetyBounds(x_max=self.x_max, y_max=self.y_max, rate_max=self.rate_max, floor_z=self.floor_z,
                               takeoff_height=self.takeoff_height, flow_error_max=self.flow_error_max,
                               gazebo_half_x=self.gazebo_half_x, gazebo_half_y=self.gazebo_half_y,
                               gazebo_height=self.gazebo_height)

    def compute_outputs(self) -> None:
        self.fence_margin = fence_margin(self.x, self.y, self._B)

    def step(self, t: float, h: float) -> None:
        self.fence_margin = fence_margin(self.x, self.y, self._B)
        if self._crash is not None:
            return
        trip, self._airborne = check(x=self.x, y=self.y, vx=self.vx, vy=self.vy, vz=self.vz, z_true=self.z_true,
                                     flow_vx=self.flow_vx, flow_vy=self.flow_vy, airborne=self._airborne, B=self._B,
                                     x_true=self.x_true, y_true=self.y_true)
        if trip is not None:
            self.crash_flag = float(trip.flag)
            self.motor_enable = 0.0
            self._crash = f"crash flag {trip.flag} ({trip.name}): {trip.what} at t = {t:.9g} s"

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not super().do_step(current_time, step_size):
            return False
        if self._crash is not None and self.stop_on_crash:
            self.log(f"{type(self).__name__} instance {self.instance_name!r}: {self._crash}; stop_on_crash = 1: the run ends",
                     Fmi2Status.warning)
            return False
        return True
