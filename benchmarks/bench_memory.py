"""Peak memory of a long flight: ``uavcosim run`` of a scenario stretched to a long stop time,
every output recorded, and the whole process tree (the run and its forked CSV writer) polled
through /proc (no psutil).

    python benchmarks/bench_memory.py [SCENARIO] [--stop-time T] [--fmu-dir DIR] [--interval S]

Default: scenarios/paper/nas_nominal.toml to 3600 s (720 000 macro steps of 5 ms). Prints the
peak of the summed RSS of the tree and the peak of the summed PSS (shared pages split between the
processes that map them, so a forked child's copy-on-write pages are not counted twice), the
size of results.csv and the run's exit status. The issue's target: below 150 MB.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def children_of(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc/*/stat's parent field)."""
    parent: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                parent[int(entry)] = int(fields[1])
            except (OSError, IndexError, ValueError):
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def memory_kb(pid: int) -> tuple[int, int]:
    """(RSS, PSS) of one process in kB; (0, 0) once it is gone."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            fields = dict(line.split(":", 1) for line in f if ":" in line and not line.startswith("0"))
        return int(fields["Rss"].split()[0]), int(fields["Pss"].split()[0])
    except (OSError, KeyError, ValueError):
        return 0, 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "paper" / "nas_nominal.toml"))
    ap.add_argument("--stop-time", type=float, default=3600.0)
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmus"))
    ap.add_argument("--interval", type=float, default=0.05, help="polling period in s")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="uavcosim-mem-") as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, "-m", "uavcosim.cli", "run", args.scenario, "--out", str(out), "--quiet",
               "--stop-time", repr(args.stop_time), "--fmu-dir", args.fmu_dir,
               "--allow-large-output"]
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd)
        peak_rss = peak_pss = 0
        samples: list[tuple[float, int]] = []  # (seconds since start, PSS kB of the tree)
        while proc.poll() is None:
            tree = [proc.pid] + children_of(proc.pid)
            rss = pss = 0
            for p in tree:
                r, s = memory_kb(p)
                rss, pss = rss + r, pss + s
            peak_rss, peak_pss = max(peak_rss, rss), max(peak_pss, pss)
            samples.append((time.perf_counter() - t0, pss))
            time.sleep(args.interval)
        wall = time.perf_counter() - t0
        csv = out / "results.csv"
        size = csv.stat().st_size if csv.exists() else 0
        with open(csv, "rb") as f:
            rows = sum(1 for _ in f) - 1 if csv.exists() else 0
    print(f"scenario {Path(args.scenario).name} to {args.stop_time:g} s, every output recorded: exit {proc.returncode}, "
          f"wall {wall:.1f} s")
    print(f"results.csv {size / 1e6:.1f} MB, {rows} rows")
    print(f"peak memory of the process tree: RSS {peak_rss / 1024:.1f} MB, PSS {peak_pss / 1024:.1f} MB")
    # flat or growing? the PSS of the tree at tenths of the wall time (the end: metrics, plots)
    marks = []
    for tenth in range(1, 10):
        kb = [p for s_, p in samples if s_ <= wall * tenth / 10]
        marks.append(f"{kb[-1] / 1024:.0f}" if kb else "-")
    peak_at = max(samples, key=lambda x: x[1])[0] if samples else 0.0
    print(f"PSS at 10%..90% of the wall time [MB]: {' '.join(marks)}; the peak at {peak_at:.0f} s of {wall:.0f} s")
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
