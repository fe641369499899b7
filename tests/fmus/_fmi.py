"""Small helpers for the component-FMU tests: drive a built FMU through fmpy as an importer would.

Most tests use the ``load_fmu`` fixture of conftest.py (start time 0, freed at teardown) and then
:func:`start`. Where a test needs a start time other than 0, or must free and re-instantiate an
instance itself, :func:`instantiate` does what load_fmu does (logging on, every message recorded)
and :func:`free` releases the instance; the ``fmu_instances`` fixture frees whatever a test left
behind.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

# Import pythonfmu from the environment before any FMU is loaded: plain pythonfmu FMUs (the
# orchestrator's test fixtures) bundle "pythonfmu" under that name, and the session would keep the
# first one loaded (without build binaries; later in-process builds would lack them). Our FMUs
# carry it inside their own package.
import pythonfmu  # noqa: F401,E402


@dataclass
class LoadedFmu:
    """An fmpy FMU2Slave plus the messages its logger callback received (what load_fmu returns)."""

    slave: object
    vr: dict[str, int]
    messages: list[tuple[str, int, str, str]] = field(default_factory=list)  # instance, status, category, msg

    def set(self, **values):
        for name, value in values.items():
            self.slave.setReal([self.vr[name]], [float(value)])

    def get(self, *names):
        return self.slave.getReal([self.vr[n] for n in names])

    def text(self, min_status: int = 0) -> str:
        return "\n".join(m[3] for m in self.messages if m[1] >= min_status)

FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR, FMI_FATAL = 0, 1, 2, 3, 4
STEP = 0.005  # the components' default communication step (s)

# Per built FMU, inputs that move every output without diverging within 1000 steps of 5 ms
# (unlisted inputs stay at their start value 0); used by the C-host and state tests.
EXCITING_INPUTS = {
    "QuadrotorPlant": {"thrust": 0.62, "tau_p": 1e-6, "tau_q": -2e-6, "tau_r": 5e-7},
    "PositionPD": {"x_ref": 1.0, "z_ref": 0.5, "vy_ref": 0.1, "az_ref": 0.2, "x": 0.1, "vz": -0.05, "phi": 0.02},
    "AttitudeCAS": {"phi_ref": 0.05, "theta_ref": -0.03, "psi_ref": 0.1, "p": 0.01, "q": -0.02, "Omega": 1.0},
    "AttitudeNAS": {"phi_ref": 0.05, "theta_ref": -0.03, "psi_ref": 0.1, "p": 0.01, "q": -0.02, "Omega": 1.0},
    "FaultBlock": {"u": 0.3},
    # below saturation (cmd 45..440), so every output but `saturated` moves; motor_enable stays 1
    "MotorMixer": {"thrust": 0.62, "tau_p": 2e-3, "tau_q": -3e-3, "tau_r": 2e-4},
    # inside every bound even at 1.5 x (no flag: a flag would end the run); fence_margin moves
    "FlightSafety": {"x": 0.6, "y": -0.4, "vx": 0.3, "vy": 0.2, "vz": -0.1, "z_true": 0.5, "flow_vx": 0.4, "flow_vy": 0.1},
    "ReferenceTrajectory": {},
    "MamboSensors": {"z": 1.0, "vx": 0.3, "vy": -0.2, "phi": 0.05, "theta": -0.04, "psi": 0.3, "p": 0.1, "q": -0.2,
                     "r": 0.05, "acc_x": 0.1, "acc_y": -0.2, "acc_z": 9.8},
    "StateEstimator": {"gyro_p": 0.01, "gyro_q": -0.02, "gyro_r": 0.005, "accel_x": 0.2, "accel_y": 0.1, "accel_z": 9.4,
                       "sonar_alt": 1.0, "pressure": 101258.9, "flow_vx": 0.2, "flow_vy": -0.1},
    "StatePassThrough": {f"{n}_true": v for n, v in zip(("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"),
                                                        (0.1, -0.2, 1.0, 0.3, -0.1, 0.05, 0.02, -0.03, 0.4, 0.01, -0.02, 0.03))},
}


# ------------------------------------------------------------------ kinematics for expectations
# Written from the definitions (elementary rotations; the Euler-rate map as a matrix), not from
# uavcosim_fmus.core's closed forms.
def rot_x(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def rot_y(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rot_z(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def J1(phi, theta, psi):
    """Body to inertial rotation, ZYX Euler angles: Rz(psi) Ry(theta) Rx(phi)."""
    return rot_z(psi) @ rot_y(theta) @ rot_x(phi)


def J2(phi, theta):
    """ZYX Euler-rate map [phi' theta' psi']^T = J2 [p q r]^T (docs/model.md, corrected row 3)."""
    sf, cf, ct, tt = math.sin(phi), math.cos(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def set_integers(fmu: LoadedFmu, **values) -> None:
    for name, value in values.items():
        fmu.slave.setInteger([fmu.vr[name]], [int(value)])


def start(load_fmu, path, name="instance", *, integers=None, **start_values) -> LoadedFmu:
    """load_fmu + Integer start values + exitInitializationMode: an instance ready to step."""
    fmu = load_fmu(path, name, **start_values)
    set_integers(fmu, **(integers or {}))
    fmu.slave.exitInitializationMode()
    return fmu


def values(fmu: LoadedFmu, *names) -> dict[str, float]:
    return dict(zip(names, fmu.get(*names)))


def step(fmu: LoadedFmu, t: float, h: float, **inputs) -> None:
    """Set the inputs (values at t), then doStep(t, h)."""
    fmu.set(**inputs)
    fmu.slave.doStep(t, h)


def errors(fmu: LoadedFmu) -> list[tuple[str, int, str, str]]:
    """The messages logged at status error or worse."""
    return [m for m in fmu.messages if m[1] >= FMI_ERROR]


@lru_cache(maxsize=None)
def _description(path: str):
    import fmpy

    return fmpy.read_model_description(path), fmpy.extract(path)


def model_description(path):
    return _description(str(Path(path)))[0]


def instantiate(path, name="instance", *, start_time=0.0, integers=None, initialize=True,
                **start_values) -> LoadedFmu:
    """Instantiate (loggingOn=True), setupExperiment(start_time), enter initialisation, set the
    start values and (by default) exit initialisation. The caller frees it with :func:`free`."""
    import fmpy
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    md, unzipdir = _description(str(Path(path)))
    fmu = LoadedFmu(None, {v.name: v.valueReference for v in md.modelVariables})

    def logger(_env, instance, status, category, message):
        fmu.messages.append((instance.decode(), status, (category or b"").decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    fmu._callbacks = callbacks  # keep the ctypes callbacks alive as long as the instance
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave.setupExperiment(startTime=start_time)
    slave.enterInitializationMode()
    fmu.slave = slave
    fmu.set(**start_values)
    set_integers(fmu, **(integers or {}))
    if initialize:
        fmu.slave.exitInitializationMode()
    return fmu


def free(fmu: LoadedFmu) -> None:
    if fmu.slave is None:
        return
    try:
        fmu.slave.terminate()
    except Exception:  # noqa: BLE001 -- a failed instance may refuse; it must still be freed
        pass
    fmu.slave.freeInstance()
    fmu.slave = None


@pytest.fixture
def fmu_instances():
    """instantiate(...) that frees, at teardown, every instance the test did not free itself."""
    made: list[LoadedFmu] = []

    def make(path, name="instance", *, initialize=True, **kwargs) -> LoadedFmu:
        fmu = instantiate(path, name, initialize=False, **kwargs)
        made.append(fmu)  # before exitInitializationMode, which may fail
        if initialize:
            fmu.slave.exitInitializationMode()
        return fmu

    yield make
    for fmu in made:
        free(fmu)


def clean_env(**extra) -> dict:
    """This process's environment for an FMU host in a subprocess, without what would steer which
    Python or code it loads (PYTHONPATH, PYTHONHOME, LD_PRELOAD, UAVCOSIM_PYTHON_LIBRARY), plus ``extra``."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "LD_PRELOAD", "UAVCOSIM_PYTHON_LIBRARY")}
    env.update(extra)
    return env
