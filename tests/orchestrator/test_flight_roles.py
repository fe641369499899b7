"""The flight test's roles (orchestrator/roles/motor_mixer.toml, state_estimator.toml) through
`uavcosim check --as`: our MotorMixer passes as motor_mixer, a state estimator passes as
state_estimator, and FMUs that do not fit fail naming what is missing."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from uavcosim import cmd_check
from uavcosim.roles import load_role

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def flight_fmus(tmp_path_factory) -> dict[str, Path]:
    """Our FMUs (build/fmus, cached) and the test estimator (uavcosim_test_estimator.py)."""
    from uavcosim_fmus.build import build_all, build_components

    fmus = build_all(Path(os.environ.get("UAVCOSIM_TEST_FMU_DIR", REPO / "build" / "fmus")))
    (toy,) = build_components({"ToyEstimator": "uavcosim_test_estimator:ToyEstimator"},
                              tmp_path_factory.mktemp("estimator"))
    return {**fmus, "ToyEstimator": toy.path}


def check(capsys, *argv):
    rc = cmd_check.main([str(a) for a in argv])
    return rc, capsys.readouterr().out


def test_the_roles_as_declared():
    mixer = load_role("motor_mixer")
    assert [(v.name, v.unit, v.optional) for v in mixer.inputs] == [
        ("thrust", "N", False), ("tau_p", "N.m", False), ("tau_q", "N.m", False), ("tau_r", "N.m", False),
        ("motor_enable", "1", True)]
    assert [v.name for v in mixer.outputs if not v.optional] == ["thrust_out", "tau_p_out", "tau_q_out", "tau_r_out"]
    assert {v.name for v in mixer.outputs if v.optional} == {"Omega", "saturated", *(f"cmd{i}" for i in range(1, 5)),
                                                              *(f"f{i}" for i in range(1, 5)),
                                                              "sat_thrust", "sat_tau_p", "sat_tau_q", "sat_tau_r"}
    est = load_role("state_estimator")
    assert all(v.optional for v in est.inputs)
    assert [(v.name, v.unit) for v in est.outputs] == [(v.name, v.unit) for v in load_role("plant").outputs][:12]
    assert not any(v.optional for v in est.outputs)


def test_motor_mixer_passes_as_motor_mixer_with_no_problem(flight_fmus, capsys):
    rc, out = check(capsys, flight_fmus["MotorMixer"], "--as", "motor_mixer")
    assert rc == 0 and out.rstrip().endswith("OK: 0 error(s), 0 warning(s)"), out


def test_the_plant_is_no_motor_mixer(flight_fmus, capsys):
    rc, out = check(capsys, flight_fmus["QuadrotorPlant"], "--as", "motor_mixer")
    assert rc == 1 and "FAIL: 4 error(s)" in out
    for name in ("thrust_out", "tau_p_out", "tau_q_out", "tau_r_out"):
        assert f"error: [missing] role output '{name}'" in out


def test_an_estimator_passes_as_state_estimator(flight_fmus, capsys):
    rc, out = check(capsys, flight_fmus["ToyEstimator"], "--as", "state_estimator")
    assert rc == 0 and out.rstrip().endswith("OK: 0 error(s), 0 warning(s)"), out


def test_the_mixer_is_no_state_estimator(flight_fmus, capsys):
    rc, out = check(capsys, flight_fmus["MotorMixer"], "--as", "state_estimator")
    assert rc == 1 and "FAIL: 12 error(s)" in out
    assert "error: [missing] role output 'phi' [rad]" in out


def test_the_command_of_docs_roles_md_as_a_user_types_it(flight_fmus):
    """docs/roles.md: `uavcosim check build/fmus/MotorMixer.fmu --as motor_mixer`, from the repository."""
    import subprocess
    import sys

    from uavcosim_fmus.build import build_all

    build_all(REPO / "build" / "fmus")  # the path the command names (cached; flight_fmus may use another)
    proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", "check", "build/fmus/MotorMixer.fmu", "--as", "motor_mixer"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "OK: 0 error(s), 0 warning(s)" in proc.stdout, proc.stdout + proc.stderr
