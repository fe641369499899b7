"""Crash monitor of the flight code: the crash flags, each a pure test against its bound.

Every test trips only *beyond* its bound (a value exactly at the bound is still safe), so a bound
is a value the vehicle may reach. Flags (the numbering of MathWorks' flight code, plus 2 and 3
for the paper's rate rule and floor contact):

* 1 geofence: |x| > x_max or |y| > y_max, on the estimate (what the drone knows). Default the
  paper's gazebo, 3 m x 3 m: 1.5 m each side of the centre (MathWorks' default is 10 m).
* 2 position rate: |vx|, |vy| or |vz| > rate_max, on the estimate, per axis (the paper: "the
  rate of change of the position exceeds a chosen value"). Default 3 m/s: the paper's 1 m moves
  take at least about 1 s (Table 7: x rises 10 -> 90 % in 1.08 s, a mean of 0.74 m/s), a smooth
  move peaks at about twice its mean speed (1.875 x for a minimum-jerk move), so about 1.5 m/s;
  twice that leaves room for the estimate's noise and still stops a runaway within half the
  gazebo (1.5 m at 3 m/s is 0.5 s).
* 3 floor contact: the *true* altitude below the floor, z_true < floor_z, once the vehicle has
  taken off, i.e. once z_true was above takeoff_height. The run starts on the floor (z = 0,
  where our plant has no ground) and the first samples of a take-off may dip a hair below it
  (the delayed estimate, the motor lag); that is not a crash, hitting the floor on the way back
  is. The true altitude, because the estimate is what failed when the vehicle hits the floor.
* 99 flow error: |flow_vx - vx| or |flow_vy - vy| > flow_error_max (MathWorks' flag 99,
  6 m/s): the optical flow and the velocity estimate disagree, so the estimate is not trusted.
  The flow is a body-axis velocity and the estimate inertial: equal at psi = 0 (the paper's
  trajectory); under a yaw the bound then also covers the rotation.

The gazebo's flags: the real flight had a 3 m x 3 m x 2.4 m netted gazebo around it, which no
flag of the flight code watches (it knows only the estimate). Where the *true* vehicle meets a
net or the ceiling, the flight is over whatever the code believes, so these flags use the truth:

* 11 gazebo ceiling: z_true > gazebo_height (default the paper's 2.4 m).
* 12 gazebo net x: |x_true| > gazebo_half_x; 13 gazebo net y: |y_true| > gazebo_half_y
  (default 1.5 m each: the paper's 3 m x 3 m, centred on the start).

They are checked after the flight code's (1, 2, 3, 99): in a sample where both trip, the flight
code's flag is named (it cut the motors at that moment; the contact happened at the same one).

All inputs in SI: positions m, velocities m/s.
"""
from __future__ import annotations

from dataclasses import dataclass

NONE, GEOFENCE, POSITION_RATE, FLOOR_CONTACT, FLOW_ERROR = 0, 1, 2, 3, 99
GAZEBO_CEILING, GAZEBO_NET_X, GAZEBO_NET_Y = 11, 12, 13
FLAG_NAMES = {GEOFENCE: "geofence", POSITION_RATE: "position rate", FLOOR_CONTACT: "floor contact",
              FLOW_ERROR: "flow error", GAZEBO_CEILING: "gazebo ceiling", GAZEBO_NET_X: "gazebo net x",
              GAZEBO_NET_Y: "gazebo net y"}


@dataclass(frozen=True, kw_only=True)
class SafetyBounds:
    """x_max, y_max [m] geofence half-widths; rate_max [m/s]; floor_z [m] (z up) and
    takeoff_height [m] for floor contact; flow_error_max [m/s]; gazebo_half_x, gazebo_half_y [m]
    the nets' distances from the centre, gazebo_height [m] the ceiling."""

    x_max: float = 1.5
    y_max: float = 1.5
    rate_max: float = 3.0
    floor_z: float = 0.0
    takeoff_height: float = 0.1
    flow_error_max: float = 6.0
    gazebo_half_x: float = 1.5
    gazebo_half_y: float = 1.5
    gazebo_height: float = 2.4


@dataclass(frozen=True)
class Trip:
    """A raised flag: its number, name and the sentence saying what crossed which bound."""

    flag: int
    what: str

    @property
    def name(self) -> str:
        return FLAG_NAMES[self.flag]


def geofence(x: float, y: float, B: SafetyBounds) -> str | None:
    """Why flag 1 trips (|x| > x_max or |y| > y_max) or None; x, y in m."""
    if abs(x) > B.x_max:
        return f"|x| = {abs(x):.6g} m > x_max = {B.x_max:g} m"
    if abs(y) > B.y_max:
        return f"|y| = {abs(y):.6g} m > y_max = {B.y_max:g} m"
    return None


def position_rate(vx: float, vy: float, vz: float, B: SafetyBounds) -> str | None:
    """Why flag 2 trips (any |v_i| > rate_max) or None; velocities in m/s."""
    for axis, v in (("vx", vx), ("vy", vy), ("vz", vz)):
        if abs(v) > B.rate_max:
            return f"|{axis}| = {abs(v):.6g} m/s > rate_max = {B.rate_max:g} m/s"
    return None


def has_taken_off(z_true: float, airborne: bool, B: SafetyBounds) -> bool:
    """The take-off latch: True from the first sample with z_true > takeoff_height [m] on."""
    return airborne or z_true > B.takeoff_height


def floor_contact(z_true: float, airborne: bool, B: SafetyBounds) -> str | None:
    """Why flag 3 trips (airborne and z_true < floor_z) or None; z in m, up."""
    if airborne and z_true < B.floor_z:
        return f"true z = {z_true:.6g} m < floor_z = {B.floor_z:g} m after take-off"
    return None


def flow_error(flow_vx: float, flow_vy: float, vx: float, vy: float, B: SafetyBounds) -> str | None:
    """Why flag 99 trips (|flow - v| > flow_error_max on x or y) or None; m/s."""
    for axis, flow, v in (("x", flow_vx, vx), ("y", flow_vy, vy)):
        if abs(flow - v) > B.flow_error_max:
            return (f"|flow_v{axis} - v{axis}| = {abs(flow - v):.6g} m/s > flow_error_max = "
                    f"{B.flow_error_max:g} m/s")
    return None


def gazebo_ceiling(z_true: float, B: SafetyBounds) -> str | None:
    """Why flag 11 trips (z_true > gazebo_height) or None; z in m, up."""
    if z_true > B.gazebo_height:
        return f"true z = {z_true:.6g} m > gazebo_height = {B.gazebo_height:g} m"
    return None


def gazebo_net(axis: str, true: float, half: float) -> str | None:
    """Why a net flag trips (|true| > half, both in m) or None; ``axis`` names the position."""
    if abs(true) > half:
        return f"true |{axis}| = {abs(true):.6g} m > gazebo_half_{axis} = {half:g} m"
    return None


def check(*, x: float, y: float, vx: float, vy: float, vz: float, z_true: float, flow_vx: float,
          flow_vy: float, airborne: bool, B: SafetyBounds, x_true: float = 0.0,
          y_true: float = 0.0) -> tuple[Trip | None, bool]:
    """(the first flag that trips, in the order 1, 2, 3, 99, 11, 12, 13, or None; the take-off
    latch after this sample). ``airborne`` is the latch before it. The take-off test comes first,
    so a sample cannot take off and hit the floor at once (takeoff_height >= floor_z)."""
    airborne = has_taken_off(z_true, airborne, B)
    for flag, why in ((GEOFENCE, geofence(x, y, B)),
                      (POSITION_RATE, position_rate(vx, vy, vz, B)),
                      (FLOOR_CONTACT, floor_contact(z_true, airborne, B)),
                      (FLOW_ERROR, flow_error(flow_vx, flow_vy, vx, vy, B))):
        if why is not None:
            return Trip(flag, why), airborne
    for flag, why in ((GAZEBO_CEILING, gazebo_ceiling(z_true, B)),
                      (GAZEBO_NET_X, gazebo_net("x", x_true, B.gazebo_half_x)),
                      (GAZEBO_NET_Y, gazebo_net("y", y_true, B.gazebo_half_y))):
        if why is not None:
            return Trip(flag, why), airborne
    return None, airborne


def fence_margin(x: float, y: float, B: SafetyBounds) -> float:
    """min(x_max - |x|, y_max - |y|) [m]: how far inside the geofence (negative: outside)."""
    return min(B.x_max - abs(x), B.y_max - abs(y))
