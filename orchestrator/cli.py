"""The ``uavcosim`` command: a thin argparse front over the library.

Each subcommand's work lives in its own module; this file only parses arguments, dispatches, and
turns :class:`~uavcosim.errors.UavcosimError` into a message and an exit code (no traceback).
"""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module with `add_arguments(parser)` and `run(args) -> int`, one-line help)
SUBCOMMANDS = {
    "init": ("uavcosim.cmd_init", "write the shipped scenarios (paper, flight test, examples, campaigns) into DIR/scenarios"),
    "build": ("uavcosim.cmd_build", "build our component FMUs where run and validate find them (a no-op when up to date)"),
    "run": ("uavcosim.cmd_run", "run a scenario (.toml) and write results, metrics and plots"),
    "validate": ("uavcosim.cmd_validate", "check a scenario without instantiating any FMU"),
    "info": ("uavcosim.cmd_info", "print an FMU's interface"),
    "report": ("uavcosim.cmd_report", "rerun the paper's experiments and write a Markdown report with figures"),
    "check": ("uavcosim.cmd_check", "check an FMU against a role's interface contract before running it"),
    "export-ssp": ("uavcosim.cmd_export_ssp", "write a scenario's system as an SSP 1.0 package (faults as FaultBlock FMUs)"),
    "campaign": ("uavcosim.cmd_campaign", "run many points of one or more scenarios in parallel on Dask, into one table"),
}


# What `uavcosim --help` says to a user (the module docstring above is for this file's readers).
DESCRIPTION = """\
Co-simulate a quadrotor UAV with adaptive parameter estimation (CAS/NAS): FMI 2.0 co-simulation
components, a master that runs them or any third-party FMI 2.0/3.0 CS FMU in their place, fault
injection, campaigns on Dask, and the paper's reproduction report."""

EPILOG = """\
start here:
  uavcosim init demo && cd demo                      # the shipped scenarios, into demo/scenarios/
  uavcosim run scenarios/paper/nas_nominal.toml      # the main job: results/, plots, a metrics table

The component FMUs are built on first use (a minute) into the per-user cache, or a checkout's
build/fmus (--fmu-dir / UAVCOSIM_FMU_DIR choose another folder). `uavcosim COMMAND --help` gives
a command's options; the README and docs/ (install.md, scenario-format.md) say the rest."""


def package_version() -> str:
    """The installed distribution's version (pyproject.toml's ``version``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("uavcosim")
    except PackageNotFoundError:  # pragma: no cover - imported from a tree that was never installed
        return "unknown (not installed)"


def make_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; with ``only`` (a subcommand's name), only that subcommand's module
    is imported and given its arguments (the others are listed, by name and help): a command does
    not pay for the imports of the others (the report's, the campaign's), issue 23."""
    parser = argparse.ArgumentParser(prog="uavcosim", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"uavcosim {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only in SUBCOMMANDS and name != only:
            continue
        module = importlib.import_module(module_name)
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .errors import UavcosimError
    from .interrupts import handled

    given = sys.argv[1:] if argv is None else argv
    command = next((a for a in given if not a.startswith("-")), "")  # for a message before parsing ends
    with handled():  # SIGINT/SIGTERM/SIGHUP: a message and 128 + N, never a traceback (interrupts.py)
        try:
            args = make_parser(only=command).parse_args(argv)
            args.argv = list(given)  # the exact command line, for what a command records (metrics.json)
            command = args.command
            return int(args._module.run(args) or 0)
        except UavcosimError as exc:
            print(f"uavcosim {command}: error: {exc}".replace("uavcosim : ", "uavcosim: "), file=sys.stderr)
            return exc.exit_code
        except KeyboardInterrupt:
            print(f"uavcosim {command}: interrupted".replace("uavcosim : ", "uavcosim: "), file=sys.stderr)
            return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
