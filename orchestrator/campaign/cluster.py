"""The Dask cluster a campaign runs on: an existing one (``--scheduler``) or an embedded one,
started in the background while the client validates the points.

The embedded cluster's workers are threads of the campaign process, one per core, each running
its points in its own sandbox process (:mod:`.sandbox`): the runs, and so the parallelism, are in
the sandboxes; a worker only relays a point to its sandbox and the reply back (1 % of a core).
Worker processes in between (Dask's default) added nothing but start-up: a 2-worker campaign's
first row came 0.3 s later with them (two interpreters importing Dask) and every reply was
pickled twice (benchmarks/bench_campaign.py; docs/campaigns.md, Speed).

Why in the background: starting the cluster and the sandboxes (each a Python importing numpy,
fmpy and the run path) takes about as long as validating the points; one after the other they
were a fixed second or more of every campaign, several per cent of a 32-run campaign.
"""
from __future__ import annotations

import contextlib
import logging
import os
import socket
import threading
from urllib.parse import urlsplit

from ..errors import InputError
from .worker import abandon_running, start_sandboxes, stop_sandboxes

# The embedded cluster's workers and scheduler share the cores with the runs: Dask's defaults wake
# them often (a 100 Hz stack profiler per worker, a 50 Hz event-loop watchdog, a 10 Hz memory
# monitor), which on 2 cores cost each run about 17 % more CPU (benchmarks/bench_campaign.py).
# A campaign's tasks are long, CPU-bound and run in the sandbox child, where the profiler sees
# nothing anyway. Dask reads these when a worker or scheduler starts. An existing cluster
# (--scheduler) keeps its own configuration.
EMBEDDED_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,  # a worker that dies is a crashed row, never a silent re-run
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


# Dask's own dashboard (task stream, each worker's CPU and memory, progress: Bokeh pages served by
# the scheduler) for the embedded cluster, on this machine only; port 8787 is Dask's default (Dask
# picks another one, and says so, when it is taken). None: no dashboard.
DASHBOARD = "127.0.0.1:8787"

# Where the embedded cluster's other HTTP servers listen. Without a dashboard the scheduler still
# serves /health, /metrics and /info, and every worker does too (its own pages): Dask binds them to
# the host of the comm address, and an in-process cluster's comm (inproc://) has none, so they went
# to 0.0.0.0 and [::], readable by anyone on the network (issue 22). A free port on loopback each.
LOOPBACK_HTTP = "127.0.0.1:0"
LOOPBACK_HOSTS = ("127.0.0.1", "::1", "localhost")


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an IP address or a name) is this machine only."""
    import ipaddress

    host = host.strip("[]")
    if host in LOOPBACK_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def exposure_warning(what: str, address: str) -> str | None:
    """A warning for an address the user chose that other machines can reach (None: loopback)."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    host = parts.hostname if parts.hostname is not None else ""
    if is_loopback(host) or parts.scheme not in ("tcp", "tls", "ws", "wss", "http", "https"):
        return None
    shown = host or "every interface"
    return (f"{what} {address}: {shown} is reachable from the network; anyone who can reach it can read "
            f"{'the campaign' if what == '--scheduler' else 'the dashboard'} (use 127.0.0.1 to keep it on this machine)")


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


def connect(workers: int | None, scheduler: str | None, dashboard: str | None = DASHBOARD):
    """(client, cluster or None): an existing cluster, or an embedded one of ``workers`` threads
    (default: one per core) with Dask's dashboard at ``dashboard`` (host:port; None: none);
    :class:`ClusterStart` also starts their sandboxes."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        _probe(scheduler)
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    n = workers or default_workers()
    with dask.config.set(EMBEDDED_CLUSTER_CONFIG):
        # the scheduler's HTTP server serves the dashboard where asked, else only /health and
        # /metrics, on loopback; the workers' servers are on loopback too (LoopbackWorker)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=False, dashboard_address=dashboard,
                               scheduler_kwargs={"dashboard": dashboard is not None, "dashboard_address": dashboard or LOOPBACK_HTTP},
                               worker_class=_loopback_worker_class(), silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _loopback_worker_class():
    """Dask's Worker with its HTTP server (its /health, /metrics pages) on 127.0.0.1 when no
    address is given: LocalCluster passes ``dashboard_address=None`` with ``dashboard=False``, and
    a worker then binds every interface (see :data:`LOOPBACK_HTTP`)."""
    from distributed import Worker

    class LoopbackWorker(Worker):
        def __init__(self, *args, dashboard_address=None, **kwargs):
            super().__init__(*args, dashboard_address=dashboard_address or LOOPBACK_HTTP, **kwargs)

    return LoopbackWorker


def dashboard_link(client, cluster, dashboard: str | None = DASHBOARD) -> str | None:
    """The address of Dask's dashboard: the embedded cluster's as bound (Dask's own link names the
    machine's network address, where it does not listen), an existing scheduler's as it reports it."""
    if cluster is not None:
        if dashboard is None or cluster.scheduler.services.get("dashboard") is None:
            return None
        host = dashboard.rpartition(":")[0] or "127.0.0.1"
        return f"http://{host}:{cluster.scheduler.http_server.port}/status"
    try:
        return client.dashboard_link or None
    except (KeyError, AttributeError):  # a scheduler started without its dashboard
        return None


class ClusterStart:
    """:func:`connect` in a thread, and for an embedded cluster a sandbox per worker: :meth:`get`
    waits for it (and raises what it raised); :meth:`close` closes whatever it started, used or not."""

    def __init__(self, workers: int | None, scheduler: str | None, dashboard: str | None = DASHBOARD):
        self._embedded = scheduler is None
        self.dashboard = dashboard
        if self._embedded:
            from distributed.gc import enable_gc_diagnosis

            # from this thread, which outlives the campaign's tasks: a child dies with the thread
            # that started it (PR_SET_PDEATHSIG), and the start-up thread ends at once
            start_sandboxes(workers or default_workers())
            # Dask's scheduler and workers hook a callback into the garbage collector as they start.
            # Hooked from the start-up thread while this one is inside a full collection, it sees
            # the collection's end without its start and raises there; inside ast.parse (building
            # the FMUs) that came out as "SystemError: AST constructor recursion depth mismatch".
            # Hooked here first, their hooks only count users.
            enable_gc_diagnosis()
        self._result = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._start, args=(workers, scheduler, dashboard), name="uavcosim-cluster-start",
                                        daemon=True)
        self._thread.start()

    def _start(self, workers, scheduler, dashboard) -> None:
        try:
            self._result = connect(workers, scheduler, dashboard)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread by get()
            self._error = exc

    def get(self):
        """(client, cluster or None), once started."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        return self._result

    def dashboard_link(self) -> str | None:
        """Dask's dashboard for this cluster, once started (None: it has none)."""
        client, cluster = self.get()
        return dashboard_link(client, cluster, self.dashboard)

    def close(self) -> None:
        """Close the client, an embedded cluster and its workers' sandboxes (in this process);
        points still running are abandoned (their rows were never journaled: --resume runs them)."""
        self._thread.join()
        embedded, self._embedded = self._embedded, False  # once
        if embedded:
            abandon_running()  # before Dask's close, which waits for the workers' running tasks
        if self._result is not None:
            client, cluster = self._result
            self._result = None
            with _quiet_dask_logs() if embedded else contextlib.nullcontext():
                client.close()
                if cluster is not None:
                    cluster.close()
        if embedded:
            from distributed.gc import disable_gc_diagnosis

            stop_sandboxes()
            disable_gc_diagnosis()


@contextlib.contextmanager
def _quiet_dask_logs():
    """Dask logs the comms it finds closed while an in-process cluster shuts down (a traceback of
    CommClosedError after a Ctrl-C): noise about our own shutdown, not a problem of the campaign."""
    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(level)
