"""``uavcosim export-ssp SCENARIO OUT.ssp``: write a scenario's system as an SSP 1.0 package.

The package runs in other SSP tools (libcosim, Ecos; see docs/external-tools.md) and back in
``uavcosim run OUT.ssp``. Faults become FaultBlock FMU instances on their connections; see
:mod:`uavcosim.ssp` for what is and is not carried over.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .scenario import apply_overrides, load_scenario, resolve_fmu_dir
from .ssp import FAULT_BLOCK, export_ssp


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("out", help="the SSP package to write (.ssp)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components (and FaultBlock) are found (default: $UAVCOSIM_FMU_DIR or build/fmus)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE", help="override a parameter/start value (repeatable)")
    p.add_argument("--step", type=float, metavar="H", help="macro step in s (overrides simulation.step)")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time in s (overrides simulation.stop_time)")
    p.add_argument("--no-build", action="store_true", help="do not build missing components of ours")


def export(scenario, out, fmu_dir=None, *, sets=None, step=None, stop_time=None, build=True):
    """Load, override, build what is missing, export. Returns the ExportReport."""
    sc = load_scenario(scenario)
    apply_overrides(sc, step=step, stop_time=stop_time, sets=sets)
    if build:
        from .cmd_run import ensure_components

        ensure_components(sc, fmu_dir)
        if sc.faults:
            d = resolve_fmu_dir(fmu_dir)
            if not (Path(d) / f"{FAULT_BLOCK}.fmu").is_file():
                try:
                    from .cmd_build import ensure_built
                except ImportError:
                    ensure_built = None
                if ensure_built is not None:
                    ensure_built([FAULT_BLOCK], Path(d))
    return export_ssp(sc, out, fmu_dir)


def run(args) -> int:
    rep = export(args.scenario, args.out, args.fmu_dir, sets=args.set, step=args.step, stop_time=args.stop_time,
                 build=not args.no_build)
    blocks = "".join(f"\n  {inst}: fault '{f}'" for inst, f in rep.fault_blocks.items())
    print(f"wrote {rep.path}: {len(rep.components)} components, {rep.connections} connections"
          + (f", {len(rep.fault_blocks)} fault block(s):{blocks}" if rep.fault_blocks else ""))
    print("note: SSP engines such as libcosim and Ecos step Jacobi-style (docs/external-tools.md)")
    return 0
