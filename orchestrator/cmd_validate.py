"""``uavcosim validate SCENARIO``: check a scenario against its FMUs without instantiating anything.

Prints every problem (errors and warnings) at once, then the derived stepping order and the
connections that carry a step of delay. Exit 2 if there is any error: the code `uavcosim run`
ends with for the same bad input (a missing file, an invalid key), so a script can use either.
"""
from __future__ import annotations

import argparse

from . import api
from .cmd_build import cli_builder
from .errors import InputError
from .model import COUPLINGS

EXIT_BAD_INPUT = 2  # as `run` (errors.InputError.exit_code)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="+", help="scenario file(s) (.toml) or SSP package(s) (.ssp)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components are found (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the per-user cache)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE", help="check with this override (repeatable)")
    p.add_argument("--step", type=float, metavar="H", help="check with this macro step")
    p.add_argument("--stop-time", type=float, metavar="T", help="check with this stop time")
    p.add_argument("--coupling", choices=COUPLINGS, help="check with this coupling")
    p.add_argument("--no-build", action="store_true", help="do not build missing components of ours")
    p.add_argument("--allow-large-output", action="store_true", help="a results.csv beyond the limit (1 GB) is no error")


def run(args) -> int:
    rc = 0
    for i, path in enumerate(args.scenario):
        if len(args.scenario) > 1:
            print(("\n" if i else "") + f"== {path}")
        try:
            rc = max(rc, _validate_one(args, path))
        except InputError as exc:  # unreadable file: report and go on with the others
            print(f"error: {exc}")
            print(f"{path}: 1 error(s), 0 warning(s)")
            rc = max(rc, EXIT_BAD_INPUT)
    return rc


def _validate_one(args, path) -> int:
    api.check_fmu_dir_option(args.fmu_dir)
    v = api.check_scenario(path, fmu_dir=args.fmu_dir, overrides=args.set, step=args.step, stop_time=args.stop_time,
                           coupling=args.coupling, builder=None if args.no_build else cli_builder,
                           allow_large_output=args.allow_large_output)
    for p in v.problems:
        print(str(p))
    if v.plan is not None:
        for w in v.plan.warnings:
            print(f"warning: {w}")
        _print_plan(v.system, v.plan)
    n_err = len(v.errors)
    print(f"{path}: {n_err} error(s), {len(v.problems) - n_err} warning(s)")
    return EXIT_BAD_INPUT if n_err else 0


def _print_plan(system, plan) -> None:
    print(f"order      {', '.join(plan.order)} ({system.scenario.coupling})")
    print(f"init order {', '.join(plan.init_order)}")
    for name, cm in system.components.items():
        rate = f", step {cm.step:g} s (every {cm.ratio} macro steps)" if cm.ratio > 1 else ""
        print(f"  {name}: {cm.path.name}, {'feedthrough' if cm.feedthrough else 'non-feedthrough'} ({cm.feedthrough_source}){rate}")
    if plan.delayed:
        print("delayed    " + "; ".join(e.label for e in plan.delayed) + " (one macro step each)")
