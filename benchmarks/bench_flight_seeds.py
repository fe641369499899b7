"""Issue 23's campaign figure: N NAS flight seeds (30 s each, ``sensors.seed`` = 1..N) through
``uavcosim campaign`` with W workers, timed from the shell as a user runs it.

    python benchmarks/bench_flight_seeds.py [--seeds 1000] [--workers 2] [--scenario S]

Writes the campaign file (scenarios/flight/nas_nominal.toml, a grid over ``sensors.seed``) into a
temporary folder, runs it, and prints the wall time, the CPU time of the command and everything
it waited for (workers, sandboxes), per flight, how many flights completed, and the load average
before and after (target: 1000 seeds within 5 minutes on a quiet 2-core machine, from 541 s).
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "flight" / "nas_nominal.toml"))
    args = ap.parse_args(argv)
    if os.environ.pop("PYTHONDONTWRITEBYTECODE", None):  # no user has it: every process would compile all it imports
        print("PYTHONDONTWRITEBYTECODE was set: unset for the measured run (as a user's environment has it)")
    with tempfile.TemporaryDirectory(prefix="uavcosim-bench-seeds-") as tmp:
        spec = Path(tmp) / "seeds.toml"
        spec.write_text(f'name = "bench_flight_seeds"\nscenarios = [{str(Path(args.scenario).resolve())!r}]\n'
                        f"stop_time = 30.0\ntimeout = 300.0\n\n[grid]\n"
                        f'"sensors.seed" = [{", ".join(str(s) for s in range(1, args.seeds + 1))}]\n')
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load = os.getloadavg()[0]
        t = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", "campaign", str(spec), "--workers", str(args.workers),
                               "--out", str(Path(tmp) / "out"), "--quiet", "--no-plots"], capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            print(proc.stdout[-2000:], proc.stderr[-2000:])
            return proc.returncode
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        table = next(iter(sorted((Path(tmp) / "out").glob("*.csv"))), None)
        done = (sum(1 for line in table.read_text().splitlines()[1:] if ",complete," in line) if table else "?")
    print(f"{args.seeds} flights, {args.workers} workers: {wall:.1f} s wall ({wall / args.seeds:.3f} s a flight), "
          f"{cpu:.1f} s CPU ({cpu / args.seeds:.3f} s a flight), {done} complete; load average {load:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after ({os.cpu_count()} CPUs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
