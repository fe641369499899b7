"""How well a paced run keeps to the wall clock: a 60 s nominal NAS flight at --realtime 1 and 10.

    python benchmarks/bench_realtime.py [SCENARIO] [--stop-time 60] [--factor 1 --factor 10] [--spin S] [--fifo PRIO]

For each factor, one run as `uavcosim run --realtime FACTOR` does it (results.csv written by the
forked writer, no plots) and its figures: the wall time from the first row's release to the
last (target: (stop - start) / FACTOR within 1 ms), the lateness of every row's release after its
deadline (target: p99 under 1 ms), rows late by more than 1 ms, overruns (a row ready after its
deadline), the computation per step against the budget, and the CPU time the process used
(the last ``--spin`` seconds before each deadline are spent spinning on the clock), and what took
the CPU away from the run while it went: the machine's steal time (/proc/stat: the hypervisor ran
another guest on our virtual CPUs), the run's involuntary context switches (another process of
this machine preempted it) and its garbage-collection pauses. A stall of any kind makes every row due during it late by up to
its length: a few 100 ms stalls a minute put p99 above 1 ms whatever the pacing does.

``--fifo PRIO`` runs under SCHED_FIFO at that priority (needs root or CAP_SYS_NICE): what a
loaded machine gives a paced run that the scheduler favours (docs/live.md, "Real-time pacing").
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "paper" / "nas_nominal.toml"))
    ap.add_argument("--stop-time", type=float, default=60.0)
    ap.add_argument("--factor", type=float, action="append", help="realtime factor (repeatable; default 1 and 10)")
    ap.add_argument("--spin", type=float, default=None, help="s spun before each deadline (default: engine/realtime.SPIN_S)")
    ap.add_argument("--fifo", type=int, default=None, metavar="PRIO", help="run under SCHED_FIFO at this priority")
    ap.add_argument("--fmu-dir", default=None)
    args = ap.parse_args(argv)

    from uavcosim import api
    from uavcosim.cmd_build import cli_builder
    from uavcosim.engine import realtime

    if args.spin is not None:
        realtime.SPIN_S = args.spin  # read at each wait
    if args.fifo is not None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
    factors = args.factor or [1.0, 10.0]
    print(f"scenario   {Path(args.scenario).name}, stop time {args.stop_time:g} s; spin {1e3 * realtime.SPIN_S:g} ms; "
          f"{'SCHED_FIFO ' + str(args.fifo) if args.fifo is not None else 'normal scheduling'}; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    ok = True
    for factor in factors:
        with tempfile.TemporaryDirectory() as out:
            gc_pauses = _GcPauses()
            cpu, steal, preempted = time.process_time(), _steal_s(), _involuntary_switches()
            sc = api.load_scenario(args.scenario, overrides={"simulation.stop_time": args.stop_time, "simulation.realtime": factor})
            res = api.run_scenario(sc, Path(out), api.RunOptions(fmu_dir=args.fmu_dir, builder=cli_builder, plots=False))
            cpu, steal = time.process_time() - cpu, _steal_s() - steal
            preempted = _involuntary_switches() - preempted
            gc_pauses.stop()
        r = res.metrics["realtime"]
        end_ok, p99_ok = abs(r["end_error_s"]) < 1e-3, r["lateness_p99_s"] < 1e-3
        ok &= end_ok and p99_ok and res.status == "complete"
        print(f"x{factor:<5g} {res.status}: {r['steps']} rows released in {r['elapsed_s']:.6f} s for {r['expected_s']:.6f} s "
              f"expected: end {1e3 * r['end_error_s']:+.3f} ms ({'within' if end_ok else 'NOT within'} 1 ms)")
        print(f"       lateness p50 {1e3 * r['lateness_p50_s']:.4f} ms, p99 {1e3 * r['lateness_p99_s']:.4f} ms "
              f"({'under' if p99_ok else 'NOT under'} 1 ms), max {1e3 * r['lateness_max_s']:.3f} ms; "
              f"{r['steps_late']} rows late (> 1 ms), {r['overruns']} overruns")
        print(f"       busy {1e6 * r['busy_per_step_s']:.0f} us per step of a {1e6 * r['budget_per_step_s']:.0f} us budget; "
              f"CPU {cpu:.2f} s ({100 * cpu / max(r['elapsed_s'], 1e-9):.0f} % of one core)")
        print(f"       taken away while it ran: steal {1e3 * steal:.0f} ms over the machine's {os.cpu_count()} CPUs "
              f"(the hypervisor), {preempted} involuntary context switches of this process (other processes); "
              f"{gc_pauses}")
    print("targets met" if ok else "targets NOT met on this run (see docs/live.md: a loaded machine delays wake-ups)")
    return 0 if ok else 1


class _GcPauses:
    """Python's cyclic garbage collections in this process while it is installed: count, total and longest pause."""

    def __init__(self):
        import gc

        self.n, self.total, self.longest, self._t0 = 0, 0.0, 0.0, 0.0
        self._gc = gc
        gc.callbacks.append(self._callback)

    def _callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
        else:
            pause = time.perf_counter() - self._t0
            self.n, self.total, self.longest = self.n + 1, self.total + pause, max(self.longest, pause)

    def stop(self) -> None:
        self._gc.callbacks.remove(self._callback)

    def __str__(self) -> str:
        return f"{self.n} garbage collections, {1e3 * self.total:.1f} ms in all, the longest {1e3 * self.longest:.2f} ms"


def _steal_s() -> float:
    """CPU time the hypervisor gave other guests, summed over this machine's CPUs (s; 0 if unknown)."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def _involuntary_switches() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_nivcsw


if __name__ == "__main__":
    sys.exit(main())
