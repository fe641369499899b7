"""CPU time per flight of `uavcosim report --setting flight-faults`, and what the whole design needs.

    python benchmarks/bench_report_faults.py [--seeds N] [--out DIR] [--keep]

Runs the command from the shell (default ``--seeds 1``: every cell of the design once, 240
flights), then prints its wall time, its CPU time and that of every process it waited for (the
campaign sandboxes: the load of other jobs on this shared machine does not change it the way it
changes the wall time), the load average before and after, the flights by outcome with their mean
simulated time, the CPU time per flight and per simulated second, and from those the least wall
time two idle cores need for the manifest's whole design: stage 1 (every cell at its seed count)
and the most stage 2 can add (every cell's extra seeds). The target (issue 25): 15 minutes.
"""
from __future__ import annotations

import argparse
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
CORES = 2


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1, help="seeds per cell for the measured run (default 1)")
    ap.add_argument("--out", type=Path, help="report folder (default: a temporary one, removed unless --keep)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary report folder")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_report_faults_"))
    try:
        return _bench(args, out)
    finally:
        if args.out is None and not args.keep:
            shutil.rmtree(out, ignore_errors=True)


def _bench(args: argparse.Namespace, out: Path) -> int:
    from uavcosim.campaign.table import read_journal
    from uavcosim.paper.envelope_data import stage1
    from uavcosim.paper.envelope_manifest import load_envelope_manifest

    cmd = [sys.executable, "-m", "uavcosim.cli", "report", "--setting", "flight-faults", "--seeds", str(args.seeds), "--out", str(out)]
    load0, cpu0, t0 = os.getloadavg(), resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall, cpu1, load1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN), os.getloadavg()
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    if proc.returncode != 0:
        print(proc.stderr[-4000:], file=sys.stderr)
        print(f"uavcosim report --setting flight-faults failed (exit {proc.returncode})", file=sys.stderr)
        return 1
    rows = [r for d in (out / "flight-faults" / "runs").iterdir() if d.is_dir() for r in read_journal(d).values()]
    by: dict[str, list[float]] = {}
    for r in rows:
        by.setdefault(r["status"], []).append(float(r.get("simulated_time_s") or 0.0))
    sim = sum(sum(v) for v in by.values())
    print(f"uavcosim report --setting flight-faults --seeds {args.seeds}: {len(rows)} flights, wall {wall:.1f} s, "
          f"CPU {cpu:.1f} s (the command and its sandboxes); load average {load0[0]:.1f} before, {load1[0]:.1f} after")
    for status, times in sorted(by.items()):
        print(f"  {status}: {len(times)} flights, mean simulated time {sum(times) / len(times):.1f} s")
    per_flight, per_sim = cpu / len(rows), cpu / sim
    print(f"  CPU per flight {per_flight:.2f} s, per simulated second {per_sim * 1000:.1f} ms (overheads included)")
    m = load_envelope_manifest(ROOT / "scenarios" / "flight" / "report_faults.toml")
    designs, _ = stage1(m)
    n1 = sum(d.size for d in designs.values())
    n2 = n1 // m.seed_count * m.extra_seeds
    for what, n in (("stage 1", n1), ("stage 1 + the most stage 2 can add", n1 + n2)):
        need = n * per_flight / CORES
        print(f"  the whole design, {what}: {n} flights, at least {need / 60:.0f} min on {CORES} idle cores "
              f"({'within' if need <= TARGET_S else 'over'} the {TARGET_S // 60} min target)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
