"""``uavcosim report [--out DIR] [--step H]``: rerun the paper's experiments, write one report."""
from __future__ import annotations

import argparse
import shlex
import shutil
import sys
import time
from pathlib import Path

from .errors import RunError
from .paper import report

DEFAULT_MANIFEST = Path("scenarios") / "paper" / "report.toml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="results/report", help="where report.md, figures/, metrics/ and runs/ go (default results/report)")
    p.add_argument("--step", type=float, metavar="H", help="macro step (s) for the sampled-data runs (default: the scenarios' 0.005)")
    p.add_argument("--manifest", metavar="FILE", default=str(DEFAULT_MANIFEST), help=f"experiments and the paper's values (default {DEFAULT_MANIFEST})")
    p.add_argument("--setting", action="append", metavar="NAME", help="run only this setting of the manifest (repeatable), e.g. sampled")
    p.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2: the machine's cores)")
    p.add_argument("--reuse", action="store_true", help="re-render from the runs already in DIR/runs instead of running again")


def run(args: argparse.Namespace) -> int:
    manifest_path = Path(args.manifest)
    manifest = report.load_manifest(manifest_path)
    exps = report.experiments(manifest, manifest_path.parent, args.setting)
    out = Path(args.out)
    t0 = time.perf_counter()
    if args.reuse:
        results = report.reuse_runs(exps, out / "runs")
    else:
        print(f"running {len(exps)} experiments, {args.jobs} at a time -> {out}", file=sys.stderr)
        results = report.run_all(exps, out / "runs", step=args.step, manifest=manifest, jobs=args.jobs,
                                 log=lambda m: print(m, file=sys.stderr, flush=True))
    metrics_dir = out / "metrics"
    metrics_dir.mkdir(parents=True, exist_ok=True)
    for r in results:  # small, so a checked-in report keeps the numbers its tables came from
        src = r.out_dir / "metrics.json"
        if src.is_file():
            shutil.copyfile(src, metrics_dir / f"{r.experiment.name}.json")
    argv = [a for a in sys.argv[2:] if a != "--reuse"]  # the command that reproduces the runs
    command = "uavcosim report " + " ".join(shlex.quote(a) for a in argv) if sys.argv[1:2] == ["report"] else "uavcosim report"
    took = None if args.reuse else (time.perf_counter() - t0, args.jobs)  # a re-render reports the runs' own times only
    path = report.write_report(manifest, results, out, command=command.strip(), step=args.step, took=took)
    print(f"report: {path}", file=sys.stderr)
    failed = [r.experiment.name for r in results if r.status != "complete"]
    if len(failed) == len(results):
        raise RunError(f"no experiment completed; see {path}")
    return 0
