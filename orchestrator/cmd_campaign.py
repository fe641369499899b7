"""``uavcosim campaign CAMPAIGN.toml``: many runs of one or more scenarios, in parallel on Dask.

Exit codes: 0 every point has a row (whatever its status), 2 bad input, 130 interrupted
(the rows so far are kept; ``--resume`` runs the rest).
"""
from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", help="campaign file (.toml): scenarios and the design (grid, random samples)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: results/campaigns/<name>/)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local workers, each running its points in its own process (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask cluster (e.g. tcp://10.0.0.5:8786) instead of a local one")
    p.add_argument("--dashboard", default="127.0.0.1:8787", metavar="HOST:PORT",
                   help="where the local cluster serves Dask's own dashboard (default 127.0.0.1:8787; 'none': no "
                        "dashboard); its address is printed as the runs start")
    p.add_argument("--resume", action="store_true", help="finish an interrupted campaign in DIR: run only the points that have no row")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components are built and found (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the per-user cache)")
    p.add_argument("--quiet", action="store_true", help="no progress line, no summary")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")


def run(args) -> int:
    from .campaign.cluster import exposure_warning
    from .campaign.engine import run_campaign
    from .campaign.summary import summary
    from .cmd_build import cli_builder
    from .interrupts import immediate

    if args.workers is not None and args.scheduler:
        print("uavcosim campaign: warning: --workers is ignored with --scheduler (the cluster has its own workers)", file=sys.stderr)
    dashboard = None if args.dashboard.lower() == "none" else args.dashboard
    for option, address in (("--scheduler", args.scheduler), ("--dashboard", None if args.scheduler else dashboard)):
        said = exposure_warning(option, address) if address else None
        if said:  # possible when asked for, never silently
            print(f"uavcosim campaign: warning: {said}", file=sys.stderr)
    with immediate("while the campaign ran"):  # the runs are in the workers' sandboxes, not here
        result = run_campaign(args.campaign, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                              fmu_dir=args.fmu_dir, show_progress=not args.quiet, make_plots=not args.no_plots,
                              builder=cli_builder, dashboard=dashboard)
    if not args.quiet:
        print(summary(result))
    return 0
