"""Crash flags (uavcosim_fmus.core.safety): each trips exactly beyond its bound, never at it."""
import math

import pytest

from uavcosim_fmus.core import safety
from uavcosim_fmus.core.safety import SafetyBounds

B = SafetyBounds()
CALM = dict(x=0.0, y=0.0, vx=0.0, vy=0.0, vz=0.0, z_true=1.0, flow_vx=0.0, flow_vy=0.0)


def above(v):
    return math.nextafter(v, math.inf)


def below(v):
    return math.nextafter(v, -math.inf)


def test_defaults_are_the_gazebo_and_the_documented_bounds():
    assert (B.x_max, B.y_max, B.rate_max, B.floor_z, B.takeoff_height, B.flow_error_max) == (1.5, 1.5, 3.0, 0.0, 0.1, 6.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_geofence_trips_beyond_the_bound_on_either_axis(sign):
    assert safety.geofence(sign * 1.5, sign * 1.5, B) is None
    assert safety.geofence(sign * above(1.5), 0.0, B) == f"|x| = {above(1.5):.6g} m > x_max = 1.5 m"
    assert safety.geofence(0.0, sign * above(1.5), B).startswith("|y| = ")
    narrow = SafetyBounds(x_max=0.25, y_max=2.0)
    assert safety.geofence(0.25, 2.0, narrow) is None and safety.geofence(above(0.25), 0.0, narrow)
    assert safety.geofence(0.0, above(2.0), narrow) and safety.geofence(0.0, -above(2.0), narrow)


@pytest.mark.parametrize("axis", ["vx", "vy", "vz"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_position_rate_trips_beyond_the_bound_on_each_axis(axis, sign):
    v = dict(vx=0.0, vy=0.0, vz=0.0)
    assert safety.position_rate(**{**v, axis: sign * 3.0}, B=B) is None
    why = safety.position_rate(**{**v, axis: sign * above(3.0)}, B=B)
    assert why.startswith(f"|{axis}| = ") and why.endswith("> rate_max = 3 m/s")


def test_floor_contact_only_after_take_off():
    assert safety.floor_contact(-0.01, False, B) is None  # still on the floor at the start
    assert safety.floor_contact(0.0, True, B) is None  # at the floor: no trip
    assert safety.floor_contact(below(0.0), True, B) == f"true z = {below(0.0):.6g} m < floor_z = 0 m after take-off"
    raised = SafetyBounds(floor_z=0.2, takeoff_height=0.3)
    assert safety.floor_contact(0.2, True, raised) is None and safety.floor_contact(below(0.2), True, raised)


def test_take_off_latches_beyond_its_height():
    assert not safety.has_taken_off(0.1, False, B)  # at the height: not yet
    assert safety.has_taken_off(above(0.1), False, B)
    assert safety.has_taken_off(-5.0, True, B)  # latched


@pytest.mark.parametrize("axis", ["x", "y"])
def test_flow_error_trips_beyond_the_bound(axis):
    v = dict(flow_vx=0.0, flow_vy=0.0, vx=0.0, vy=0.0)
    assert safety.flow_error(**{**v, f"flow_v{axis}": 6.5, f"v{axis}": 0.5}, B=B) is None  # |6.5 - 0.5| = 6 exactly
    assert safety.flow_error(**{**v, f"flow_v{axis}": -6.0}, B=B) is None
    why = safety.flow_error(**{**v, f"flow_v{axis}": above(6.0)}, B=B)
    assert why.startswith(f"|flow_v{axis} - v{axis}| = ") and why.endswith("flow_error_max = 6 m/s")
    assert safety.flow_error(**{**v, f"v{axis}": below(-6.0)}, B=B)


def test_check_names_the_first_flag_in_order_and_updates_the_take_off_latch():
    trip, airborne = safety.check(**CALM, airborne=False, B=B)
    assert trip is None and airborne
    everything = dict(x=2.0, y=0.0, vx=4.0, vy=0.0, vz=0.0, z_true=-1.0, flow_vx=20.0, flow_vy=0.0)
    order = [(safety.GEOFENCE, "geofence", dict(x=2.0)), (safety.POSITION_RATE, "position rate", dict(vx=4.0, flow_vx=4.0)),
             (safety.FLOOR_CONTACT, "floor contact", dict(z_true=-1.0)), (safety.FLOW_ERROR, "flow error", dict(flow_vx=20.0))]
    trip, _ = safety.check(**everything, airborne=True, B=B)
    assert (trip.flag, trip.name) == (1, "geofence")
    for flag, name, changes in order:
        trip, _ = safety.check(**{**CALM, **changes}, airborne=True, B=B)
        assert (trip.flag, trip.name) == (flag, name), changes
    trip, airborne = safety.check(**{**CALM, "z_true": -1.0}, airborne=False, B=B)
    assert trip is None and not airborne  # below the floor before take-off: the start


def test_fence_margin():
    assert safety.fence_margin(1.0, -0.2, B) == 0.5
    assert safety.fence_margin(0.0, -1.75, B) == -0.25


# ------------------------------------------------------------------ the gazebo (true position)
def test_the_gazebo_defaults_are_the_papers_3_by_3_by_2_4_m():
    assert (B.gazebo_half_x, B.gazebo_half_y, B.gazebo_height) == (1.5, 1.5, 2.4)


def test_the_ceiling_trips_beyond_the_gazebo_height_on_the_true_altitude():
    assert safety.gazebo_ceiling(2.4, B) is None
    why = safety.gazebo_ceiling(above(2.4), B)
    assert why.startswith("true z = ") and why.endswith("> gazebo_height = 2.4 m")
    trip, _ = safety.check(**{**CALM, "z_true": 8.46}, airborne=True, B=B)
    assert (trip.flag, trip.name) == (11, "gazebo ceiling")


@pytest.mark.parametrize("axis,flag", [("x", 12), ("y", 13)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_net_trips_beyond_its_half_width_on_the_true_position(axis, flag, sign):
    trip, _ = safety.check(**CALM, airborne=True, B=B, **{f"{axis}_true": sign * 1.5})
    assert trip is None
    trip, _ = safety.check(**CALM, airborne=True, B=B, **{f"{axis}_true": sign * above(1.5)})
    assert (trip.flag, trip.name) == (flag, f"gazebo net {axis}")
    assert trip.what.startswith(f"true |{axis}| = ") and trip.what.endswith(f"gazebo_half_{axis} = 1.5 m")
    # the estimate inside the geofence does not matter: the vehicle is in the net
    assert CALM[axis] == 0.0


def test_the_flight_codes_flags_come_before_the_gazebos_and_the_gazebo_order_is_11_12_13():
    trip, _ = safety.check(**{**CALM, "x": 2.0}, airborne=True, B=B, x_true=2.0)
    assert trip.flag == safety.GEOFENCE  # same sample: the flight code's cut is named
    trip, _ = safety.check(**{**CALM, "z_true": 3.0}, airborne=True, B=B, x_true=2.0, y_true=2.0)
    assert trip.flag == safety.GAZEBO_CEILING
    trip, _ = safety.check(**CALM, airborne=True, B=B, x_true=2.0, y_true=2.0)
    assert trip.flag == safety.GAZEBO_NET_X
    narrow = SafetyBounds(gazebo_half_x=0.5, gazebo_half_y=0.4, gazebo_height=1.0)
    assert safety.check(**{**CALM, "z_true": 0.9}, airborne=True, B=narrow, y_true=0.41)[0].flag == safety.GAZEBO_NET_Y


def test_every_flag_has_a_distinct_code_and_name():
    assert len(set(safety.FLAG_NAMES.values())) == len(safety.FLAG_NAMES) == 7
