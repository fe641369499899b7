"""Per-step cost of single component FMUs through fmpy (as the orchestrator drives them).

    python benchmarks/bench_fmu_step.py [IDENTIFIER ...] [--fmu-dir DIR] [--steps N] [--repeat R]

Default: MotorMixer and FlightSafety (the flight test's actuator and safety FMUs) from
build/fmus (built if needed). For each FMU, one instance steps N times at 5 ms with the inputs of
tests/fmus/_fmi.py's EXCITING_INPUTS (no saturation, no flag raised); printed per macro step, the
median over R repetitions: fmi2DoStep alone, and the whole exchange of one step (fmi2SetReal of
every input, fmi2DoStep, fmi2GetReal of every output), in microseconds.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
H = 0.005
DEFAULT = ("MotorMixer", "FlightSafety")


def _inputs(identifier: str) -> dict:
    sys.path.insert(0, str(ROOT / "tests" / "fmus"))
    try:
        from _fmi import EXCITING_INPUTS
    finally:
        sys.path.remove(str(ROOT / "tests" / "fmus"))
    return EXCITING_INPUTS.get(identifier, {})


def time_fmu(path: Path, inputs: dict, steps: int) -> tuple[float, float]:
    """(us per fmi2DoStep, us per set + doStep + get) over ``steps`` steps of one instance."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(path))
    unzipped = fmpy.extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    in_vrs = [vr[n] for n in inputs]
    in_vals = [float(v) for v in inputs.values()]
    out_vrs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate(loggingOn=True)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t0 = time.perf_counter()
        for k in range(steps):
            fmu.doStep(k * H, H)
        do_step = (time.perf_counter() - t0) / steps
        t0 = time.perf_counter()
        for k in range(steps, 2 * steps):
            fmu.setReal(in_vrs, in_vals)
            fmu.doStep(k * H, H)
            fmu.getReal(out_vrs)
        exchange = (time.perf_counter() - t0) / steps
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return do_step * 1e6, exchange * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("identifiers", nargs="*", default=list(DEFAULT))
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmus"))
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from uavcosim_fmus.build import COMPONENTS, build_components

    unknown = [i for i in args.identifiers if i not in COMPONENTS]
    if unknown:
        print(f"unknown FMU(s) {', '.join(unknown)}; expected some of {', '.join(COMPONENTS)}", file=sys.stderr)
        return 2
    built = {r.identifier: r.path for r in build_components({i: COMPONENTS[i] for i in args.identifiers}, args.fmu_dir)}
    print(f"{args.steps} steps of {H:g} s through fmpy, median of {args.repeat}; microseconds per macro step")
    print(f"{'FMU':<20} {'doStep':>10} {'set+doStep+get':>16}")
    for ident in args.identifiers:
        runs = [time_fmu(built[ident], _inputs(ident), args.steps) for _ in range(args.repeat)]
        print(f"{ident:<20} {statistics.median(r[0] for r in runs):>10.1f} {statistics.median(r[1] for r in runs):>16.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
