"""The Dask cluster a campaign runs on: an existing one (``--scheduler``) or an embedded one,
started in the background while the client validates the points.

Why in the background: starting the embedded cluster (worker processes importing Dask and
uavcosim) and each worker's sandbox child (a Python importing numpy and fmpy) takes about as long
as validating the points; one after the other they were a fixed second or more of every campaign
(benchmarks/bench_campaign.py), which on a 32-run campaign with 2 workers is several per cent.
"""
from __future__ import annotations

import logging
import os
import socket
import threading
from urllib.parse import urlsplit

from ..errors import InputError

# The embedded cluster's workers and scheduler share the cores with the runs: Dask's defaults wake
# them often (a 100 Hz stack profiler per worker, a 50 Hz event-loop watchdog, a 10 Hz memory
# monitor), which on 2 cores cost each run about 17 % more CPU (benchmarks/bench_campaign.py).
# A campaign's tasks are long, CPU-bound and run in the sandbox child, where the profiler sees
# nothing anyway. An existing cluster (--scheduler) keeps its own configuration.
EMBEDDED_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,  # a worker that dies is a crashed row, never a silent re-run
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
    # worker.dask_setup: each worker starts its sandbox as it starts, before it registers
    "distributed.worker.preload": ["uavcosim.campaign.worker"],
}


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _probe(address: str) -> None:
    """A TCP scheduler address nobody answers fails now: Dask's client retries a refused or
    unresolvable address until its whole timeout (20 s) before it says so."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls") or not parts.hostname or not parts.port:
        return  # another transport (inproc, ucx, ws): left to Dask
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=5).close()
    except OSError as exc:
        raise InputError(f"--scheduler {address}: cannot connect: {exc}") from None


def connect(workers: int | None, scheduler: str | None):
    """(client, cluster or None): an existing cluster, or an embedded one whose workers have their
    sandboxes started (:func:`uavcosim.campaign.worker.dask_setup`)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        _probe(scheduler)
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    n = workers or default_workers()
    with dask.config.set(EMBEDDED_CLUSTER_CONFIG):  # the nannies pass it on to the worker processes
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=n > 1, dashboard_address=None,
                               silence_logs=logging.ERROR)
    return Client(cluster), cluster


class ClusterStart:
    """:func:`connect` in a thread: :meth:`get` waits for it (and raises what it raised);
    :meth:`discard` closes what it started when the campaign ends before using it."""

    def __init__(self, workers: int | None, scheduler: str | None):
        self._result = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._start, args=(workers, scheduler), name="uavcosim-cluster-start",
                                        daemon=True)
        self._thread.start()

    def _start(self, workers, scheduler) -> None:
        try:
            self._result = connect(workers, scheduler)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread by get()
            self._error = exc

    def get(self):
        """(client, cluster or None), once started."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result

    def discard(self) -> None:
        self._thread.join()
        if self._result is not None:
            client, cluster = self._result
            self._result = None
            close(client, cluster)


def close(client, cluster) -> None:
    """Close the client, and an embedded cluster with the sandboxes of its workers."""
    from .worker import stop_sandboxes

    if cluster is not None:
        try:
            client.run(stop_sandboxes)  # a worker in this process (workers = 1) would keep them
        except Exception:  # noqa: BLE001 - a broken cluster: its workers' sandboxes die with them
            pass
    client.close()
    if cluster is not None:
        cluster.close()
