"""Did a step get slower than its base commit's? Each component FMU's step, and the flight's macro step.

    python benchmarks/bench_regression.py [--base REV] [--repeats R] [--steps N] [--limit 1.10]

The base commit (default ``main``) is checked out and its FMUs built from its own ``fmus/``
(as compare_outputs.py --base-fmus does), into a temporary folder. Then, measured in CPU time
(``time.process_time``, so other processes on the machine matter less), base and this tree
alternating, R rounds, medians:

* every component FMU (the paper's and the flight's), both builds loaded in one process through
  fmpy's raw functions: set every input, doStep, get every output (bench_flight_fmus.py's loop),
  microseconds per step;
* the flight (scenarios/flight/nas_nominal.toml, the eight FMUs and the master): in a process of
  each side, ``api.run_scenario`` of the 30 s flight, its CPU time minus that of a one-step run
  in the same process (after a first one-step run: imports, unpacking), per macro step.

Prints each ratio (this tree / base) and flags every one above ``--limit`` (default 1.10: more
than 10 % slower); exit status 1 if any is flagged. A speed check, not a test: run it by hand or
in CI where the machine is quiet enough (it repeats and takes medians; on a loaded machine a
ratio near the limit may need more --repeats).
"""
from __future__ import annotations

import argparse
import ctypes
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from compare_outputs import _base_pythonpath, build_base_fmus  # noqa: E402

H = 0.005
FLIGHT = "scenarios/flight/nas_nominal.toml"
COMPONENTS = ("QuadrotorPlant", "PositionPD", "AttitudeNAS", "AttitudeCAS", "ReferenceTrajectory", "MamboSensors",
              "StateEstimator", "StatePassThrough", "MotorMixer", "FlightSafety")


class Stepper:
    """One instance of an FMU, stepped with every input set and every output read (bench_flight_fmus.py)."""

    def __init__(self, fmu: Path, name: str):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        md = fmpy.read_model_description(str(fmu))
        inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        hover = {"z": 1.0, "acc_z": 9.8, "accel_z": 9.4, "sonar_alt": 1.0, "thrust": 0.62, "z_true": 1.0}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate(loggingOn=False)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.in_refs = (ctypes.c_uint * self.n_in)(*[v.valueReference for v in inputs])
        self.out_refs = (ctypes.c_uint * self.n_out)(*outputs)
        self.in_values, self.out_values = (ctypes.c_double * self.n_in)(), (ctypes.c_double * self.n_out)()
        self.start = [hover.get(v.name, 0.0) for v in inputs]
        self.k = 0

    def cpu_us_per_step(self, steps: int) -> float:
        s, c = self.slave, self.slave.component
        t0 = time.process_time()
        for _ in range(steps):
            wiggle = 1e-3 * math.sin(0.01 * self.k)
            for i, v in enumerate(self.start):
                self.in_values[i] = v + wiggle
            s.fmi2SetReal(c, self.in_refs, self.n_in, self.in_values)
            s.fmi2DoStep(c, self.k * H, H, 1)
            s.fmi2GetReal(c, self.out_refs, self.n_out, self.out_values)
            self.k += 1
        return (time.process_time() - t0) / steps * 1e6


def components(base_dir: Path, new_dir: Path, repeats: int, steps: int) -> list[tuple[str, float, float]]:
    rows = []
    for ident in COMPONENTS:
        sides = [Stepper(base_dir / f"{ident}.fmu", f"{ident}_base"), Stepper(new_dir / f"{ident}.fmu", f"{ident}_new")]
        times: list[list[float]] = [[], []]
        for side in sides:
            side.cpu_us_per_step(steps // 4)  # warm up
        for _ in range(repeats):
            for i, side in enumerate(sides):
                times[i].append(side.cpu_us_per_step(steps))
        rows.append((ident, statistics.median(times[0]), statistics.median(times[1])))
    return rows


MACRO_STEP = """
import sys, tempfile, time
from uavcosim.api import load_scenario, run_scenario
path, fmus = sys.argv[1], sys.argv[2]
out = tempfile.mkdtemp()
def cpu(stop):
    sc = load_scenario(path, stop_time=stop)
    c = time.process_time()
    run_scenario(sc, out, fmu_dir=fmus, plots=False)
    return time.process_time() - c
cpu(0.005)  # imports, unpacking, the first instantiation: not the step
print(cpu(30.0) - cpu(0.005))
"""


def macro_step(base_path: str, base_dir: Path, new_dir: Path, repeats: int, tmp: Path) -> tuple[float, float]:
    """CPU us per macro step of the flight run, base and new: in one process per side and round,
    a 30 s run's CPU time minus a one-step run's (start-up and shut-down), over the steps."""
    per_step: list[list[float]] = [[], []]
    n = int(round(30.0 / H))
    for _ in range(repeats):
        for i, (pythonpath, fmus) in enumerate(((base_path, base_dir), (None, new_dir))):
            env = dict(os.environ, UAVCOSIM_CACHE_DIR=str(tmp / f"cache-{i}"))
            env.pop("PYTHONPATH", None)
            if pythonpath:
                env["PYTHONPATH"] = pythonpath
            proc = subprocess.run([sys.executable, "-c", MACRO_STEP, FLIGHT, str(fmus)], capture_output=True, text=True,
                                  env=env, cwd=ROOT, check=True)
            per_step[i].append(float(proc.stdout.strip().splitlines()[-1]) / n * 1e6)
    return statistics.median(per_step[0]), statistics.median(per_step[1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="main")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--limit", type=float, default=1.10)
    args = ap.parse_args(argv)
    if os.environ.pop("PYTHONDONTWRITEBYTECODE", None):  # no user has it: every run would compile all it imports
        print("PYTHONDONTWRITEBYTECODE was set: unset for the measured runs (as a user's environment has it)")
    new_dir = ROOT / "build" / "fmus"
    subprocess.run([sys.executable, "-m", "uavcosim.cli", "build", "--out", str(new_dir)], check=True, capture_output=True)
    with tempfile.TemporaryDirectory(prefix="uavcosim-bench-regression-") as tmp:
        tmp = Path(tmp)
        base_path = _base_pythonpath(args.base, tmp)
        try:
            base_dir = Path(build_base_fmus(base_path, tmp))
            print(f"base {args.base}; load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs); "
                  f"CPU time, medians of {args.repeats} alternating rounds")
            rows = [(f"{ident} set+step+get", b, n) for ident, b, n in components(base_dir, new_dir, args.repeats, args.steps)]
            rows.append(("flight macro step (8 FMUs + master)", *macro_step(base_path, base_dir, new_dir, args.repeats, tmp)))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tmp / "tree")], capture_output=True)
    flagged = 0
    print(f"{'step':<40} {'base us':>8} {'this us':>8} {'ratio':>6}")
    for what, b, n in rows:
        slower = n / b > args.limit
        flagged += slower
        print(f"{what:<40} {b:8.1f} {n:8.1f} {n / b:6.2f}" + (f"  SLOWER than base by more than {args.limit - 1:.0%}" if slower else ""))
    print(f"{flagged} of {len(rows)} steps flagged")
    return 1 if flagged else 0


if __name__ == "__main__":
    sys.exit(main())
