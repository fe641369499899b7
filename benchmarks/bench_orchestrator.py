"""Time a scenario through the orchestrator: total wall time, stepping loop, FMU calls vs master overhead.

    python benchmarks/bench_orchestrator.py [SCENARIO] [--fmu-dir DIR] [--repeat N]

Default scenario: scenarios/paper/nas_nominal.toml (6000 macro steps of 5 ms, 4 FMUs, 33
connections); the issue's target is a realtime factor of at least 50 for it. For scale, the same
equations called directly in one Python loop (uavcosim_fmus.core.reference_loop, no FMI) are
timed too, so the ratio shows what the FMI layer costs. Each repetition runs once without profiling (the real speed) and once
with ``profile=True`` (perf_counter around every FMI call): the overhead is the loop time minus the
time inside FMI calls, per macro step. Nothing is written to disk.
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
    core = core_loop_time(sc, args.repeat)
    if core is not None:
        print(f"core loop       {core:.3f} s   (the same equations without FMI, median); co-simulation loop / core loop = "
              f"{statistics.median(loops) / core:.2f}")
    return 0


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
