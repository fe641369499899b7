"""The scenarios uavcosim ships: where they are, which folders, and a hint for a user who names one
that is not there (an installed package has no scenarios/ beside it until ``uavcosim init``).

They travel inside the package (``uavcosim/scenarios/``, mapped from the repository's top-level
``scenarios/`` by pyproject.toml); :mod:`uavcosim.cmd_init` copies them out.
"""
from __future__ import annotations

from pathlib import Path

from .errors import InputError

# The folders of scenarios/ that ship (pyproject.toml's package data names the same ones;
# tests/orchestrator/test_init.py checks it). scenarios/thirdparty/ does not: its files name C
# FMUs built from the checkout's thirdparty/ sources, which an installed package does not have.
SHIPPED = ("paper", "flight", "flight/options", "examples", "external", "campaigns")  # flight/options: fragments the flight files extend
MAIN_JOB = "scenarios/paper/nas_nominal.toml"


def shipped_scenarios() -> Path:
    """The folder of the shipped scenarios: ``uavcosim/scenarios`` in an installed package, the
    checkout's own ``scenarios/`` in an editable install (its finder maps only top-level packages)."""
    package = Path(__file__).resolve().parent
    for folder in (package / "scenarios", package.parent / "scenarios"):
        if (folder / "paper").is_dir():
            return folder
    raise InputError(f"the shipped scenarios are missing: neither {package / 'scenarios'} nor {package.parent / 'scenarios'} "
                     "holds paper/ (a broken installation: reinstall uavcosim)")


def shipped_files() -> dict[str, Path]:
    """Relative path (``paper/nas_nominal.toml``) -> the shipped file, of every shipped scenario."""
    root = shipped_scenarios()
    return {f"{folder}/{f.name}": f for folder in SHIPPED for f in sorted((root / folder).glob("*.toml"))}


def missing_hint(path: Path | str) -> str:
    """For a file that does not exist: if it is one of the shipped ones (``.../scenarios/paper/x.toml``),
    how to get them; else nothing."""
    parts = Path(path).parts
    if len(parts) >= 3 and parts[-3] == "scenarios" and f"{parts[-2]}/{parts[-1]}" in shipped_files():
        return f" (a shipped scenario: `uavcosim init {Path(*parts[:-3]) if len(parts) > 3 else '.'}` writes them into {Path(*parts[:-2])}/)"
    return ""
