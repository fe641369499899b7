"""Through the command line only: `uavcosim run` executes the code inside each FMU (not the
working tree's), and a bad parameter of any component ends the run with that FMU's own text."""
from __future__ import annotations

import sys

import pytest
from _e2e import ROOT, uavcosim

FMU_TESTS = ROOT / "tests" / "fmus"


@pytest.fixture(scope="module")
def modified_pd(tmp_path_factory):
    """The modified PositionPD build of tests/fmus (fails at t >= 2 s), built as a user would."""
    from uavcosim_fmus.build import build_components

    sys.path.insert(0, str(FMU_TESTS))
    try:
        from _fmus_paths import MODIFIED_PD

        (result,) = build_components(MODIFIED_PD, tmp_path_factory.mktemp("modified_pd"))
    finally:
        sys.path.remove(str(FMU_TESTS))
    return result.path


def test_run_executes_the_code_inside_the_fmu(modified_pd, tmp_path):
    scenario = tmp_path / "modified.toml"
    scenario.write_text(f'extends = "{ROOT / "scenarios" / "paper" / "nas_nominal.toml"}"\n'
                        f'name = "nas_modified_pd"\n\n[components.position]\nfmu = "{modified_pd}"\n')
    proc = uavcosim("run", scenario, "--stop-time", "3", "--out", tmp_path / "out")
    assert proc.returncode != 0
    assert "the modified PositionPD build fails at t >= 2.0 s, as designed" in proc.stderr, proc.stderr[-2000:]
    assert "at t = 2 s" in proc.stderr


@pytest.mark.parametrize("setting, text", [  # the bounds each FMU declares (min/max): refused before instantiating
    ("position.m=0", "components.position.parameters.m: 'm' = 0 is below the minimum 5e-324 the FMU declares (PositionPD.fmu)"),
    ("attitude.Ix=0", "components.attitude.parameters.Ix: 'Ix' = 0 is below the minimum 5e-324 the FMU declares (AttitudeNAS.fmu)"),
    ("plant.m=0", "components.plant.parameters.m: 'm' = 0 is below the minimum 5e-324 the FMU declares (QuadrotorPlant.fmu)"),
    ("trajectory.z_move_duration=-1", "components.trajectory.parameters.z_move_duration: 'z_move_duration' = -1 is below "
                                      "the minimum 0.0 the FMU declares (ReferenceTrajectory.fmu)"),
])
def test_a_bad_parameter_of_any_component_is_refused_with_the_bound_its_fmu_declares(setting, text, tmp_path):
    """(The FMUs' own texts for the same values, at initialisation: tests/fmus/test_bad_input.py.)"""
    proc = uavcosim("run", ROOT / "scenarios" / "paper" / "nas_nominal.toml", "--set", setting,
                    "--stop-time", "0.1", "--out", tmp_path)
    assert proc.returncode == 2
    assert text in proc.stderr, proc.stderr[-2000:]


def test_an_unstable_controller_fails_the_run_naming_quantity_and_step(tmp_path):
    """The paper's alpha = 1000 at 5 ms is unstable (docs/model.md): NAS reports it itself."""
    proc = uavcosim("run", ROOT / "scenarios" / "paper" / "nas_nominal.toml", "--set", "attitude.alpha=1000",
                    "--stop-time", "0.2", "--out", tmp_path)  # it diverges at 0.075 s
    assert proc.returncode != 0
    assert "AttitudeNAS instance 'attitude'" in proc.stderr and "with step size h = 0.005 s" in proc.stderr
    assert "the NAS loop is unstable at this step size" in proc.stderr, proc.stderr[-2000:]
