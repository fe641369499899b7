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

Ratios are loop times relative to ours (> 1: slower than ours). Needs ``pip install .[external]``.
"""
from __future__ import annotations

import argparse
import json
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

    from uavcosim.api import export_ssp, load_scenario

    with tempfile.TemporaryDirectory(prefix="uavcosim-bench-ext-") as d:
        ssp = Path(d) / "system.ssp"
        rep = export_ssp(args.scenario, ssp, fmu_dir=args.fmu_dir, stop_time=args.stop_time)
        sc = load_scenario(ssp)
        h, n = sc.step, sc.n_steps
        print(f"system   {Path(args.scenario).name}: {len(rep.components)} FMUs, {rep.connections} connections, "
              f"{n} steps of {h:g} s ({args.stop_time:g} s), repeat {args.repeat}")
        rows: dict[str, list[tuple[float, float, float]]] = {}
        for _ in range(args.repeat):
            out = Path(d) / "ours"
            cmd = [sys.executable, "-m", "uavcosim.cli", "run", str(ssp), "--coupling", "jacobi", "--out", str(out),
                   "--quiet", "--no-plots"] + (["--fmu-dir", args.fmu_dir] if args.fmu_dir else [])
            t = time.perf_counter()
            subprocess.run(cmd, check=True)
            total = time.perf_counter() - t
            m = json.loads((out / "metrics.json").read_text())
            rows.setdefault("ours (jacobi, records all outputs)", []).append(
                (total, m["wall_time_s"] - m["loop_time_s"], m["loop_time_s"]))
            for label, fn in (("libcosim", run_in_libcosim), ("ecos", run_in_ecos)):
                for mode, record in (("bare", []), ("recorded", None)):
                    t = time.perf_counter()
                    r = fn(ssp, args.stop_time, h, record)
                    rows.setdefault(f"{label} ({mode})", []).append((time.perf_counter() - t, r["setup_s"], r["loop_s"]))
        ours_loop = statistics.median(x[2] for x in rows["ours (jacobi, records all outputs)"])
        width = max(map(len, rows))
        print(f"{'run'.ljust(width)}  process s  setup s  loop s  us/step  loop / ours")
        for label, xs in rows.items():
            total, setup, loop = (statistics.median(x[i] for x in xs) for i in range(3))
            print(f"{label.ljust(width)}  {total:9.3f}  {setup:7.3f}  {loop:6.3f}  {loop / n * 1e6:7.1f}  {loop / ours_loop:11.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
