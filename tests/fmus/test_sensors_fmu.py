"""MamboSensors FMU through fmpy: the one-step delay, exact noiseless readings, seeded noise
(reproducible bit for bit through the FMU, different per seed), the flow hold, FMU state."""
from __future__ import annotations

import math

import numpy as np
import pytest

from _fmi import STEP, start, values

GYRO, ACCEL = ("gyro_p", "gyro_q", "gyro_r"), ("accel_x", "accel_y", "accel_z")
OUTPUTS = GYRO + ACCEL + ("sonar_alt", "pressure", "flow_vx", "flow_vy")
# an ideal IMU: unit scale, no bias (MathWorks' values are checked in tests/core/test_sensors.py)
IDEAL = {f"{k}_{w}_{a}": (1.0 if w == "scale" else 0.0)
         for k, axes in (("gyro", "pqr"), ("accel", "xyz")) for a in axes for w in ("scale", "bias")}


@pytest.fixture
def sensors(built_fmus, load_fmu):
    def make(name="sensors", integers=None, **start_values):
        return start(load_fmu, built_fmus["MamboSensors"], name, integers=integers, **start_values)
    return make


def truth(k: int) -> dict:
    """Inputs that change every step (level, so the flow is the inertial velocity: psi = 0)."""
    return {"p": 0.01 * k, "q": -0.02 * k, "r": 0.005 * k, "acc_x": 0.1 * k, "acc_y": -0.05 * k, "acc_z": 9.8 + 0.01 * k,
            "z": 1.0 + 0.01 * k, "vx": 0.02 * k, "vy": -0.01 * k}


def test_outputs_are_the_sample_of_the_previous_step(sensors):
    fmu = sensors("delay", noise_scale=0.0, flow_rotation_gain=0.0, **IDEAL, **truth(0))
    assert values(fmu, "gyro_p", "accel_z", "sonar_alt") == {"gyro_p": 0.0, "accel_z": 9.8, "sonar_alt": 1.0}
    for k in range(1, 20):
        fmu.set(**truth(k))
        shown = values(fmu, *OUTPUTS)  # before the step: still the sample of step k - 1
        expected = truth(k - 1)
        assert [shown[n] for n in GYRO] == [expected["p"], expected["q"], expected["r"]]
        assert [shown[n] for n in ACCEL] == [expected["acc_x"], expected["acc_y"], expected["acc_z"]]
        assert shown["sonar_alt"] == expected["z"]
        assert (shown["flow_vx"], shown["flow_vy"]) == (expected["vx"], expected["vy"])
        fmu.slave.doStep(k * STEP, STEP)
        assert fmu.get("gyro_p")[0] == truth(k)["p"]  # after doStep(t_k): the sample of t_k


def test_noiseless_readings_are_exact(sensors):
    fmu = sensors("exact", noise_scale=0.0, gyro_scale_q=2.0, gyro_bias_q=0.5, gyro_cal_err_q=0.25,
                  accel_scale_z=0.5, accel_bias_z=-1.0, q=0.25, acc_z=9.0, z=0.2, vx=1.0, p=0.5,
                  pressure_p0=100000.0, pressure_gradient=12.0)
    fmu.slave.doStep(0.0, STEP)
    got = values(fmu, "gyro_q", "accel_z", "sonar_alt", "pressure", "flow_vx", "flow_vy")
    assert got["gyro_q"] == 2.0 * 0.25 + 0.75  # scale, bias plus the calibration error
    assert got["accel_z"] == 0.5 * 9.0 - 1.0
    assert got["sonar_alt"] == 0.44  # floored
    assert got["pressure"] == 100000.0 - 12.0 * 0.2
    assert got["flow_vx"] == pytest.approx(1.0 - 0.8 * 0.2 * 0.25, abs=1e-16)  # u - k h q
    assert got["flow_vy"] == pytest.approx(0.8 * 0.2 * 0.5, abs=1e-16)  # v + k h p


def test_readings_saturate_at_the_limits(sensors):
    fmu = sensors("sat", noise_scale=0.0, **IDEAL, p=12.0, q=-10.0, acc_x=60.0, acc_y=-50.0, acc_z=49.0)
    fmu.slave.doStep(0.0, STEP)
    assert fmu.get(*GYRO[:2], *ACCEL) == [10.0, -10.0, 50.0, -50.0, 49.0]


def _noisy_run(fmu, n=400):
    rows = []
    for k in range(n):
        fmu.set(**truth(k % 7))
        fmu.slave.doStep(k * STEP, STEP)
        rows.append(fmu.get(*OUTPUTS))
    return np.array(rows)


def test_a_seed_reproduces_bit_for_bit_and_another_seed_differs(sensors):
    a = _noisy_run(sensors("a", integers={"seed": 7}, sonar_sigma=0.01, flow_sigma=0.05))
    b = _noisy_run(sensors("b", integers={"seed": 7}, sonar_sigma=0.01, flow_sigma=0.05))
    c = _noisy_run(sensors("c", integers={"seed": 8}, sonar_sigma=0.01, flow_sigma=0.05))
    assert a.tobytes() == b.tobytes()
    assert np.all(a != c)


def test_noise_sigma_and_noise_scale_reach_the_readings(sensors):
    fmu = sensors("stats", integers={"seed": 3}, noise_scale=2.0, gyro_sigma_p=0.01, accel_sigma_z=0.2, **IDEAL,
                  acc_z=9.8)
    rows = []
    for k in range(4000):
        fmu.slave.doStep(k * STEP, STEP)
        rows.append(fmu.get("gyro_p", "accel_z"))
    rows = np.array(rows)
    assert rows[:, 0].std() == pytest.approx(0.02, rel=0.05) and abs(rows[:, 0].mean()) < 0.002
    assert rows[:, 1].std() == pytest.approx(0.4, rel=0.05) and rows[:, 1].mean() == pytest.approx(9.8, abs=0.04)


def test_flow_is_held_between_samples_at_flow_rate(sensors):
    fmu = sensors("hold", noise_scale=0.0, flow_rate=50.0, flow_rotation_gain=0.0)  # 20 ms = 4 steps
    shown = []
    for k in range(12):
        fmu.set(vx=float(k))
        fmu.slave.doStep(k * STEP, STEP)
        shown.append(fmu.get("flow_vx")[0])
    assert shown == [0.0] * 4 + [4.0] * 4 + [8.0] * 4


def test_state_restore_continues_the_noise_stream_and_the_hold(sensors):
    fmu = sensors("state", integers={"seed": 11}, flow_rate=60.0, flow_sigma=0.05)
    _noisy_run(fmu, 37)
    saved = fmu.slave.getFMUstate()
    first = _noisy_run(fmu, 50)
    fmu.slave.setFMUstate(saved)
    fmu.slave.freeFMUstate(saved)
    assert _noisy_run(fmu, 50).tobytes() == first.tobytes()


def test_default_noise_is_mathworks_sqrt_power_over_ts(built_fmus):
    from _fmi import model_description

    start_values = {v.name: v.start for v in model_description(built_fmus["MamboSensors"]).modelVariables}
    assert float(start_values["accel_sigma_z"]) == pytest.approx(math.sqrt(3.73e-4 / 0.005), rel=1e-15)
    assert float(start_values["gyro_sigma_p"]) == pytest.approx(math.sqrt(1.07e-8 / 0.005), rel=1e-15)
    assert start_values["seed"] == "41" and float(start_values["sonar_floor"]) == 0.44
