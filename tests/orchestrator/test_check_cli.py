"""``uavcosim check FMU --as ROLE`` (orchestrator/cmd_check.py) on the Simulink-style C FMU."""
from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest

from uavcosim import cmd_check

FULL_MAP = (
    [f"{a}_ref=ref.pos[{i}]" for i, a in enumerate("xyz", 1)]
    + [f"v{a}_ref=ref.vel[{i}]" for i, a in enumerate("xyz", 1)]
    + [f"a{a}_ref=ref.acc[{i}]" for i, a in enumerate("xyz", 1)]
    + ["psi_cmd=ref.psi"]
    + [f"{a}=meas.pos[{i}]" for i, a in enumerate("xyz", 1)]
    + [f"v{a}=meas.vel[{i}]" for i, a in enumerate("xyz", 1)]
    + [f"{a}=meas.att[{i}]" for i, a in enumerate(("phi", "theta", "psi"), 1)]
    + ["thrust=cmd.thrust"]
    + [f"{a}=cmd.att_ref[{i}]" for i, a in enumerate(("phi_ref", "theta_ref", "psi_ref"), 1)]
)


def check(capsys, *argv):
    rc = cmd_check.main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_full_map_passes_with_no_unit_warnings_only(c_fmu, capsys):
    rc, out, _ = check(capsys, c_fmu, "--as", "position_controller", "--map", *FULL_MAP)
    assert rc == 0
    assert out.rstrip().endswith("OK: 0 error(s), 23 warning(s)")
    lines = [ln for ln in out.splitlines() if ln.startswith("  ")]
    assert len(lines) == 23 and all(ln.startswith("  warning: [no-unit]") for ln in lines)
    assert 'units = { "ref.pos[1]" = "m",' in out


def test_repeated_map_options_and_units_give_a_clean_report(c_fmu, capsys):
    argv = [c_fmu, "--as", "position_controller"]
    for m in FULL_MAP:
        argv += ["--map", m]
    units = {"ref.pos": "m", "ref.vel": "m/s", "ref.acc": "m/s2", "meas.pos": "m", "meas.vel": "m/s",
             "meas.att": "rad", "cmd.att_ref": "rad"}
    argv += ["--unit"] + [f"{k}[{i}]={u}" for k, u in units.items() for i in (1, 2, 3)]
    argv += ["--unit", "ref.psi=rad", "cmd.thrust=N"]
    rc, out, _ = check(capsys, *argv)
    assert rc == 0 and out.rstrip().endswith("OK: 0 error(s), 0 warning(s)")


def test_without_map_fails_and_suggests(c_fmu, capsys):
    rc, out, _ = check(capsys, c_fmu, "--as", "position_controller")
    assert rc == 1
    assert "error: [missing] role output 'thrust' [N]" in out
    assert "--map thrust=cmd.thrust" in out
    assert 'variables = { ' in out and 'thrust = "cmd.thrust"' in out
    assert "FAIL: 23 error(s)" in out


def test_step_incompatible_with_macro_step(c_fmu, capsys):
    rc, out, _ = check(capsys, c_fmu, "--as", "position_controller", "--map", *FULL_MAP, "--step", "0.002")
    assert rc == 1
    assert "error: [step] fixed step 0.005 s" in out and "macro step 0.002 s" in out


def test_multi_rate_is_a_warning(c_fmu, capsys):
    rc, out, _ = check(capsys, c_fmu, "--as", "position_controller", "--map", *FULL_MAP, "--step", "0.001")
    assert rc == 0 and "warning: [step]" in out and "5 x macro step" in out


def test_wrong_role_for_the_fmu(c_fmu, capsys):
    rc, out, _ = check(capsys, c_fmu, "--as", "plant")
    assert rc == 1 and "role input 'tau_p'" in out


@pytest.mark.parametrize("argv,msg", [
    (["--as", "gimbal"], "unknown role 'gimbal'"),
    (["--as", "plant", "--map", "thrust"], "expected NAME=VALUE"),
    (["--as", "plant", "--step", "0"], "must be > 0"),
])
def test_bad_arguments_exit_2(c_fmu, capsys, argv, msg):
    rc, _, err = check(capsys, c_fmu, *argv)
    assert rc == 2 and msg in err


def test_missing_or_unreadable_fmu_exits_2(tmp_path, capsys):
    rc, _, err = check(capsys, tmp_path / "nope.fmu", "--as", "plant")
    assert rc == 2 and "FMU file does not exist" in err
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("modelDescription.xml", "<not-fmi/>")
    rc, _, err = check(capsys, bad, "--as", "plant")
    assert rc == 2 and "cannot read modelDescription.xml" in err


def test_through_the_uavcosim_dispatcher(c_fmu, capsys):
    from uavcosim import cli

    parser = cli.make_parser()
    args = parser.parse_args(["check", str(c_fmu), "--as", "position_controller", "--map", *FULL_MAP])
    assert args._module is cmd_check and args._module.run(args) == 0


def test_check_does_not_import_uavcosim_fmus(c_fmu):
    code = (
        "import sys\n"
        "from uavcosim import cmd_check, roles\n"
        f"rc = cmd_check.main([{str(c_fmu)!r}, '--as', 'position_controller'])\n"
        "assert rc == 1\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'uavcosim_fmus')\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_info_and_check_read_model_descriptions_with_one_policy(tfmus, tmp_path, capsys):
    """CopyNm declares units without UnitDefinitions (not FMI conforming, but usable): both
    commands read it, check says what departs from the standard. An unreadable XML: both refuse."""
    from uavcosim.cli import main

    nm = tfmus["CopyNm"]
    assert main(["info", str(nm)]) == 0
    capsys.readouterr()
    rc, out, err = check(capsys, nm, "--as", "plant")
    assert rc == 1 and "cannot read" not in err  # read; it just is not a plant
    assert 'warning: [standard] not FMI 2.0 conforming: The unit "N.m" of variable "u"' in out
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("modelDescription.xml", "<not-fmi/>")
    assert main(["info", str(bad)]) == 2
    assert "cannot read modelDescription.xml" in capsys.readouterr().err
    rc, _, err = check(capsys, bad, "--as", "plant")
    assert rc == 2 and "cannot read modelDescription.xml" in err
