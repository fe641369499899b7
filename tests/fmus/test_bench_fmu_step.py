"""benchmarks/bench_fmu_step.py (the per-step cost quoted in docs/flight-test.md) runs and prints
a figure per FMU; its numbers are not checked here (speed lives in benchmarks, not tests)."""
import importlib.util

from _fmus_paths import REPO


def test_the_per_step_benchmark_prints_a_row_per_fmu(built_fmus, capsys):
    spec = importlib.util.spec_from_file_location("bench_fmu_step", REPO / "benchmarks" / "bench_fmu_step.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    fmu_dir = built_fmus["MotorMixer"].parent
    assert bench.main(["MotorMixer", "FlightSafety", "--fmu-dir", str(fmu_dir), "--steps", "20", "--repeat", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: [float(x) for x in line.split()[1:]] for line in lines[2:]}
    assert set(rows) == {"MotorMixer", "FlightSafety"} and all(len(v) == 2 and v[0] > 0 for v in rows.values())
    assert bench.main(["Nope", "--fmu-dir", str(fmu_dir)]) == 2
