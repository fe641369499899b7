"""Many instances of the component FMUs in one process (what a co-simulation master does).

Two full sets of the five components (10 instances) are stepped interleaved with different
parameters and inputs; each instance's outputs must be bit-identical to those of a lone instance
given the same parameters and inputs (same code, same arithmetic: no tolerance needed). Then:
free and re-instantiate, and freeing one instance does not disturb another.
"""
from __future__ import annotations

import math

import pytest

from _fmi import STEP, free, fmu_instances, instantiate, model_description  # noqa: F401 (fixture)

N_STEPS = 40
COMPONENTS = ("ReferenceTrajectory", "PositionPD", "AttitudeCAS", "AttitudeNAS", "QuadrotorPlant")

# Per set: parameters of each component (set 1 leaves most at their defaults).
SET_PARAMS = [
    {
        "ReferenceTrajectory": dict(z_move_start=0.0, z_move_size=1.0, z_move_duration=0.1),
        "PositionPD": dict(Kp_z=2.0),
        "AttitudeCAS": dict(delta_hat0=0.1, gamma3=30.0),
        "AttitudeNAS": dict(k_r_hat0=0.01, lambda3=10.0),
        "QuadrotorPlant": dict(delta=0.2, z0=1.0),
    },
    {
        "ReferenceTrajectory": dict(x_move_start=0.05, x_move_size=-0.5, x_move_duration=0.1, psi_move_size=0.3,
                                    psi_move_duration=0.2),
        "PositionPD": dict(m=0.08, Kd_x=1.5),
        "AttitudeCAS": dict(Ix=8e-5, alpha=200.0, I_R_hat0=0.01),
        "AttitudeNAS": dict(Iz=1.2e-4, alpha=250.0, delta_hat0=-0.05),
        "QuadrotorPlant": dict(m=0.07, k_r=0.03, phi0=0.05, dt_internal=1e-3),
    },
]


def inputs(component: str, s: int, k: int) -> dict:
    """Deterministic, set- and step-dependent open-loop inputs (set index s, step k)."""
    t = k * STEP
    w = 1.0 + 0.5 * s  # a different frequency per set
    if component == "ReferenceTrajectory":
        return {}
    if component == "PositionPD":
        return dict(x_ref=0.1 * s, z_ref=1.0, vz_ref=0.1 * math.cos(w * t), x=0.05 * math.sin(w * t),
                    z=0.9 + 0.01 * k, vz=0.2 * math.sin(w * t), phi=0.02 * s, theta=-0.01 * math.sin(w * t),
                    psi=0.1 * s, psi_cmd=0.05 * s)
    if component in ("AttitudeCAS", "AttitudeNAS"):
        return dict(phi_ref=0.05 * math.sin(w * t), theta_ref=-0.03 * s, psi_ref=0.02, phi=0.01 * math.cos(w * t),
                    theta=0.02 * s, psi=-0.01, p=0.2 * math.sin(3 * w * t), q=-0.1 * s + 0.05 * math.cos(w * t),
                    r=0.03, Omega=0.01 * (1 + s))
    return dict(thrust=0.063 * 9.8 * (1 + 0.1 * math.sin(w * t)), tau_p=1e-4 * math.sin(5 * w * t),
                tau_q=-5e-5 * (1 + s), tau_r=2e-5 * math.cos(w * t))


def outputs_of(path) -> tuple:
    return tuple(v.name for v in model_description(path).modelVariables if v.causality == "output")


def run_alone(built_fmus, component, s, name) -> list:
    """A lone instance (nothing else instantiated meanwhile) over the same input sequence."""
    path = built_fmus[component]
    outs = outputs_of(path)
    fmu = instantiate(path, name, **SET_PARAMS[s][component], **inputs(component, s, 0))
    try:
        trace = [fmu.get(*outs)]
        for k in range(N_STEPS):
            fmu.set(**inputs(component, s, k))
            fmu.slave.doStep(k * STEP, STEP)
            trace.append(fmu.get(*outs))
        return trace
    finally:
        free(fmu)


def test_two_full_sets_interleaved_equal_lone_instances(built_fmus, fmu_instances):
    group = {(s, c): fmu_instances(built_fmus[c], f"set{s}_{c}", **SET_PARAMS[s][c], **inputs(c, s, 0))
             for s in (0, 1) for c in COMPONENTS}
    assert len(group) == 10
    outs = {c: outputs_of(built_fmus[c]) for c in COMPONENTS}
    traces = {key: [fmu.get(*outs[key[1]])] for key, fmu in group.items()}
    order = list(group)
    for k in range(N_STEPS):
        # Interleave: set all inputs first (in one order), then step (in another order), then
        # read (in a third), so any state shared between instances would be overwritten in between.
        for key in order:
            group[key].set(**inputs(key[1], key[0], k))
        for key in reversed(order) if k % 2 else order[1::2] + order[0::2]:
            group[key].slave.doStep(k * STEP, STEP)
        for key in order[::-1]:
            traces[key].append(group[key].get(*outs[key[1]]))
    for key in order:
        free(group[key])  # the lone runs below are then really alone

    for (s, c), trace in traces.items():
        assert trace == run_alone(built_fmus, c, s, f"lone{s}_{c}"), (s, c)
    # Not vacuous: the two sets produce different outputs for every component.
    for c in COMPONENTS:
        assert traces[(0, c)][-1] != traces[(1, c)][-1], c


@pytest.mark.parametrize("component", COMPONENTS)
def test_free_and_reinstantiate_gives_a_fresh_instance(built_fmus, component):
    """Instantiate, step, free; a new instance (same name) starts from the start values again and
    reproduces the first run exactly. Repeated three times in one process."""
    first = run_alone(built_fmus, component, 1, "again")
    for _ in range(2):
        assert run_alone(built_fmus, component, 1, "again") == first


def test_freeing_one_instance_leaves_the_other_running(built_fmus, fmu_instances):
    path = built_fmus["QuadrotorPlant"]
    outs = outputs_of(path)
    expected = run_alone(built_fmus, "QuadrotorPlant", 0, "reference")
    keep = fmu_instances(path, "keep", **SET_PARAMS[0]["QuadrotorPlant"], **inputs("QuadrotorPlant", 0, 0))
    trace = [keep.get(*outs)]
    for k in range(N_STEPS):
        other = instantiate(path, f"short_lived_{k}", thrust=1.0, tau_p=1e-3)
        other.slave.doStep(0.0, STEP)
        if k % 2:
            free(other)  # freed between steps of 'keep' ...
        keep.set(**inputs("QuadrotorPlant", 0, k))
        keep.slave.doStep(k * STEP, STEP)
        if not k % 2:
            free(other)  # ... or after
        trace.append(keep.get(*outs))
    assert trace == expected
