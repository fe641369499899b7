"""Time a scenario through the orchestrator: total wall time, stepping loop, FMU calls vs master overhead.

    python benchmarks/bench_orchestrator.py [SCENARIO] [--fmu-dir DIR] [--repeat N] [--isolation process]

Default scenario: scenarios/paper/nas_nominal.toml (6000 macro steps of 5 ms, 4 FMUs, 33
connections); the issue's target is a realtime factor of at least 50 for it. For scale, the same
equations called directly in one Python loop (uavcosim_fmus.core.reference_loop, no FMI) are
timed too, so the ratio shows what the FMI layer costs. Each repetition runs once without profiling (the real speed) and once
with ``profile=True`` (perf_counter around every FMI call): the overhead is the loop time minus the
time inside FMI calls, per macro step. Nothing is written to disk.

``--isolation process`` also runs every component in a worker process of its own (the same
numbers, checked) and prints the cost of isolation per isolated component per macro step: the
extra loop time, and the extra CPU time of the whole process tree (this process and its workers),
the figure that other load on the machine disturbs less.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "paper" / "nas_nominal.toml"))
    ap.add_argument("--fmu-dir", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--isolation", choices=("none", "process"), default="none",
                    help="process: also time every component isolated in a worker process")
    args = ap.parse_args(argv)

    from uavcosim.api import load_scenario
    from uavcosim.engine import Execution
    from uavcosim.system import load_system

    sc = load_scenario(args.scenario)
    system = load_system(sc, args.fmu_dir)
    sim = sc.stop_time - sc.start_time
    walls, cpus, loops, over, fmu = [], [], [], [], []
    for _ in range(args.repeat):
        t, c = time.perf_counter(), time.process_time()
        r = Execution(system, None).run()
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
        loops.append(r.loop_time)
        if r.status != "complete":
            print(f"run {r.status}: {r.message}", file=sys.stderr)
            return 1
        p = Execution(system, None, profile=True).run().profile
        over.append(p["overhead_us_per_step"])
        fmu.append(p["fmu_us_per_step"])
    n = sc.n_steps
    print(f"scenario        {sc.path.name}: {n} macro steps of {sc.step:g} s, {len(sc.components)} FMUs, "
          f"{len(sc.connections)} connections, {len(sc.faults)} faults")
    print(f"wall (median)   {statistics.median(walls):.3f} s   realtime factor {sim / statistics.median(walls):.1f}x (loading included)")
    print(f"CPU (median)    {statistics.median(cpus):.3f} s   (less sensitive than wall time to other load on the machine)")
    print(f"loop (median)   {statistics.median(loops):.3f} s   realtime factor {sim / statistics.median(loops):.1f}x, "
          f"{1e6 * statistics.median(loops) / n:.1f} us per macro step")
    print(f"FMU calls       {statistics.median(fmu):.1f} us per macro step (profiled)")
    print(f"master overhead {statistics.median(over):.1f} us per macro step (profiled; includes the timers)")
    if args.isolation == "process":
        isolation_cost(sc, args.fmu_dir, args.repeat)
    core = core_loop_time(sc, args.repeat)
    if core is not None:
        print(f"core loop       {core:.3f} s   (the same equations without FMI, median); co-simulation loop / core loop = "
              f"{statistics.median(loops) / core:.2f}")
    return 0


def _tree_cpu() -> float:
    """CPU seconds of this process and its reaped children (the isolated workers)."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _timed_runs(path: Path, fmu_dir, repeat: int, isolation: str, stop_time: float | None = None):
    """(loop times, process-tree CPU times, data of the last run), one entry per repetition."""
    from uavcosim.api import load_scenario
    from uavcosim.engine import Execution
    from uavcosim.system import load_system

    sc = load_scenario(path, stop_time=stop_time)
    sc.force_isolation(isolation)
    system = load_system(sc, fmu_dir)
    loops, cpus, data = [], [], None
    for _ in range(repeat):
        c = _tree_cpu()
        r = Execution(system, None).run()
        cpus.append(_tree_cpu() - c)
        loops.append(r.loop_time)
        if r.status != "complete":
            raise SystemExit(f"{isolation} run {r.status}: {r.message}")
        data = r.data
    return loops, cpus, data


def isolation_cost(sc, fmu_dir, repeat: int) -> None:
    """Every component isolated vs none: the extra loop time and the extra process-tree CPU per
    isolated component per macro step; the CPU of a short run (10 steps) is subtracted from each,
    so the workers' start-up (a fresh interpreter importing fmpy) is reported apart."""
    import numpy as np

    med = statistics.median
    short = sc.start_time + 10 * sc.step
    n, m = sc.n_steps, len(sc.components)
    figures = {}
    for mode in ("none", "process"):
        loops, cpus, data = _timed_runs(sc.path, fmu_dir, repeat, mode)
        _, cpus_short, _ = _timed_runs(sc.path, fmu_dir, repeat, mode, stop_time=short)
        figures[mode] = (med(loops), med(cpus) - med(cpus_short), med(cpus_short), data)
    if not np.array_equal(figures["none"][3], figures["process"][3]):
        raise SystemExit("the isolated run's rows differ from the in-process run's")
    (loop0, cpu0, start0, _), (loop1, cpu1, start1, _) = figures["none"], figures["process"]
    per = 1e6 / ((n - 10) * m)
    print(f"isolated loop   {loop1:.3f} s vs {loop0:.3f} s in process (medians; all {m} components in worker processes, rows identical)")
    print(f"isolation cost  {1e6 * (loop1 - loop0) / (n * m):.1f} us loop time, {per * (cpu1 - cpu0):.1f} us CPU (process tree) "
          f"per isolated component per macro step; start-up {(start1 - start0) / m:.2f} s CPU per worker")


def core_loop_time(sc, repeat: int) -> float | None:
    """Median time of the no-FMI reference loop for the paper scenarios (None for other systems)."""
    if "paper" not in sc.path.parts:
        return None
    from uavcosim_fmus.core import params
    from uavcosim_fmus.core.reference_loop import LoopConfig, run

    scheme = "cas" if sc.path.stem.startswith("cas") else "nas"
    cfg = LoopConfig(vehicle=params.vehicle("paper"), gains=params.gains("gs_5ms"), scheme=scheme,
                     step=sc.step, stop_time=sc.stop_time - sc.start_time)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        run(cfg)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


if __name__ == "__main__":
    sys.exit(main())
