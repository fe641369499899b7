"""``uavcosim info FMU``: print an FMU's interface (variables, Co-Simulation flags, default experiment)."""
from __future__ import annotations

import argparse
import os
import sys

from . import api


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("fmu", help="an .fmu file, or a built component's bare name (looked up in --fmu-dir)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare names are found (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the per-user cache)")
    p.add_argument("--all", action="store_true", help="also list local and calculated variables")


def run(args) -> int:
    text = api.describe_fmu(api.fmu_path(args.fmu, args.fmu_dir), args.all)
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:  # `uavcosim info X | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
