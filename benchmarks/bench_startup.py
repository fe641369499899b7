"""A run's whole process beside its loop: what a user waits for, on a repeat run and a first run.

    python benchmarks/bench_startup.py [--repeat N] [--base REV] [--scenario S ...] [--fmu-dir DIR]

For each scenario (default: the main job scenarios/paper/nas_nominal.toml and the flight
scenarios/flight/nas_nominal.toml, 30 s each) N fresh ``uavcosim run --quiet --no-plots``
processes of each kind:

* ``repeat``: the probe cache warm (a run of the same scenario before), FMUs unchanged;
* ``first``: an empty cache folder (UAVCOSIM_CACHE_DIR), as after a build or on a new machine.

Printed, medians over N: the process's wall time, metrics.json's ``loop_time_s``, their ratio
(issue 23's targets: repeat <= 2x, flight <= 1.5x, first <= 3x), and the process's CPU time
(user + sys of it and its children: the probes, the results writer), which is what to compare on
a loaded machine. ``cpu start`` is the CPU of the same command stopped after one macro step:
start-up and shut-down without the loop, so ``cpu whole / (cpu whole - cpu start)`` is the ratio
measured in CPU time. With ``--base REV`` the same runs of that commit (its orchestrator imported
as in compare_outputs.py, its FMUs built from its own fmus/) follow ours, and the last column is
ours / base in CPU time. PYTHONDONTWRITEBYTECODE is unset for the runs (no user has it).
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
SCENARIOS = ("scenarios/paper/nas_nominal.toml", "scenarios/flight/nas_nominal.toml")


def run_once(scenario: str, out: Path, cache: Path, fmu_dir: str | None, pythonpath: str | None,
             stop_time: float | None = None) -> dict:
    """One ``uavcosim run`` process: wall s, CPU s (with its children), loop s (metrics.json)."""
    env = dict(os.environ, UAVCOSIM_CACHE_DIR=str(cache))
    env.pop("PYTHONPATH", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    cmd = [sys.executable, "-m", "uavcosim.cli", "run", scenario, "--out", str(out), "--quiet", "--no-plots"]
    cmd += ["--fmu-dir", fmu_dir] if fmu_dir else []
    cmd += ["--stop-time", repr(stop_time)] if stop_time is not None else []
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    loop = json.loads((out / "metrics.json").read_text()).get("loop_time_s")
    return {"wall": wall, "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), "loop": loop}


def measure(scenario: str, kind: str, repeat: int, tmp: Path, fmu_dir, pythonpath, step: float) -> dict:
    warm = tmp / f"cache-warm-{pythonpath is not None}"
    rows, starts = [], []
    for i in range(repeat):
        cache = warm if kind == "repeat" else tmp / f"cache-{kind}-{pythonpath is not None}-{i}-{time.monotonic_ns()}"
        if kind == "repeat" and i == 0:
            run_once(scenario, tmp / "out", warm, fmu_dir, pythonpath)  # fill the cache
        rows.append(run_once(scenario, tmp / "out", cache, fmu_dir, pythonpath))
        if kind == "first":
            cache = tmp / f"cache-{kind}-{pythonpath is not None}-{i}-start-{time.monotonic_ns()}"
        starts.append(run_once(scenario, tmp / "out", cache, fmu_dir, pythonpath, stop_time=step))
    med = {k: statistics.median(r[k] for r in rows) for k in ("wall", "cpu", "loop")}
    med["cpu_start"] = statistics.median(s["cpu"] for s in starts)
    return med


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append", help="scenario file(s) (default: the main job and the flight)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--base", default=None, help="also time this commit's orchestrator (same FMUs) and print ours / base")
    ap.add_argument("--fmu-dir", default=None)
    args = ap.parse_args(argv)
    if os.environ.pop("PYTHONDONTWRITEBYTECODE", None):  # no user has it: every run would compile all it imports
        print("PYTHONDONTWRITEBYTECODE was set: unset for the measured runs (as a user's environment has it)")
    scenarios = args.scenario or list(SCENARIOS)
    print(f"load average at start {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs); medians of {args.repeat} runs", flush=True)
    with tempfile.TemporaryDirectory(prefix="uavcosim-bench-startup-") as tmp:
        tmp = Path(tmp)
        base_path = None
        if args.base:
            sys.path.insert(0, str(ROOT / "benchmarks"))
            from compare_outputs import _base_pythonpath, build_base_fmus

            base_path = _base_pythonpath(args.base, tmp)
            base_fmus = build_base_fmus(base_path, tmp)
        try:
            print(f"{'scenario':<36} {'kind':<7} {'wall s':>7} {'loop s':>7} {'wall/loop':>9} {'cpu s':>7} "
                  f"{'cpu start':>9} {'cpu ratio':>9}" + ("   cpu ours/base" if base_path else ""))
            for sc in scenarios:
                step = _step_of(sc)
                for kind in ("repeat", "first"):
                    ours = measure(sc, kind, args.repeat, tmp, args.fmu_dir, None, step)
                    base = measure(sc, kind, args.repeat, tmp, base_fmus, base_path, step) if base_path else None
                    loop_cpu = ours["cpu"] - ours["cpu_start"]
                    line = (f"{sc:<36} {kind:<7} {ours['wall']:7.2f} {ours['loop']:7.2f} {ours['wall'] / ours['loop']:8.2f}x "
                            f"{ours['cpu']:7.2f} {ours['cpu_start']:9.2f} {ours['cpu'] / loop_cpu:8.2f}x")
                    if base:
                        line += f"   {ours['cpu'] / base['cpu']:.2f} (base {base['cpu']:.2f} s, wall {base['wall']:.2f} s)"
                    print(line, flush=True)
        finally:
            if base_path:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tmp / "tree")], capture_output=True)
    return 0


def _step_of(scenario: str) -> float:
    """The scenario's macro step (one step is the shortest run), read as the run reads it."""
    out = subprocess.run([sys.executable, "-c", "import sys; from uavcosim.api import load_scenario; "
                          "print(load_scenario(sys.argv[1]).step)", scenario], capture_output=True, text=True, cwd=ROOT, check=True)
    return float(out.stdout.strip())


if __name__ == "__main__":
    sys.exit(main())
