"""``uavcosim report [--out DIR] [--step H] [--setting NAME ...]``: rerun the paper's experiments, write one report.

A setting of the manifest with its own ``manifest`` is a report of its own kind, seed campaigns
through the campaign engine: the flight test (scenarios/flight/report.toml, into ``DIR/flight/``,
orchestrator/paper/flight.py) and the fault envelope (scenarios/flight/report_faults.toml, into
``DIR/flight-faults/``, orchestrator/paper/envelope.py). A setting with ``on_request = true`` runs
only when ``--setting`` names it (the fault envelope: it takes far longer than the rest).
"""
from __future__ import annotations

import argparse
import json
import shlex
import shutil
import sys
import time
from pathlib import Path

from .errors import InputError, RunError
from .paper import report

DEFAULT_MANIFEST = Path("scenarios") / "paper" / "report.toml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="results/report", help="where report.md, figures/, metrics/ and runs/ go (default results/report)")
    p.add_argument("--step", type=float, metavar="H", help="macro step (s) for the sampled-data runs (default: the scenarios' 0.005)")
    p.add_argument("--manifest", metavar="FILE", default=str(DEFAULT_MANIFEST), help=f"experiments and the paper's values (default {DEFAULT_MANIFEST})")
    p.add_argument("--setting", action="append", metavar="NAME", help="run only this setting of the manifest (repeatable), e.g. sampled, flight")
    p.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2: the machine's cores)")
    p.add_argument("--reuse", action="store_true", help="re-render from the runs already in DIR/runs (DIR/flight/runs) instead of running again")
    p.add_argument("--seeds", type=int, metavar="N", help="flight setting: noise seeds per scheme (default the flight manifest's; "
                   "also caps the seeds of its sensitivity sweeps and other scenarios); flight-faults: seeds per cell "
                   "(also caps the adaptive stage's extra seeds)")


def _command(args: argparse.Namespace) -> str:
    argv = [a for a in sys.argv[2:] if a != "--reuse"]  # the command that reproduces the runs
    return ("uavcosim report " + " ".join(shlex.quote(a) for a in argv)).strip() if sys.argv[1:2] == ["report"] else "uavcosim report"


def _split_settings(manifest: dict, manifest_path: Path, chosen: list[str] | None) -> tuple[list[str], list[str]]:
    """(paper settings, settings with their own manifest) to run; an unknown name is an error."""
    settings = manifest["settings"]
    for name in chosen or []:
        if name not in settings:
            raise InputError(f"{manifest_path}: --setting {name}: no such setting; settings: {', '.join(settings)}")
    names = chosen or [s for s in settings if not settings[s].get("on_request", False)]
    return [s for s in names if "manifest" not in settings[s]], [s for s in names if "manifest" in settings[s]]


def run(args: argparse.Namespace) -> int:
    manifest_path = Path(args.manifest)
    doc = report.load_manifest_document(manifest_path)
    out = Path(args.out)
    from .paper.envelope_manifest import is_envelope_manifest
    from .paper.flight_manifest import is_flight_manifest

    if is_flight_manifest(doc) or is_envelope_manifest(doc):  # --manifest names a manifest of its own kind itself
        return _run_own(manifest_path, out, args)
    manifest = report.check_manifest(doc, manifest_path)
    paper, own = _split_settings(manifest, manifest_path, args.setting)
    if paper:
        _run_paper(manifest, manifest_path, paper, out, args)
    for name in own:
        _run_own(manifest_path.parent / manifest["settings"][name]["manifest"], out, args)
    return 0


def _run_paper(manifest: dict, manifest_path: Path, settings: list[str], out: Path, args: argparse.Namespace) -> None:
    exps = report.experiments(manifest, manifest_path.parent, settings)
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
    timing_file = out / "timing.json"  # what the runs took: a later --reuse rendering quotes it
    if args.reuse:
        took = json.loads(timing_file.read_text(encoding="utf-8")) if timing_file.is_file() else None
    else:
        took = report.run_timing(time.perf_counter() - t0, args.jobs, results)
        timing_file.write_text(json.dumps(took, indent=2) + "\n", encoding="utf-8")
    path = report.write_report(manifest, results, out, command=_command(args), step=args.step, took=took, reused=args.reuse)
    print(f"report: {path}", file=sys.stderr)
    failed = [r.experiment.name for r in results if r.status != "complete"]
    if len(failed) == len(results):
        raise RunError(f"no experiment completed; see {path}")


def _run_own(own_manifest: Path, out: Path, args: argparse.Namespace) -> int:
    """A report of its own kind (its manifest's ``kind``: flight, flight-faults) into DIR/<kind>/."""
    from .cmd_build import cli_builder
    from .interrupts import immediate

    kind = report.load_manifest_document(own_manifest).get("kind")
    if kind == "flight-faults":
        from .paper.envelope import run_envelope_report as run_report
        from .paper.envelope_manifest import load_envelope_manifest as load
    else:
        from .paper.flight import run_flight_report as run_report
        from .paper.flight_manifest import load_flight_manifest as load
    m = load(own_manifest, seeds=args.seeds)
    with immediate(f"while the {kind} campaigns ran"):  # the runs are in the campaign workers' sandboxes
        path = run_report(m, out / str(kind), command=_command(args), reuse=args.reuse, builder=cli_builder,
                          log=lambda msg: print(msg, file=sys.stderr, flush=True), own_output=out)
    print(f"report: {path}", file=sys.stderr)
    return 0
