"""fmi2Get/SetFMUstate and fmi2(De)SerializeFMUstate: a restored run is bit-identical to the
uninterrupted one, for every FMU (each declares both capabilities), also in a fresh instance."""
from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException

from _fmi import EXCITING_INPUTS, FMI_ERROR, free, instantiate, model_description

H = 0.005
BEFORE, AFTER = 200, 300  # steps before the snapshot, steps compared after it


def _inputs(ident: str, i: int) -> dict:
    """Time-varying inputs, so that a wrong restore cannot hide behind a steady state."""
    return {n: v * (1.0 + 0.5 * math.sin(0.01 * i)) for n, v in EXCITING_INPUTS[ident].items()}


def _run(inst, ident: str, first: int, count: int, outputs: list[str]) -> list[list[float]]:
    rows = []
    for i in range(first, first + count):
        inst.set(**_inputs(ident, i))
        inst.slave.doStep(i * H, H)
        rows.append(inst.get(*outputs))
    return rows


@pytest.mark.parametrize("ident", sorted(EXCITING_INPUTS))
def test_state_round_trips_are_bit_identical(built_fmus, ident):
    fmu = built_fmus[ident]
    md = model_description(fmu)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    a = instantiate(fmu, "a", **_inputs(ident, 0))
    b = instantiate(fmu, "b")
    try:
        _run(a, ident, 0, BEFORE, outputs)
        state = a.slave.getFMUstate()
        saved = a.slave.serializeFMUstate(state)
        uninterrupted = _run(a, ident, BEFORE, AFTER, outputs)
        assert uninterrupted[0] != uninterrupted[-1]  # the outputs move

        a.slave.setFMUstate(state)
        assert _run(a, ident, BEFORE, AFTER, outputs) == uninterrupted
        a.slave.freeFMUstate(state)

        # a fresh instance, restored from the bytes alone (e.g. read back from a checkpoint file)
        restored = b.slave.deSerializeFMUstate(saved)
        b.slave.setFMUstate(restored)
        b.slave.freeFMUstate(restored)
        assert _run(b, ident, BEFORE, AFTER, outputs) == uninterrupted
    finally:
        free(a)
        free(b)


def test_state_restores_a_tunable_gain_and_a_failure(built_fmus):
    """Tunable parameters are state too; and a state saved before a failure clears it."""
    fmu = built_fmus["AttitudeNAS"]
    inst = instantiate(fmu, "nas", **EXCITING_INPUTS["AttitudeNAS"])
    try:
        _run(inst, "AttitudeNAS", 0, 10, ["tau_p"])
        state = inst.slave.getFMUstate()
        inst.set(alpha=123.0, divergence_limit=1e-12)  # the next step must fail
        with pytest.raises(FMICallException):
            _run(inst, "AttitudeNAS", 10, 1, ["tau_p"])
        inst.slave.setFMUstate(state)
        assert inst.get("alpha", "divergence_limit") == [300.0, 1e6]
        _run(inst, "AttitudeNAS", 10, 5, ["tau_p"])  # steps again
    finally:
        free(inst)


def test_a_corrupt_serialised_state_is_refused_with_a_message(built_fmus):
    inst = instantiate(built_fmus["QuadrotorPlant"], "plant")
    try:
        bad = inst.slave.deSerializeFMUstate(b"{not json")
        with pytest.raises(FMICallException):
            inst.slave.setFMUstate(bad)
        assert "cannot restore the FMU state: the serialised state is not valid" in inst.text(FMI_ERROR)
    finally:
        free(inst)


def test_a_state_of_another_build_is_refused(built_fmus, modified_pd_fmu):
    """Same class name and variables, different code: restoring could not be bit-identical."""
    a = instantiate(built_fmus["PositionPD"], "original")
    b = instantiate(modified_pd_fmu, "modified")
    try:
        saved = a.slave.getFMUstate()
        state = b.slave.deSerializeFMUstate(a.slave.serializeFMUstate(saved))
        a.slave.freeFMUstate(saved)
        with pytest.raises(FMICallException):
            b.slave.setFMUstate(state)
        b.slave.freeFMUstate(state)
        text = b.text(FMI_ERROR)
        assert "cannot restore the FMU state: it was saved by 'PositionPD' of build 'uavcosim_PositionPD_" in text
    finally:
        free(a)
        free(b)
