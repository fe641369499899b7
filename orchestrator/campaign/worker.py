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

# The sandboxes of this process not running a point now: a task takes one (or starts one, so each
# busy worker thread has its own) and gives it back when done. The embedded cluster's workers are
# threads of the campaign process and share this pool; a worker process of another cluster has its own.
_idle: list = []
_busy: set = set()  # the sandboxes running a point now
_idle_lock = threading.Lock()
_closing = threading.Event()  # this process's campaign is ending: abandon points, start none


def _new_sandbox():
    from .sandbox import Sandbox

    return Sandbox(default_cache() / "logs")


def start_sandboxes(n: int) -> None:
    """Have ``n`` idle sandboxes with their child started (it imports in the background while the
    campaign still prepares)."""
    _closing.clear()
    with _idle_lock:
        while len(_idle) < n:
            _idle.append(_new_sandbox())
        for sb in _idle:
            sb.start()


def abandon_running() -> None:
    """The campaign in this process is ending (Ctrl-C, a failure): kill the children of the points
    in progress and start no more, so that nothing waits for a run nobody will journal. The
    embedded cluster's workers are threads of this process: Dask's close would wait for them."""
    _closing.set()
    with _idle_lock:
        running = list(_busy)
    for sb in running:
        sb.abandon()


def stop_sandboxes() -> None:
    """Close this process's idle sandboxes: all are asked to exit, then waited for (each child's
    exit, an interpreter with numpy and FMUs loaded, takes ~50 ms: they overlap)."""
    with _idle_lock:
        closing, _idle[:] = list(_idle), []
    for sb in closing:
        sb.ask_to_exit()
    for sb in closing:
        sb.close()


def _take_sandbox():
    with _idle_lock:
        sb = _idle.pop() if _idle else _new_sandbox()
        _busy.add(sb)
        return sb


def _give_back(sb) -> None:
    with _idle_lock:
        _busy.discard(sb)
        _idle.append(sb)


def _worker_name() -> str:
    """The Dask worker's address; ``local-<name>`` for a worker of the embedded cluster (a thread of
    the campaign process, whose in-process address says nothing to a reader of the table)."""
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        return "local"
    return f"local-{w.name}" if str(w.address).startswith("inproc://") else str(w.address)


def run_task(point: dict, shipment: Shipment, blobs: dict[str, bytes], timeout: float, keep: bool) -> dict[str, Any]:
    """The Dask task: one point, start to finish, never raising for what the run itself does."""
    t0 = time.perf_counter()
    if _closing.is_set():
        return {"status": "failed", "message": "not run: the campaign was ending", "worker": _worker_name()}
    scenario, fmus = materialise(shipment, blobs, default_cache())
    sb = _take_sandbox()
    try:
        reply = sb.run({"scenario": str(scenario), "overrides": point["overrides"], "fmus": fmus, "keep": keep}, timeout)
    finally:
        _give_back(sb)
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
            data = _runner.run_point(req["scenario"], req["overrides"], req["fmus"], out, results_csv=bool(req.get("keep")))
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
