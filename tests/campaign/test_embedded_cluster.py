"""The cluster a campaign runs on (campaign/cluster.py). The embedded one: its workers run with
Dask's frequent background work turned down, each has its sandbox started before the first task,
and closing it stops them; it starts in the background while the points are validated, and a
failure there reaches the caller. A scheduler address nobody answers fails at once."""
from __future__ import annotations

import os
import threading
import time

import pytest

from uavcosim.campaign import cluster
from uavcosim.errors import InputError


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie is gone, only not yet reaped
    except FileNotFoundError:
        return False


def test_the_embedded_cluster_is_quiet_and_has_a_sandbox_per_worker_until_closed():
    """Its workers are threads of this process (the runs are in the sandboxes): one sandbox process
    each, started with the cluster; Dask's frequent background work is turned down; closing the
    cluster stops the sandboxes."""
    from distributed import Worker

    from uavcosim.campaign import worker

    started = cluster.ClusterStart(2, None)
    client, local = started.get()
    try:
        workers = list(local.workers.values())
        pids = [sb.proc.pid for sb in worker._idle if sb.proc is not None]
        seen = {
            "in this process": all(isinstance(w, Worker) for w in workers),  # objects here, not Nannies of processes
            "profiler": any("profile" in w.periodic_callbacks for w in workers),
            "tick (s)": {w._tick_interval for w in [*workers, local.scheduler]},
            "allowed-failures": local.scheduler.allowed_failures,
        }
    finally:
        started.close()
    assert len(workers) == 2 and len(set(pids)) == 2 and os.getpid() not in pids
    assert seen == {"in this process": True, "profiler": False, "tick (s)": {0.5}, "allowed-failures": 0}
    assert worker._idle == []
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), "the sandboxes outlived their cluster"


def test_the_sandboxes_started_with_the_cluster_are_the_ones_that_run_the_points(tmp_path):
    """Started from the campaign's own thread (a child dies with the thread that started it, and the
    start-up thread ends at once): the first tasks find them alive and use them."""
    from uavcosim.campaign import worker

    started = cluster.ClusterStart(2, None)
    client, local = started.get()
    try:
        time.sleep(0.5)  # the start-up thread has long ended
        ready = sorted(sb.proc.pid for sb in worker._idle)
        assert all(_alive(p) for p in ready)
        used = client.gather(client.map(_sandbox_pid, range(2), pure=False, workers=list(local.workers)))
        names = {client.submit(worker._worker_name, workers=[a], pure=False).result() for a in local.scheduler.workers}
    finally:
        started.close()
    assert set(used) <= set(ready) and used
    assert names == {"local-0", "local-1"}  # the rows' worker column: not the in-process address


def _sandbox_pid(_):
    from uavcosim.campaign import worker

    sb = worker._take_sandbox()
    try:
        time.sleep(0.3)  # both workers busy at once: each takes its own
        return sb.proc.pid if sb.proc is not None else None
    finally:
        worker._give_back(sb)


def test_a_failure_to_start_reaches_the_caller_and_close_is_quiet(monkeypatch):
    def refuse(workers, scheduler, dashboard):
        raise InputError(f"--scheduler {scheduler}: cannot connect: refused")

    monkeypatch.setattr(cluster, "connect", refuse)
    started = cluster.ClusterStart(None, "tcp://127.0.0.1:9")
    with pytest.raises(InputError, match="--scheduler tcp://127.0.0.1:9: cannot connect"):
        started.get()
    started.close()  # nothing was started: nothing to close, no error


def test_an_embedded_cluster_that_fails_to_start_leaves_no_sandbox_behind(monkeypatch):
    from uavcosim.campaign import worker

    def fail(workers, scheduler, dashboard):
        raise OSError("no ports left")

    monkeypatch.setattr(cluster, "connect", fail)
    started = cluster.ClusterStart(2, None)
    pids = [sb.proc.pid for sb in worker._idle]
    with pytest.raises(OSError, match="no ports left"):
        started.get()
    started.close()
    assert len(pids) == 2 and worker._idle == []


def test_dasks_gc_hook_is_in_place_before_the_cluster_starts_in_its_thread(monkeypatch):
    """Dask's scheduler and workers each hook a callback into the garbage collector as they start;
    hooked from the start-up thread while the campaign's thread is inside a full collection, it
    raised in the collector (in ast.parse: "SystemError: AST constructor recursion depth
    mismatch"). The campaign's thread hooks it first, so theirs only count users."""
    import gc

    import distributed.gc as dgc

    release = threading.Event()
    real = cluster.connect
    monkeypatch.setattr(cluster, "connect", lambda w, s, d: (release.wait(10), real(w, s, d))[1])
    started = cluster.ClusterStart(1, None)
    try:
        hooked_first = dgc._gc_diagnosis._gc_callback in gc.callbacks  # the cluster has not started yet
    finally:
        release.set()
        started.get()
        started.close()
    assert hooked_first and dgc._gc_diagnosis._gc_callback not in gc.callbacks


def test_a_scheduler_address_nobody_answers_fails_at_once():
    t0 = time.monotonic()
    with pytest.raises(InputError, match=r"--scheduler tcp://127.0.0.1:9: cannot connect: .*refused"):
        cluster.connect(None, "tcp://127.0.0.1:9")  # the discard port: nothing listens
    assert time.monotonic() - t0 < 5  # not Dask's 20 s of retries


def test_the_embedded_cluster_serves_dasks_dashboard_on_this_machine_only_and_names_its_address():
    """Dask's own dashboard (Bokeh pages of the scheduler): at the address the campaign prints, on
    127.0.0.1, its scripts from the scheduler itself; ``None`` starts none."""
    import re
    import urllib.request

    started = cluster.ClusterStart(1, None, "127.0.0.1:0")
    try:
        link = started.dashboard_link()
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/status", link), link
        html = urllib.request.urlopen(link, timeout=60).read().decode()
        scripts = re.findall(r'<script[^>]*src="([^"]+)"', html)
        assert scripts and not [s for s in scripts if re.match(r"(https?:)?//", s)], scripts
    finally:
        started.close()
    started = cluster.ClusterStart(1, None, None)
    try:
        assert started.dashboard_link() is None
    finally:
        started.close()
