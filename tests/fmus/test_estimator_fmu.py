"""StateEstimator and StatePassThrough FMUs through fmpy: feedthrough timing, declared
dependencies, the sensors -> estimator chain converging on a hover, FMU state."""
from __future__ import annotations

from _fmi import STEP, model_description, start, values

STATES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


def _deps(path) -> dict[str, set[str]]:
    md = model_description(path)
    return {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}


def test_estimator_outputs_are_the_plant_names_with_declared_dependencies(built_fmus):
    deps = _deps(built_fmus["StateEstimator"])
    assert set(STATES) <= set(deps)
    assert deps["p"] == {"gyro_p", "gyro_q", "gyro_r"}
    assert deps["phi"] == {"gyro_p", "gyro_q", "gyro_r", "accel_x", "accel_y", "accel_z"}
    assert "sonar_alt" in deps["z"] and "flow_vx" in deps["x"] and "flow_vx" not in deps["z"]
    assert not any("pressure" in d for d in deps.values())
    plant_units = {v.name: v.unit for v in model_description(built_fmus["QuadrotorPlant"]).modelVariables}
    for v in model_description(built_fmus["StateEstimator"]).modelVariables:
        if v.name in STATES:
            assert v.unit == plant_units[v.name] and v.causality == "output", v.name


def test_estimator_starts_at_its_initial_estimate_and_is_feedthrough(built_fmus, load_fmu):
    fmu = start(load_fmu, built_fmus["StateEstimator"], "est", x0=0.5, z0=1.0, psi0=0.25,
                gyro_bias_p=0.125, gyro_scale_p=2.0)
    assert values(fmu, "x", "z", "psi", "vx") == {"x": 0.5, "z": 1.0, "psi": 0.25, "vx": 0.0}
    fmu.set(gyro_p=5.0, accel_z=-3.0, sonar_alt=2.0)  # the sensors' initial outputs: no sample, not used
    fmu.slave.doStep(0.0, STEP)
    assert values(fmu, "x", "z", "psi", "vz", "p") == {"x": 0.5, "z": 1.0, "psi": 0.25, "vz": 0.0, "p": 0.0}
    assert fmu.get("att_update", "alt_update", "flow_update") == [0.0, 0.0, 0.0]
    for k, reading in enumerate((0.375, 1.125, -0.875), start=1):
        fmu.set(gyro_p=reading)
        fmu.slave.doStep(k * STEP, STEP)
        assert fmu.get("p")[0] == (reading - 0.125) / 2.0  # the reading set at t_k, after doStep(t_k)


def _chain(built_fmus, load_fmu, seconds, sensor_values=None, sensor_ints=None, z0=0.9):
    """Level hover at 1 m: constant true inputs into MamboSensors (defaults: MathWorks' noise and
    biases), its outputs into StateEstimator (defaults: the matching calibration)."""
    sensors = start(load_fmu, built_fmus["MamboSensors"], "sensors", integers=sensor_ints,
                    z=1.0, acc_z=9.8, **(sensor_values or {}))
    est = start(load_fmu, built_fmus["StateEstimator"], "est", z0=z0)
    names = ("gyro_p", "gyro_q", "gyro_r", "accel_x", "accel_y", "accel_z", "sonar_alt", "pressure", "flow_vx", "flow_vy")
    rows = []
    for k in range(int(round(seconds / STEP))):
        t = k * STEP
        est.set(**dict(zip(names, sensors.get(*names))))
        est.slave.doStep(t, STEP)
        sensors.slave.doStep(t, STEP)
        rows.append(est.get(*STATES, "alt_update", "flow_update"))
    return rows


def test_sensors_into_estimator_converge_on_a_hover(built_fmus, load_fmu):
    """The bounds of tests/core/test_estimator.py (HOVER_BOUNDS) hold through the FMUs."""
    rows = _chain(built_fmus, load_fmu, 6.0)
    bounds = dict(x=0.06, y=0.06, z=0.015, vx=0.1, vy=0.1, vz=0.06, phi=2e-3, theta=2e-3, psi=2e-3, p=0.01, q=0.01,
                  r=0.01)
    truth = dict.fromkeys(STATES, 0.0) | {"z": 1.0}
    for row in rows[600:]:
        for name, value in zip(STATES, row):
            assert abs(value - truth[name]) <= bounds[name], (name, value)
    assert rows[0][-2:] == [0.0, 0.0]  # the first step uses no readings
    assert all(r[-2] == 1.0 and r[-1] == 1.0 for r in rows[1:])  # then sonar and flow every step


def test_noiseless_biased_sensors_into_the_calibrated_estimator_give_the_truth(built_fmus, load_fmu):
    rows = _chain(built_fmus, load_fmu, 1.0, {"noise_scale": 0.0}, z0=1.0)
    for row in rows:
        assert max(abs(v) for n, v in zip(STATES, row) if n != "z") < 1e-12
        assert abs(row[2] - 1.0) < 1e-12


def test_state_pass_through_is_feedthrough_of_every_state(built_fmus, load_fmu):
    deps = _deps(built_fmus["StatePassThrough"])
    assert deps == {n: {f"{n}_true"} for n in STATES}
    fmu = start(load_fmu, built_fmus["StatePassThrough"], "true", z_true=1.0, q_true=-0.5)
    assert values(fmu, "z", "q", "x") == {"z": 1.0, "q": -0.5, "x": 0.0}
    for k in range(3):
        inputs = {f"{n}_true": 0.1 * (i + 1) * (k + 1) for i, n in enumerate(STATES)}
        fmu.set(**inputs)
        fmu.slave.doStep(k * STEP, STEP)
        assert fmu.get(*STATES) == [inputs[f"{n}_true"] for n in STATES]


def test_the_sensors_and_estimator_chain_restores_bit_for_bit(built_fmus, load_fmu):
    """Both FMU states saved mid-flight (noise stream, FIR history, covariances) and restored,
    also through the serialised bytes: the continuation is identical; another seed is not."""
    names = ("gyro_p", "gyro_q", "gyro_r", "accel_x", "accel_y", "accel_z", "sonar_alt", "pressure", "flow_vx", "flow_vy")

    def run(sensors, est, first, count):
        rows = []
        for k in range(first, first + count):
            sensors.set(z=1.0 + 0.001 * k, vx=0.01 * k, q=0.02, acc_z=9.8)
            est.set(**dict(zip(names, sensors.get(*names))))
            est.slave.doStep(k * STEP, STEP)
            sensors.slave.doStep(k * STEP, STEP)
            rows.append(est.get(*STATES))
        return rows

    sensors = start(load_fmu, built_fmus["MamboSensors"], "s", integers={"seed": 5}, z=1.0, acc_z=9.8)
    est = start(load_fmu, built_fmus["StateEstimator"], "e", z0=1.0)
    run(sensors, est, 0, 150)
    saved = [f.slave.serializeFMUstate(f.slave.getFMUstate()) for f in (sensors, est)]
    after = run(sensors, est, 150, 100)
    for fmu, data in zip((sensors, est), saved):
        state = fmu.slave.deSerializeFMUstate(data)
        fmu.slave.setFMUstate(state)
        fmu.slave.freeFMUstate(state)
    assert run(sensors, est, 150, 100) == after
    other = start(load_fmu, built_fmus["MamboSensors"], "s2", integers={"seed": 6}, z=1.0, acc_z=9.8)
    est2 = start(load_fmu, built_fmus["StateEstimator"], "e2", z0=1.0)
    assert run(other, est2, 0, 250)[150:] != after
