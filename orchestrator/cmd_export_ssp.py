"""``uavcosim export-ssp SCENARIO OUT.ssp``: write a scenario's system as an SSP 1.0 package.

The package runs in other SSP tools (libcosim, Ecos, OMSimulator; see docs/external-tools.md) and
back in ``uavcosim run OUT.ssp``. Faults become FaultBlock FMU instances on their connections; see
:mod:`uavcosim.ssp` for what is and is not carried over. What an engine will still do differently
(a feature it lacks) is printed as a warning on stderr, naming the consequence.
"""
from __future__ import annotations

import argparse
import sys

from . import api
from .cmd_build import cli_builder


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("out", help="the SSP package to write (.ssp)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components (and FaultBlock) are found (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the per-user cache)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE", help="override a parameter/start value (repeatable)")
    p.add_argument("--step", type=float, metavar="H", help="macro step in s (overrides simulation.step)")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time in s (overrides simulation.stop_time)")
    p.add_argument("--no-build", action="store_true", help="do not build missing components of ours")


def run(args) -> int:
    rep = api.export_ssp(args.scenario, args.out, fmu_dir=args.fmu_dir, overrides=args.set, step=args.step,
                         stop_time=args.stop_time, builder=None if args.no_build else cli_builder)
    blocks = "".join(f"\n  {inst}: fault '{f}'" for inst, f in rep.fault_blocks.items())
    print(f"wrote {rep.path}: {len(rep.components)} components, {rep.connections} connections"
          + (f", {len(rep.fault_blocks)} fault block(s):{blocks}" if rep.fault_blocks else ""))
    for note in rep.notes:  # what an engine lacks, with what its user will see
        print(f"warning: {note}", file=sys.stderr)
    print("run it in libcosim, Ecos (parameter set 'initial') or OMSimulator: docs/external-tools.md")
    return 0
