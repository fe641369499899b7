"""Run an SSP package in libcosim or Ecos for tests and benchmarks (not a product dependency).

Each run is a subprocess (``_engine_runner.py``): libcosim can abort the whole process when an
FMU fails to initialise and Ecos ignores FMU errors, so neither may run inside pytest itself.
Install with ``pip install .[external]`` (libcosimpy 0.0.6, ecospy 0.7.2); Ecos also needs
``libtbb.so.12`` (``apt-get install -y libtbb12``).
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

RUNNER = Path(__file__).resolve().with_name("_engine_runner.py")

#: plant outputs compared between engines, and the attitude torques
PLANT_STATE = ["plant." + v for v in ("x", "y", "z", "phi", "theta", "psi", "p", "q", "r")]
TORQUES = ["attitude.tau_p", "attitude.tau_q", "attitude.tau_r"]
DEFAULT_RECORD = PLANT_STATE + TORQUES


class EngineError(RuntimeError):
    """The engine run failed or crashed; the message holds the runner's stderr."""


def run_engine(engine: str, ssp_path, stop_time: float, step: float, record=None, timeout: float = 600) -> dict:
    """Run ``ssp_path`` for ``stop_time`` s with macro step ``step``; return name -> list of values.

    ``record``: ``"comp.var"`` names (default: plant state and torques); each list has one value
    per macro step, read after the step (``result["time"]`` holds t_1 .. t_N). With ``record=[]``
    all steps are one engine call and only the timings are returned. Also in the result:
    ``setup_s`` (loading and instantiating), ``loop_s`` (stepping), ``steps``, ``final_time``.
    """
    req = {"engine": engine, "ssp": str(Path(ssp_path).resolve()), "stop_time": float(stop_time),
           "step": float(step), "record": list(DEFAULT_RECORD if record is None else record),
           "parameter_set": "initial"}
    with tempfile.TemporaryDirectory(prefix=f"uavcosim-{engine}-") as d:
        rq, rs = Path(d) / "request.json", Path(d) / "result.json"
        rq.write_text(json.dumps(req))
        proc = subprocess.run([sys.executable, str(RUNNER), str(rq), str(rs)], capture_output=True, text=True,
                              timeout=timeout, cwd=d)
        if proc.returncode != 0 or not rs.is_file():
            tail = "\n".join((proc.stderr or proc.stdout or "").strip().splitlines()[-30:])
            raise EngineError(f"{engine} run of {ssp_path} failed (exit code {proc.returncode}):\n{tail}")
        return json.loads(rs.read_text())


def run_in_libcosim(ssp_path, stop_time: float, step: float, record=None, timeout: float = 600) -> dict:
    """:func:`run_engine` with libcosim (libcosimpy 0.0.6): integer-nanosecond time."""
    return run_engine("libcosim", ssp_path, stop_time, step, record, timeout)


def run_in_ecos(ssp_path, stop_time: float, step: float, record=None, timeout: float = 600) -> dict:
    """:func:`run_engine` with Ecos (ecospy 0.7.2): time accumulated in floating point."""
    return run_engine("ecos", ssp_path, stop_time, step, record, timeout)
