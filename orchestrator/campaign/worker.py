"""What runs on a Dask worker: :func:`run_task` (in the worker) and :func:`execute` (in its sandbox).

A task carries its point and its files (as Dask data, so each worker fetches the bytes once);
the worker lays the files out in its cache by content hash and hands the point to its sandbox
child. The reply is a flat dict: status, message, wall time and the run's metrics.
"""
from __future__ import annotations

import shutil
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any

from .prepare import Shipment, default_cache, materialise
from .table import flatten

_local = threading.local()  # one sandbox per worker thread (a worker may run several threads)


def _sandbox():
    from .sandbox import Sandbox

    sb = getattr(_local, "sandbox", None)
    if sb is None:
        sb = _local.sandbox = Sandbox(default_cache() / "logs")
    return sb


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def run_task(point: dict, shipment: Shipment, blobs: dict[str, bytes], timeout: float, keep: bool) -> dict[str, Any]:
    """The Dask task: one point, start to finish, never raising for what the run itself does."""
    t0 = time.perf_counter()
    scenario, fmus = materialise(shipment, blobs, default_cache())
    reply = _sandbox().run({"scenario": str(scenario), "overrides": point["overrides"], "fmus": fmus, "keep": keep},
                           timeout)
    reply.setdefault("wall_time_s", time.perf_counter() - t0)
    reply["task_time_s"] = time.perf_counter() - t0
    reply["worker"] = _worker_name()
    return reply


def execute(req: dict) -> dict[str, Any]:
    """In the sandbox: run the point in a scratch folder; return the flat reply."""
    from ..errors import UavcosimError
    from . import _runner

    out = Path(tempfile.mkdtemp(prefix="uavcosim-run-"))
    try:
        try:
            data = _runner.run_point(req["scenario"], req["overrides"], req["fmus"], out)
        except UavcosimError as exc:
            return {"status": "failed", "message": str(exc)}
        except Exception as exc:  # noqa: BLE001 - an internal error is a failed row with its cause, never a dead campaign
            return {"status": "failed", "message": f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=5)}"}
        reply = {
            "status": data["status"],
            "message": data.get("message") or data.get("metrics_error", ""),
            "wall_time_s": data["wall_time_s"],
            "simulated_time_s": data["simulated_time_s"],
            "steps": data["steps"],
            "metrics": flatten(data.get("metrics") or {}),
        }
        if req.get("keep"):
            reply["files"] = {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}
        return reply
    finally:
        shutil.rmtree(out, ignore_errors=True)
