"""Each FMU runs its own bundled code, in one process with any other FMUs and builds, and keeps
running when another FMU's extraction folder is deleted (as fmpy.simulate_fmu does)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from uavcosim_fmus import build

# Runs in a fresh interpreter: the test session has already imported uavcosim_fmus and pythonfmu.
SCRIPT = textwrap.dedent("""
    import json, sys
    import fmpy
    built, modified = json.loads(sys.argv[1]), sys.argv[2]
    for ident, path in built.items():  # every FMU in turn; each run deletes its extraction folder
        fmpy.simulate_fmu(path, stop_time=0.1, output_interval=0.005)

    def thrust(path):
        return float(fmpy.simulate_fmu(path, stop_time=0.05, output_interval=0.005, output=["thrust"])["thrust"][-1])

    print(json.dumps({"original": thrust(built["PositionPD"]), "modified": thrust(modified),
                      "original again": thrust(built["PositionPD"]),
                      "shared": sorted(m for m in sys.modules if m.split(".")[0] in ("uavcosim_fmus", "pythonfmu"))}))
""")


def test_every_fmu_then_a_modified_build_each_run_their_own_code(built_fmus, modified_pd_fmu):
    original, modified = (build.read_build_info(p)["package"] for p in (built_fmus["PositionPD"], modified_pd_fmu))
    assert original != modified  # same model identifier, different build -> different package
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps({k: str(v) for k, v in built_fmus.items()}),
                           str(modified_pd_fmu)], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.splitlines()[-1])
    hover = 0.063 * 9.8  # m g: PositionPD's thrust with every input at 0
    assert abs(got["original"] - hover) < 1e-12 and abs(got["original again"] - hover) < 1e-12, got
    assert abs(got["modified"] - (hover + 0.001)) < 1e-12, got
    assert got["shared"] == [], got  # nothing under a name another FMU could own
