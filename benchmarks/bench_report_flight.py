"""Wall time of `uavcosim report --setting flight` (the whole flight section), and of each phase.

    python benchmarks/bench_report_flight.py [--seeds N] [--out DIR] [--keep]

Runs the command from the shell, as a user does (Python start-up, building or finding the FMUs,
every campaign, the replays, figures and the report), into a temporary folder (or --out), and
prints its wall time, the phases the report measured itself (OUT/flight/timing.json: each
campaign, the replays, figures and tables), the flights per second of each campaign, and the
machine's load average before and after (a shared 2-core VM: the load of other jobs changes the
figure, so it is printed beside it), and the CPU time of the command and its sandboxes, which the
load does not change: CPU / cores is the least wall time two otherwise idle cores could give. The target (issue 17): under 15 minutes on this machine.
--seeds N caps the seeds (a smaller report, to try the benchmark quickly).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 15 * 60


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, help="cap the seeds per scheme (default: the manifest's)")
    ap.add_argument("--out", type=Path, help="report folder (default: a temporary one, removed unless --keep)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary report folder")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_report_flight_"))
    try:
        return _bench(args, out)
    finally:
        if args.out is None and not args.keep:
            shutil.rmtree(out, ignore_errors=True)


def _bench(args: argparse.Namespace, out: Path) -> int:
    cmd = [sys.executable, "-m", "uavcosim.cli", "report", "--setting", "flight", "--out", str(out)]
    if args.seeds:
        cmd += ["--seeds", str(args.seeds)]
    load0 = os.getloadavg()
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    load1 = os.getloadavg()
    # the command and every process it waited for (the campaign sandboxes, the build): its CPU time
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    if proc.returncode != 0:
        print(proc.stderr[-4000:], file=sys.stderr)
        print(f"uavcosim report --setting flight failed (exit {proc.returncode})", file=sys.stderr)
        return 1
    phases = json.loads((out / "flight" / "timing.json").read_text())
    counts = _flights(out / "flight" / "runs")
    print(f"uavcosim report --setting flight{' --seeds ' + str(args.seeds) if args.seeds else ''}: "
          f"{wall:.1f} s wall ({wall / 60:.1f} min; target < {TARGET_S / 60:.0f} min: {'met' if wall < TARGET_S else 'NOT met'})")
    print(f"  cores {os.cpu_count()}, load average before {load0[0]:.1f} / after {load1[0]:.1f} (1 min)")
    flights = sum(counts.values()) + 2  # + the replayed flights
    print(f"  CPU time {cpu:.0f} s (the command and its sandboxes; {cpu / flights:.2f} s per flight over {flights} flights): "
          f"on {os.cpu_count()} otherwise idle cores at least {cpu / (os.cpu_count() or 1) / 60:.1f} min")
    for phase, seconds in phases.items():
        name = phase.removeprefix("campaign ")
        rate = f", {counts[name] / seconds:.2f} flights/s ({counts[name]} flights)" if name in counts and seconds > 0 else ""
        print(f"  {phase:<24} {seconds:7.1f} s{rate}")
    print(f"  outside the report's phases (Python start-up, FMU build check, manifest): {wall - phases.get('total', 0.0):.1f} s")
    if args.keep or args.out:
        print(f"  report: {out / 'flight' / 'report.md'}")
    return 0


def _flights(runs: Path) -> dict[str, int]:
    """campaign name -> flights (rows in its journal)."""
    out = {}
    for d in sorted(runs.glob("flight_*")):
        if d.is_dir() and (d / "journal").is_dir():
            out[d.name.removeprefix("flight_")] = len(list((d / "journal").glob("*.json")))
    return out


if __name__ == "__main__":
    sys.exit(main())
