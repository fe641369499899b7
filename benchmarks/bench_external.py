"""Wall time of the same system in our orchestrator (Jacobi), libcosim and Ecos.

    python benchmarks/bench_external.py [--scenario S] [--stop-time T] [--fmu-dir DIR] [--repeat N]

Default: scenarios/external/nas_nominal_jacobi.toml (NAS, no fault, jacobi_5ms gains), 30 s =
6000 macro steps of 5 ms, exported once with ``uavcosim export-ssp``. Every run is a fresh
subprocess (our FMUs and libcosim must not share a process with anything else):

* ours: ``uavcosim run SSP --coupling jacobi`` (it always records every output into results.csv);
  the times are metrics.json's ``wall_time_s`` (load + init + loop) and ``loop_time_s``;
* libcosim / Ecos: tests/external/engines.py, once with all steps in one engine call and nothing
  recorded ("bare"), once stepping from Python and reading the 9 plant states and 3 torques after
  every step ("recorded", closer to what ours does); setup = load + instantiate, loop = stepping.

Printed, medians over the repeats: the whole process (wall, and CPU = user + sys of the process
and its children, which is what to compare on a loaded machine), setup and loop, and two ratios
relative to ours (> 1: slower than ours): the whole process's and the loop's (issue 23's targets:
ours >= 2x faster on the whole process, >= 3x on the loop). Ours runs once untimed first, with a
cache folder of its own (UAVCOSIM_CACHE_DIR in the temporary folder), so the timed runs are
repeat runs (validation's probe answered from its cache), as a user's second run is.
Needs ``pip install .[external]`` (Ecos: Debian's libtbb12).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "external"))

from engines import run_in_ecos, run_in_libcosim  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "external" / "nas_nominal_jacobi.toml"))
    ap.add_argument("--stop-time", type=float, default=30.0)
    ap.add_argument("--fmu-dir", default=None)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    if os.environ.pop("PYTHONDONTWRITEBYTECODE", None):  # no user has it: every run would compile all it imports
        print("PYTHONDONTWRITEBYTECODE was set: unset for the measured runs (as a user's environment has it)")

    from uavcosim.api import export_ssp, load_scenario

    with tempfile.TemporaryDirectory(prefix="uavcosim-bench-ext-") as d:
        ssp = Path(d) / "system.ssp"
        rep = export_ssp(args.scenario, ssp, fmu_dir=args.fmu_dir, stop_time=args.stop_time)
        sc = load_scenario(ssp)
        h, n = sc.step, sc.n_steps
        print(f"system   {Path(args.scenario).name}: {len(rep.components)} FMUs, {rep.connections} connections, "
              f"{n} steps of {h:g} s ({args.stop_time:g} s), repeat {args.repeat}")
        rows: dict[str, list[tuple[float, float, float, float]]] = {}  # (process wall, process cpu, setup, loop)
        ours_label = "ours (jacobi, records all outputs)"
        env = dict(os.environ, UAVCOSIM_CACHE_DIR=str(Path(d) / "cache"))
        out = Path(d) / "ours"
        cmd = [sys.executable, "-m", "uavcosim.cli", "run", str(ssp), "--coupling", "jacobi", "--out", str(out),
               "--quiet", "--no-plots"] + (["--fmu-dir", args.fmu_dir] if args.fmu_dir else [])
        subprocess.run(cmd, check=True, env=env)  # untimed: fills the probe cache, as a user's first run does
        for _ in range(args.repeat):
            (total, cpu), _ = timed(subprocess.run, cmd, check=True, env=env)
            m = json.loads((out / "metrics.json").read_text())
            rows.setdefault(ours_label, []).append((total, cpu, m["wall_time_s"] - m["loop_time_s"], m["loop_time_s"]))
            for label, fn in (("libcosim", run_in_libcosim), ("ecos", run_in_ecos)):
                for mode, record in (("bare", []), ("recorded", None)):
                    (total, cpu), r = timed(fn, ssp, args.stop_time, h, record)
                    rows.setdefault(f"{label} ({mode})", []).append((total, cpu, r["setup_s"], r["loop_s"]))
        med = {label: [statistics.median(x[i] for x in xs) for i in range(4)] for label, xs in rows.items()}
        ours = med[ours_label]
        width = max(map(len, rows))
        print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs)")
        print(f"{'run'.ljust(width)}  process s  cpu s  setup s  loop s  us/step  process / ours  cpu / ours  loop / ours")
        for label, (total, cpu, setup, loop) in med.items():
            print(f"{label.ljust(width)}  {total:9.3f}  {cpu:5.2f}  {setup:7.3f}  {loop:6.3f}  {loop / n * 1e6:7.1f}  "
                  f"{total / ours[0]:14.2f}  {cpu / ours[1]:10.2f}  {loop / ours[3]:11.2f}")
        others = [v for k, v in med.items() if k != ours_label]
        whole = min(min(v[0] / ours[0], v[1] / ours[1]) for v in others)
        loop = min(v[3] / ours[3] for v in others)
        print(f"ours is {whole:.2f}x faster on the whole process (wall or CPU, the least of both, target >= 2) and "
              f"{loop:.2f}x on the loop (target >= 3) than the fastest of the others")
    return 0


def timed(fn, *args, **kwargs):
    """((wall s, CPU s of the children it waited for), fn(*args, **kwargs))."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    result = fn(*args, **kwargs)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)), result


if __name__ == "__main__":
    sys.exit(main())
