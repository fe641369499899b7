"""`uavcosim init DIR` (the shipped scenarios, out of the package), `--version` and `--help`."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest

from uavcosim import shipped
from uavcosim.cli import main

REPO = Path(__file__).resolve().parents[2]
NOT_SHIPPED = {"thirdparty"}  # its scenarios name C FMUs built from the checkout's thirdparty/ sources


def test_init_writes_every_shipped_scenario_and_the_main_job_validates_there(tmp_path, capsys):
    assert main(["init", str(tmp_path / "demo")]) == 0
    assert f"cd {tmp_path / 'demo'} && uavcosim run scenarios/paper/nas_nominal.toml" in capsys.readouterr().out
    written = sorted(str(p.relative_to(tmp_path / "demo" / "scenarios")) for p in (tmp_path / "demo" / "scenarios").rglob("*.toml"))
    expected = sorted(str(p.relative_to(REPO / "scenarios")) for p in (REPO / "scenarios").rglob("*.toml")
                      if p.parent.name not in NOT_SHIPPED)
    assert written == expected and len(written) > 50
    assert all((tmp_path / "demo" / "scenarios" / f).read_bytes() == (REPO / "scenarios" / f).read_bytes() for f in written)
    proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", "validate", "scenarios/paper/nas_nominal.toml"],
                          cwd=tmp_path / "demo", capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "0 error(s)" in proc.stdout


def test_init_never_overwrites_an_edited_scenario_unless_forced(tmp_path, capsys):
    assert main(["init", str(tmp_path)]) == 0
    assert main(["init", str(tmp_path)]) == 0
    assert "0 scenario file(s) written" in capsys.readouterr().out
    edited = tmp_path / "scenarios" / "paper" / "nas_nominal.toml"
    edited.write_text(edited.read_text() + "\n# mine\n")
    assert main(["init", str(tmp_path)]) == 2
    assert "1 file(s) differ from the shipped scenarios and would be overwritten: paper/nas_nominal.toml" in capsys.readouterr().err
    assert edited.read_text().endswith("# mine\n")
    assert main(["init", str(tmp_path), "--force"]) == 0
    assert edited.read_bytes() == (REPO / "scenarios" / "paper" / "nas_nominal.toml").read_bytes()


def test_init_refuses_a_file_where_the_scenarios_folder_goes(tmp_path, capsys):
    (tmp_path / "scenarios").write_text("")
    assert main(["init", str(tmp_path)]) == 2
    assert "scenarios is a file; expected a folder" in capsys.readouterr().err


def test_the_wheel_ships_the_folders_init_copies():
    """pyproject.toml's package data for uavcosim.scenarios names exactly shipped.SHIPPED, and
    every folder of scenarios/ is either shipped or left out on purpose (a new one is decided)."""
    doc = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert doc["tool"]["setuptools"]["package-dir"]["uavcosim.scenarios"] == "scenarios"
    globs = doc["tool"]["setuptools"]["package-data"]["uavcosim.scenarios"]
    assert sorted(globs) == sorted(f"{folder}/*.toml" for folder in shipped.SHIPPED)
    folders = {str(p.parent.relative_to(REPO / "scenarios")) for p in (REPO / "scenarios").rglob("*.toml")}
    assert folders == set(shipped.SHIPPED) | NOT_SHIPPED


def test_version_prints_the_installed_distributions_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"uavcosim {version('uavcosim')}"
    assert version("uavcosim") == tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def test_help_speaks_to_users_not_to_the_modules_readers(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "argparse" not in text and "``" not in text
    assert "uavcosim init demo && cd demo" in text and "uavcosim run scenarios/paper/nas_nominal.toml" in text
    assert "--version" in text and "init" in text


def test_a_missing_shipped_scenario_says_how_to_get_them(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "scenarios" / "flight" / "nas_nominal.toml")]) == 2
    err = "".join(capsys.readouterr())  # validate lists its findings on stdout
    assert f"scenario file does not exist (a shipped scenario: `uavcosim init {tmp_path}` writes them into {tmp_path / 'scenarios'}/)" in err
    assert shipped.missing_hint("scenarios/paper/report.toml") == " (a shipped scenario: `uavcosim init .` writes them into scenarios/)"
    assert shipped.missing_hint(tmp_path / "scenarios" / "paper" / "mine.toml") == ""  # not one of ours
