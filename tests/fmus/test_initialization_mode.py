"""FMI 2.0 Initialization Mode: an output read there answers for the parameters and inputs set so far.

libcosim and Ecos propagate initial values that way (rounds of get, transfer, set before
fmi2ExitInitializationMode); an FMU that answered with its construction values started their
plant in free fall (docs/external-tools.md, "Initial values")."""
from __future__ import annotations

import pytest
from _fmi import EXCITING_INPUTS
from fmpy.fmi1 import FMICallException


def test_outputs_read_in_initialization_mode_follow_the_inputs_set(load_fmu, built_fmus):
    fmu = load_fmu(built_fmus["MotorMixer"], "mixer")
    outputs = ("thrust_out", "tau_p_out", "f1", "f2")
    idle = fmu.get(*outputs)  # for the start values (no thrust asked for: the motors' idle)
    fmu.set(**EXCITING_INPUTS["MotorMixer"])
    first = fmu.get(*outputs)
    assert abs(first[0] - 0.62) < 1e-9 and first[1] != 0.0 and first != idle  # below saturation: as asked
    fmu.set(thrust=0.5)  # an engine's next round: the answer moves with the input
    second = fmu.get(*outputs)
    assert abs(second[0] - 0.5) < 1e-9
    fmu.slave.exitInitializationMode()
    assert fmu.get(*outputs) == second  # what initialisation ends with is what was read in it


def test_a_bad_parameter_read_in_initialization_mode_is_reported_when_it_ends(load_fmu, built_fmus):
    fmu = load_fmu(built_fmus["QuadrotorPlant"], "plant")
    fmu.set(m=-1.0)  # refused by its check at initialisation
    fmu.get("x", "z")  # reading in Initialization Mode neither fails nor hides the problem
    with pytest.raises(FMICallException):
        fmu.slave.exitInitializationMode()
    assert "m" in fmu.text(min_status=3)
