"""``uavcosim init DIR``: write the shipped scenarios into DIR/scenarios/, to run and to edit.

An installed uavcosim has no checkout beside it, so the scenarios it ships (the paper's
experiments, the flight test, the examples, the campaign files) travel inside the package
(:mod:`uavcosim.shipped`) and this command copies them out, as ``mkdocs new`` or ``scrapy
startproject`` do. Afterwards the README's main command runs inside DIR. An existing file is never overwritten
unless ``--force``: a user's edited scenario is not lost to a second ``init``.
"""
from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from .errors import InputError
from .shipped import MAIN_JOB, SHIPPED, shipped_files


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="the folder to write scenarios/ into (created if missing; '.' for here)")
    p.add_argument("--force", action="store_true", help="overwrite scenario files in DIR that differ from the shipped ones")


def run(args: argparse.Namespace) -> int:
    target = Path(args.dir) / "scenarios"
    if target.exists() and not target.is_dir():
        raise InputError(f"{args.dir}: {target} is a file; expected a folder (or nothing) there for the scenarios")
    files = shipped_files()
    differing = [rel for rel, src in files.items() if (target / rel).exists() and (target / rel).read_bytes() != src.read_bytes()]
    if differing and not args.force:
        raise InputError(f"{target}: {len(differing)} file(s) differ from the shipped scenarios and would be overwritten: "
                         f"{', '.join(differing[:5])}{' ...' if len(differing) > 5 else ''} (keep them: choose another DIR; "
                         "replace them: --force)")
    written = 0
    for rel, src in files.items():
        dst = target / rel
        if dst.exists() and dst.read_bytes() == src.read_bytes():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(src.read_bytes())
        written += 1
    print(f"{target}: {written} scenario file(s) written, {len(files) - written} already there ({', '.join(SHIPPED)})")
    where = "" if Path(args.dir).resolve() == Path.cwd().resolve() else f"cd {shlex.quote(args.dir)} && "
    print(f"run the main job: {where}uavcosim run {MAIN_JOB}")
    return 0
