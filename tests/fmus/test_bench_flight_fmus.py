"""benchmarks/bench_flight_fmus.py (quoted in docs/flight-test.md) runs and prints a figure per FMU."""
from __future__ import annotations

import re
import subprocess
import sys

from _fmus_paths import REPO


def test_the_flight_fmu_benchmark_runs(built_fmus):
    fmu_dir = built_fmus["MamboSensors"].parent
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "bench_flight_fmus.py"), "--steps", "20",
                           "--repeats", "1", "--fmu-dir", str(fmu_dir)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for ident in ("QuadrotorPlant", "MamboSensors", "StateEstimator", "StatePassThrough"):
        assert re.search(rf"^  {ident} +\d+\.\d +\d+\.\d$", proc.stdout, re.M), proc.stdout
