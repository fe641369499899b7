"""Per-step cost of the flight-test FMUs alone through fmpy (one instance each, in process).

    python benchmarks/bench_flight_fmus.py [--steps N] [--repeats R] [--fmu-dir DIR]

For each FMU two figures, median over R repetitions of N steps, in microseconds per step:
``doStep`` alone (the component's own cost plus the C/Python wrapper's call), and ``set+step+get``:
every input set and every output read through preallocated ctypes arrays and fmpy's raw fmi2
functions, as the orchestrator does each macro step (fmpy's list-based setReal/getReal would add
about 100 us of conversions per call). The inputs change every step, so noise and filters take
their general path. QuadrotorPlant is printed for comparison. FMUs are built (cached) into build/fmus unless --fmu-dir names built ones.
"""
from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
H = 0.005
IDENTS = ("QuadrotorPlant", "MamboSensors", "StateEstimator", "StatePassThrough")


def per_step_us(fmu_path: Path, steps: int, repeats: int) -> tuple[float, float]:
    import ctypes

    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu_path))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    in_vr = [v.valueReference for v in inputs]
    # a hover-like operating point that moves a little every step
    base = {"z": 1.0, "acc_z": 9.8, "accel_z": 9.4, "sonar_alt": 1.0, "thrust": 0.62, "z_true": 1.0}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu_path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate(loggingOn=False)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    n_in, n_out = len(in_vr), len(outputs)
    in_refs, out_refs = (ctypes.c_uint * n_in)(*in_vr), (ctypes.c_uint * n_out)(*outputs)
    in_values, out_values = (ctypes.c_double * n_in)(), (ctypes.c_double * n_out)()
    start = [base.get(v.name, 0.0) for v in inputs]
    c = slave.component
    step_only, full = [], []
    try:
        k = 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                slave.fmi2DoStep(c, k * H, H, 1)
                k += 1
            step_only.append((time.perf_counter() - t0) / steps * 1e6)
            t0 = time.perf_counter()
            for _ in range(steps):
                wiggle = 1e-3 * math.sin(0.01 * k)
                for i, v in enumerate(start):
                    in_values[i] = v + wiggle
                slave.fmi2SetReal(c, in_refs, n_in, in_values)
                slave.fmi2DoStep(c, k * H, H, 1)
                slave.fmi2GetReal(c, out_refs, n_out, out_values)
                k += 1
            full.append((time.perf_counter() - t0) / steps * 1e6)
    finally:
        slave.terminate()
        slave.freeInstance()
    return statistics.median(step_only), statistics.median(full)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--fmu-dir", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.fmu_dir is None:
        from uavcosim_fmus.build import COMPONENTS, build_components

        wanted = {i: COMPONENTS[i] for i in IDENTS}
        paths = {r.identifier: r.path for r in build_components(wanted, ROOT / "build" / "fmus")}
    else:
        paths = {i: args.fmu_dir / f"{i}.fmu" for i in IDENTS}
    print(f"per-step cost through fmpy, us per step, median of {args.repeats} x {args.steps} steps")
    print(f"  {'FMU':18s} {'doStep':>8s} {'set+step+get':>13s}")
    for ident in IDENTS:
        step_only, full = per_step_us(paths[ident], args.steps, args.repeats)
        print(f"  {ident:18s} {step_only:8.1f} {full:13.1f}")


if __name__ == "__main__":
    main()
