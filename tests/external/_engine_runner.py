"""Run an SSP package in libcosim (libcosimpy) or Ecos (ecospy) and write what was recorded as JSON.

Executed as a subprocess by engines.py, so that an engine crash (libcosim can abort the process
when an FMU fails to initialise) cannot take the caller down::

    python _engine_runner.py REQUEST.json RESULT.json

REQUEST: {"engine": "libcosim"|"ecos", "ssp": path, "stop_time": s, "step": s,
          "record": ["comp.var", ...], "parameter_set": "initial"}
RESULT:  {"time": [...], "comp.var": [...], ..., "setup_s": s, "loop_s": s, "steps": n}
Row j (0-based) is read after macro step j+1, at t_{j+1}: a plant output in row j is the plant
state at t_{j+1}; a feedthrough output (a torque) in row j was computed in step j (from the
inputs at t_j). (libcosim initialises inside its first step() call, so there is no row for t0.)
With an empty record list the run is one engine call for all steps (for timing).
"""
from __future__ import annotations

import json
import os
import stat
import sys
import time
from importlib.util import find_spec
from pathlib import Path


def _fix_ecospy_exec_bits() -> None:
    # ecospy 0.7.2's wheel ships binaries/proxyfmu and binaries/ecos without the executable bit;
    # they are needed for out-of-process ("proxyfmu://") models. Set it if we may; in-process
    # runs (what we use) work either way.
    spec = find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        return
    for d in spec.submodule_search_locations:
        for name in ("proxyfmu", "ecos"):
            p = Path(d) / "binaries" / name
            try:
                mode = p.stat().st_mode
                if not mode & stat.S_IXUSR:
                    p.chmod(mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
            except OSError:
                pass


def run_libcosim(req: dict) -> dict:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import get_last_error_message

    log_output_level(CosimLogLevel.WARNING)
    t_setup = time.perf_counter()
    step_ns = int(round(req["step"] * 1e9))
    ex = CosimExecution.from_ssp_file(req["ssp"], step_size=step_ns)
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {}
    for name in req["record"]:
        comp, var = name.split(".", 1)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(slaves[comp])}
        refs[name] = (slaves[comp], vr[var])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    n = int(round(req["stop_time"] / req["step"]))  # DefaultExperiment startTime is 0 for our exports
    out: dict = {"time": []}
    for name in req["record"]:
        out[name] = []

    def sample():
        out["time"].append(ex.status().current_time / 1e9)
        for name, (i, vr) in refs.items():
            out[name].append(obs.last_real_values(i, [vr])[0])

    t0 = time.perf_counter()
    if not req["record"]:
        if not ex.step(n):
            raise RuntimeError(f"libcosim step failed: {get_last_error_message()}")
        out["time"].append(ex.status().current_time / 1e9)
    else:
        for k in range(n):  # libcosim initialises in the first step() call
            if not ex.step():
                raise RuntimeError(f"libcosim step {k} failed: {get_last_error_message()}")
            sample()
    loop = time.perf_counter() - t0
    out.update(setup_s=t0 - t_setup, loop_s=loop, steps=n, final_time=ex.status().current_time / 1e9)
    return out


def run_ecos(req: dict) -> dict:
    _fix_ecospy_exec_bits()
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    t_setup = time.perf_counter()
    # Ecos needs the step passed explicitly (it ignores the SSD's base step) and applies SSP
    # parameter sets only when init() names them.
    sim = EcosSimulation(ssp_path=req["ssp"], step_size=req["step"])
    if not sim.init(parameter_set=req.get("parameter_set", "initial")):
        raise RuntimeError(f"Ecos init failed: {EcosLib.get_last_error()}")
    ids = {name: "::".join(name.split(".", 1)) for name in req["record"]}
    n = int(round(req["stop_time"] / req["step"]))
    out: dict = {"time": []}
    for name in req["record"]:
        out[name] = []

    def sample(t):
        out["time"].append(t)
        for name, ident in ids.items():
            out[name].append(sim.get_real(ident))

    t0 = time.perf_counter()
    if not req["record"]:
        out["time"].append(sim.step(n))
    else:
        for _ in range(n):
            sample(sim.step())
    loop = time.perf_counter() - t0
    out.update(setup_s=t0 - t_setup, loop_s=loop, steps=n, final_time=sim.get_time())
    sim.terminate()
    sim.free()
    return out


def main() -> int:
    req = json.loads(Path(sys.argv[1]).read_text())
    result = {"libcosim": run_libcosim, "ecos": run_ecos}[req["engine"]](req)
    Path(sys.argv[2]).write_text(json.dumps(result))
    sys.stdout.flush()
    os._exit(0)  # skip interpreter teardown with FMUs still loaded by the engine


if __name__ == "__main__":
    sys.exit(main())
