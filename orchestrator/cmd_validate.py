"""``uavcosim validate SCENARIO``: check a scenario against its FMUs without instantiating anything.

Prints every problem (errors and warnings) at once, then the derived stepping order and the
connections that carry a step of delay. Exit 1 if there is any error.
"""
from __future__ import annotations

import argparse

from .errors import InputError
from .scenario import COUPLINGS, apply_overrides, errors_of, parse_scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="+", help="scenario file(s) (.toml) or SSP package(s) (.ssp)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components are found (default: $UAVCOSIM_FMU_DIR or build/fmus)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE", help="check with this override (repeatable)")
    p.add_argument("--step", type=float, metavar="H", help="check with this macro step")
    p.add_argument("--stop-time", type=float, metavar="T", help="check with this stop time")
    p.add_argument("--coupling", choices=COUPLINGS, help="check with this coupling")
    p.add_argument("--no-build", action="store_true", help="do not build missing components of ours")


def validate(path, fmu_dir=None, *, sets=None, step=None, stop_time=None, coupling=None, build=True):
    """Return (problems, system or None). InputError only for files that cannot be read at all."""
    from .system import check_system

    if str(path).endswith(".ssp"):  # an SSP package (uavcosim.ssp)
        from .ssp import parse_ssp

        sc, problems = parse_ssp(path)
    else:
        sc, problems = parse_scenario(path)
    if sc is None:
        return problems, None
    apply_overrides(sc, step=step, stop_time=stop_time, coupling=coupling, sets=sets)
    if build:
        from .cmd_run import ensure_components

        try:
            ensure_components(sc, fmu_dir)
        except InputError:
            pass  # reported below, per component, by check_system
    system, more = check_system(sc, fmu_dir)
    return problems + more, system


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
            rc = max(rc, 1)
    return rc


def _validate_one(args, path) -> int:
    problems, system = validate(path, args.fmu_dir, sets=args.set, step=args.step, stop_time=args.stop_time,
                                coupling=args.coupling, build=not args.no_build)
    errs = errors_of(problems)
    for p in problems:
        print(str(p))
    if system is not None:
        from .master import Master

        try:
            m = Master(system)
        except Exception as exc:  # planning problems (e.g. unsupported connection types)
            print(f"error: {exc}")
            return 1
        for w in m.warnings:
            print(f"warning: {w}")
        sc = system.scenario
        print(f"order      {', '.join(m.order)} ({sc.coupling})")
        print(f"init order {', '.join(m.init_order)}")
        for name, cm in system.components.items():
            rate = f", step {cm.step:g} s (every {cm.ratio} macro steps)" if cm.ratio > 1 else ""
            print(f"  {name}: {cm.path.name}, {'feedthrough' if cm.feedthrough else 'non-feedthrough'} ({cm.feedthrough_source}){rate}")
        if m.delayed:
            print("delayed    " + "; ".join(e.label for e in m.delayed) + " (one macro step each)")
    n_warn = len(problems) - len(errs)
    print(f"{path}: {len(errs)} error(s), {n_warn} warning(s)")
    return 1 if errs else 0
