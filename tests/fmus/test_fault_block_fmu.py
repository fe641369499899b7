"""FaultBlock FMU: y = k(t) u + b(t) with the orchestrator's fault timing (t_k >= t_i, tol 1e-9 h)."""
from __future__ import annotations

import pytest
from fmpy.fmi1 import FMICallException

H = 0.005


def _block(load_fmu, built_fmus, n_events=0, **params):
    fmu = load_fmu(built_fmus["FaultBlock"], "fault", **params)
    if n_events:
        fmu.slave.setInteger([fmu.vr["n_events"]], [n_events])
    return fmu


def _run(fmu, inputs, h=H):
    """Feed u_k at t_k = k h; return y after each doStep (the value held over [t_k, t_k + h))."""
    out = []
    for k, u in enumerate(inputs):
        fmu.set(u=u)
        fmu.slave.doStep(k * h, h)
        out.append(fmu.get("y")[0])
    return out


def test_gain_scales_exactly(load_fmu, built_fmus):
    fmu = _block(load_fmu, built_fmus, k0=0.1)
    fmu.set(u=0.37)
    fmu.slave.exitInitializationMode()
    assert fmu.get("y") == [0.37]  # not applied at initialisation, like the orchestrator's faults
    us = [0.37, -1.5e-3, 2.0, 0.0, 1e-9]
    assert _run(fmu, us) == [0.1 * u for u in us]


def test_schedule_takes_effect_at_first_step_at_or_after_event(load_fmu, built_fmus):
    # event 1 exactly on the grid (t = 2 h), event 2 between grid points (2.5 h -> from t_3 on),
    # event 3 a hair (below 1e-9 h) after t_5 -> counts as t_5, event 4 back to no fault
    fmu = _block(load_fmu, built_fmus, n_events=4, t1=2 * H, k1=0.5, t2=2.5 * H, k2=0.25,
                 t3=5 * H + 1e-13, k3=0.1, t4=7 * H, k4=1.0)
    fmu.slave.exitInitializationMode()
    assert _run(fmu, [2.0] * 9) == [2.0, 2.0, 1.0, 0.5, 0.5, 0.2, 0.2, 2.0, 2.0]


def test_unused_events_are_ignored(load_fmu, built_fmus):
    fmu = _block(load_fmu, built_fmus, n_events=1, t1=H, k1=0.5, t2=2 * H, k2=0.0)
    fmu.slave.exitInitializationMode()
    assert _run(fmu, [4.0] * 4) == [4.0, 2.0, 2.0, 2.0]


def test_bias_window(load_fmu, built_fmus):
    fmu = _block(load_fmu, built_fmus, n_events=2, t1=H, b1=0.25, t2=3 * H, b2=0.0)
    fmu.slave.exitInitializationMode()
    assert _run(fmu, [1.0, 1.0, -1.0, 1.0]) == [1.0, 1.25, -0.75, 1.0]


def test_gain_and_bias_together(load_fmu, built_fmus):
    fmu = _block(load_fmu, built_fmus, k0=0.5, b0=-0.125)
    fmu.slave.exitInitializationMode()
    assert _run(fmu, [1.0, 3.0]) == [0.375, 1.375]


def test_decreasing_event_times_fail_initialisation_with_a_message(load_fmu, built_fmus):
    fmu = _block(load_fmu, built_fmus, n_events=2, t1=2.0, t2=1.0)
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "event times must increase" in fmu.text()


def test_interface(built_fmus):
    from fmpy import read_model_description

    md = read_model_description(str(built_fmus["FaultBlock"]))
    v = {x.name: x for x in md.modelVariables}
    assert v["u"].causality == "input" and v["y"].causality == "output"
    assert v["u"].unit == v["y"].unit == "N.m"
    assert [d.name for d in md.outputs[0].dependencies] == ["u"]
    assert v["n_events"].type == "Integer"
