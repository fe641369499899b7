"""``uavcosim build [--out DIR] [--force]``: build every component FMU (cached).

The build itself lives in ``uavcosim_fmus.build``; it is imported only inside :func:`run`, so the
orchestrator stays independent of our components (it runs any FMI 2.0 CS system).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .errors import UavcosimError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=str(Path("build") / "fmus"),
                        help="where to write the FMUs (default: build/fmus relative to the current directory)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even FMUs whose sources have not changed")


def run(args: argparse.Namespace) -> int:
    try:
        from uavcosim_fmus import build
    except ImportError as exc:  # pragma: no cover - broken installation
        raise UavcosimError(f"cannot import the component package uavcosim_fmus: {exc}") from None

    def report(result) -> None:
        if result.status != "failed":
            print(f"{result.identifier:<20} {result.status:<10} {result.path}  {result.seconds:.2f} s", flush=True)

    try:
        build.build_components(build.COMPONENTS, Path(args.out), force=args.force, report=report)
    except build.BuildError as exc:
        raise UavcosimError(f"build failed:\n{exc}") from None
    return 0
