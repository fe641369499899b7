"""ReferenceTrajectory FMU through fmpy: the default experiment's moves against the quintic by hand.

Each move is s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 of its size, tau = (t - start)/duration. The
expected numbers below are exact binary fractions worked out by hand; e.g. at tau = 1/2:
s = 10/8 - 15/16 + 6/32 = 1/2, s'/T = (30/4 - 60/8 + 30/16)/4 = 15/32, s''/T^2 = (30 - 45 + 15)/16
= 0; at tau = 1/4: s = 10/64 - 15/256 + 6/1024 = 53/512, s' = (30/16 - 60/64 + 30/256)/4 = 135/512,
s'' = (15 - 180/16 + 120/64)/16 = 45/128.
"""
from __future__ import annotations

import numpy as np
import pytest

from _fmi import STEP, fmu_instances, start, values  # noqa: F401 (fixture)

OUTPUTS = ("x_ref", "y_ref", "z_ref", "vx_ref", "vy_ref", "vz_ref", "ax_ref", "ay_ref", "az_ref", "psi_ref")

HALF = (0.5, 15 / 32, 0.0)  # (s, s'/T, s''/T^2) at tau = 1/2, T = 4 s
QUARTER = (53 / 512, 135 / 512, 45 / 128)  # at tau = 1/4
DONE = (1.0, 0.0, 0.0)
BEFORE = (0.0, 0.0, 0.0)


def expected(x, y, z):
    """Output dict from per-axis (position, velocity, acceleration) triples; psi_ref = 0."""
    return {"x_ref": x[0], "y_ref": y[0], "z_ref": z[0], "vx_ref": x[1], "vy_ref": y[1],
            "vz_ref": z[1], "ax_ref": x[2], "ay_ref": y[2], "az_ref": z[2], "psi_ref": 0.0}


# Default moves: z from 0 s, x from 10 s, y from 20 s, each 1 m over 4 s.
DEFAULT_CASES = {
    1.0: expected(BEFORE, BEFORE, QUARTER),
    2.0: expected(BEFORE, BEFORE, HALF),
    12.0: expected(HALF, BEFORE, DONE),
    21.0: expected(DONE, QUARTER, DONE),
    22.0: expected(DONE, HALF, DONE),
    30.0: expected(DONE, DONE, DONE),
}


@pytest.fixture
def trajectory(built_fmus, load_fmu):
    def make(name="trajectory", **start_values):
        return start(load_fmu, built_fmus["ReferenceTrajectory"], name, **start_values)
    return make


def test_default_experiment_against_the_quintic_by_hand(trajectory):
    fmu = trajectory("defaults")
    assert values(fmu, *OUTPUTS) == expected(BEFORE, BEFORE, BEFORE)  # at the start time, 0 s
    n = round(30.0 / STEP)
    recorded = np.empty((n + 1, len(OUTPUTS)))
    recorded[0] = fmu.get(*OUTPUTS)
    for k in range(n):
        fmu.slave.doStep(k * STEP, STEP)
        recorded[k + 1] = fmu.get(*OUTPUTS)
    for t, want in DEFAULT_CASES.items():
        got = dict(zip(OUTPUTS, recorded[round(t / STEP)]))
        # The communication point k*STEP + STEP differs from t by a rounding (~1e-15 s), which
        # moves the values by at most |derivative| * 1e-15: 1e-12 is ample.
        assert got == pytest.approx(want, abs=1e-12), t

    # Derivatives consistent with the positions: central differences over the 5 ms grid have
    # error h^2/6 |x'''| <= 25e-6/6 * 60/64 = 3.9e-6 (s''' <= 60 at tau = 0 and 1, over T^3 = 64).
    pos, vel, acc = recorded[:, 0:3], recorded[:, 3:6], recorded[:, 6:9]
    np.testing.assert_allclose((pos[2:] - pos[:-2]) / (2 * STEP), vel[1:-1], rtol=0, atol=4e-6)
    # For the acceleration: h^2/6 |x''''| <= 25e-6/6 * 360/256 = 5.9e-6 (s'''' = -360 + 720 tau),
    # except at the ends of each move, where the jerk jumps (60/64 m/s3): skip those samples.
    fd_acc = (vel[2:] - vel[:-2]) / (2 * STEP)
    times = np.arange(1, n) * STEP
    ends = np.zeros_like(times, dtype=bool)
    for edge in (0.0, 4.0, 10.0, 14.0, 20.0, 24.0):
        ends |= np.abs(times - edge) < 1.5 * STEP
    np.testing.assert_allclose(fd_acc[~ends], acc[1:-1][~ends], rtol=0, atol=6e-6)
    # And the position is the integral of the velocity. Trapezoid rule (Euler-Maclaurin): error
    # h^2/12 (a(t) - a(0)) + O(h^4), |a| <= 0.361 m/s2 (s'' peaks at 5.77 at tau = 0.211): <= 1.5e-6.
    integral = np.concatenate([[np.zeros(3)], np.cumsum((vel[1:] + vel[:-1]) * STEP / 2, axis=0)])
    np.testing.assert_allclose(integral, pos, rtol=0, atol=2e-6)
    assert np.all(recorded[:, 9] == 0.0)  # psi_ref held at 0


@pytest.mark.parametrize("t, h", [(0.0, 2.0), (1.0, 1.0), (11.5, 0.5), (21.995, 0.005)])
def test_outputs_after_do_step_are_the_reference_at_t_plus_h(trajectory, t, h):
    """A source: doStep(t, h) publishes the reference at t + h, whatever the step size. An
    importer may start anywhere, so reach t first (the FMU only evaluates the time it is given)."""
    fmu = trajectory(f"step_{t}")
    if t > 0:
        fmu.slave.doStep(0.0, t)
    fmu.slave.doStep(t, h)
    want = DEFAULT_CASES[round(t + h, 9)]  # 21.995 + 0.005 is 22 only up to a rounding
    assert values(fmu, *OUTPUTS) == pytest.approx(want, abs=1e-12)


def test_move_parameters_are_used(trajectory):
    """x starts at 0.3 m and moves by -2 m over 2 s from t = 1 s; psi moves by 0.8 rad over 4 s
    from 3 s; y's move is a step (duration 0); z does not move (size 0)."""
    fmu = trajectory("custom", x_initial=0.3, x_move_start=1.0, x_move_size=-2.0, x_move_duration=2.0,
                     y_initial=-1.0, y_move_start=1.2, y_move_size=0.5, y_move_duration=0.0,
                     z_initial=2.0, z_move_size=0.0,
                     psi_initial=0.1, psi_move_start=3.0, psi_move_size=0.8, psi_move_duration=4.0)
    fmu.slave.doStep(0.0, 1.0)
    assert values(fmu, "x_ref", "y_ref", "z_ref", "psi_ref") == {"x_ref": 0.3, "y_ref": -1.0, "z_ref": 2.0,
                                                                 "psi_ref": 0.1}
    fmu.slave.doStep(1.0, 0.5)  # t = 1.5: x at tau = 1/4 of a 2 s move
    T = 2.0
    got = values(fmu, *OUTPUTS)
    assert got["x_ref"] == pytest.approx(0.3 - 2.0 * 53 / 512, abs=1e-15)
    assert got["vx_ref"] == pytest.approx(-2.0 * (135 / 128) / T, abs=1e-15)  # ds/dtau = 135/128
    assert got["ax_ref"] == pytest.approx(-2.0 * (45 / 8) / T ** 2, abs=1e-14)  # d2s/dtau2 = 45/8
    assert (got["y_ref"], got["vy_ref"], got["ay_ref"]) == (-0.5, 0.0, 0.0)  # stepped at 1.2 s
    assert (got["z_ref"], got["vz_ref"], got["az_ref"]) == (2.0, 0.0, 0.0)
    fmu.slave.doStep(1.5, 3.5)  # t = 5: psi at tau = 1/2
    assert fmu.get("psi_ref")[0] == pytest.approx(0.1 + 0.8 * 0.5, abs=1e-15)
    assert fmu.get("x_ref")[0] == pytest.approx(-1.7, abs=1e-15)


@pytest.mark.parametrize("t0", [2.0, 21.0])
def test_outputs_at_initialisation_are_the_reference_at_the_start_time(built_fmus, fmu_instances, t0):
    fmu = fmu_instances(built_fmus["ReferenceTrajectory"], f"start_{t0}", start_time=t0)
    assert values(fmu, *OUTPUTS) == pytest.approx(DEFAULT_CASES[t0], abs=1e-15)
    fmu.slave.doStep(t0, 10.0)
    assert values(fmu, *OUTPUTS) == pytest.approx(DEFAULT_CASES[{2.0: 12.0, 21.0: 30.0}[t0]], abs=1e-15)
