"""PositionPD FMU through fmpy: hover and a hand-computed case of Eqs 21-23 (docs/model.md).

The expectation is written out again with numpy from docs/model.md ("Outer loop"), with the
rotation built as Rz(psi) Ry(theta) Rx(phi) rather than the core's closed-form thrust axis. Both
are a few dozen roundings of O(1) numbers, so agreement to 1e-12 is a real check.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from _fmi import J1, STEP, start, step, values

OUTPUTS = ("thrust", "phi_ref", "theta_ref", "psi_ref")


@pytest.fixture
def pd(built_fmus, load_fmu):
    def make(name="pd", **start_values):
        return start(load_fmu, built_fmus["PositionPD"], name, **start_values)
    return make


@pytest.mark.parametrize("m, g", [(0.063, 9.8), (1.5, 9.81)])
def test_hover_gives_mg_and_level_attitude(pd, m, g):
    here = dict(x=1.0, y=-2.0, z=3.0)
    fmu = pd("hover", m=m, g=g, **here, **{f"{k}_ref": v for k, v in here.items()})
    want = {"thrust": m * g, "phi_ref": 0.0, "theta_ref": 0.0, "psi_ref": 0.0}
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=1e-15, abs=0)  # m*(0+0+g)*1: one rounding
    fmu.slave.doStep(0.0, STEP)
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=1e-15, abs=0)
    # At hover a commanded yaw only turns the reference yaw; roll and pitch stay level.
    step(fmu, STEP, STEP, psi_cmd=0.7, psi=0.7)
    assert values(fmu, *OUTPUTS) == pytest.approx({**want, "psi_ref": 0.7}, rel=1e-15, abs=1e-16)


CASE = {
    "params": dict(m=0.07, g=9.81, k_t=0.01, Kp_x=1.2, Kp_y=0.8, Kp_z=1.5, Kd_x=0.9, Kd_y=1.1, Kd_z=1.3),
    "ref": dict(x_ref=1.0, y_ref=-0.5, z_ref=2.0, vx_ref=0.2, vy_ref=0.1, vz_ref=-0.3,
                ax_ref=0.05, ay_ref=-0.02, az_ref=0.1, psi_cmd=0.4),
    "meas": dict(x=0.8, y=-0.3, z=1.7, vx=0.1, vy=0.3, vz=-0.1, phi=0.05, theta=-0.08, psi=0.3),
}


def expected_pd(params, ref, meas):
    """docs/model.md: U = eta1d'' + K_D (eta1d' - eta1') + K_P (eta1d - eta1);
    a = U + g e3 + (k_t/m) eta1' (measured velocity); u = m a^T J1 e3;
    phi_d = asin((a_x s(psi_d) - a_y c(psi_d))/|a|); theta_d = atan2(a_x c(psi_d) + a_y s(psi_d), a_z)."""
    P = params
    Kp = np.array([P["Kp_x"], P["Kp_y"], P["Kp_z"]])
    Kd = np.array([P["Kd_x"], P["Kd_y"], P["Kd_z"]])
    pos_d = np.array([ref["x_ref"], ref["y_ref"], ref["z_ref"]])
    vel_d = np.array([ref["vx_ref"], ref["vy_ref"], ref["vz_ref"]])
    acc_d = np.array([ref["ax_ref"], ref["ay_ref"], ref["az_ref"]])
    pos = np.array([meas["x"], meas["y"], meas["z"]])
    vel = np.array([meas["vx"], meas["vy"], meas["vz"]])
    U = acc_d + Kd * (vel_d - vel) + Kp * (pos_d - pos)
    a = U + np.array([0.0, 0.0, P["g"]]) + P["k_t"] / P["m"] * vel
    thrust = P["m"] * a @ (J1(meas["phi"], meas["theta"], meas["psi"]) @ np.array([0.0, 0.0, 1.0]))
    psi_d = ref["psi_cmd"]
    phi_d = math.asin((a[0] * math.sin(psi_d) - a[1] * math.cos(psi_d)) / np.linalg.norm(a))
    theta_d = math.atan2(a[0] * math.cos(psi_d) + a[1] * math.sin(psi_d), a[2])
    return {"thrust": thrust, "phi_ref": phi_d, "theta_ref": theta_d, "psi_ref": psi_d}, a


def test_hand_computed_case_with_errors_yaw_and_tilt(pd):
    want, a = expected_pd(**CASE)
    # sanity of the case itself: every term contributes (errors, drag, tilt, yaw)
    assert abs(want["phi_ref"]) > 0.01 and abs(want["theta_ref"]) > 0.01
    fmu = pd("case", **CASE["params"], **CASE["ref"], **CASE["meas"])
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=0, abs=1e-12)  # at initialisation
    fmu.slave.doStep(0.0, STEP)
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=0, abs=1e-12)  # sampled at t = 0
    # Geometric meaning: the desired attitude's thrust axis points along the demanded a.
    b3 = J1(want["phi_ref"], want["theta_ref"], want["psi_ref"]) @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(b3, a / np.linalg.norm(a), rtol=0, atol=1e-12)


def test_outputs_follow_the_inputs_of_the_step(pd):
    """Sampled: doStep(t, h) computes from the inputs set at t; changing one input changes the
    outputs after the next step exactly as the formula says (here: the drag term uses the
    measured velocity, so vx enters twice -- through K_D and through k_t/m)."""
    fmu = pd("sampled", **CASE["params"], **CASE["ref"], **CASE["meas"])
    fmu.slave.doStep(0.0, STEP)
    meas = {**CASE["meas"], "vx": -0.4}
    want, _ = expected_pd(CASE["params"], CASE["ref"], meas)
    step(fmu, STEP, STEP, vx=-0.4)
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=0, abs=1e-12)
    # Gains are tunable: a new K_P takes effect at the next step.
    params = {**CASE["params"], "Kp_z": 3.0}
    want, _ = expected_pd(params, CASE["ref"], meas)
    step(fmu, 2 * STEP, STEP, Kp_z=3.0)
    assert values(fmu, *OUTPUTS) == pytest.approx(want, rel=0, abs=1e-12)
