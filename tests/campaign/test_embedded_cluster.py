"""The cluster a campaign runs on (campaign/cluster.py). The embedded one: its workers run with
Dask's frequent background work turned down, each has its sandbox started before the first task,
and closing it stops them; it starts in the background while the points are validated, and a
failure there reaches the caller. A scheduler address nobody answers fails at once."""
from __future__ import annotations

import os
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


def _config_and_sandboxes():
    import dask

    from uavcosim.campaign import worker

    keys = ("distributed.worker.profile.enabled", "distributed.admin.tick.interval", "distributed.scheduler.allowed-failures")
    return {k: dask.config.get(k) for k in keys}, [sb.proc.pid for sb in worker._idle if sb.proc is not None]


def test_the_embedded_cluster_is_quiet_and_has_a_sandbox_per_worker_until_closed():
    started = cluster.ClusterStart(2, None)
    client, local = started.get()
    try:
        per_worker = client.run(_config_and_sandboxes)
    finally:
        cluster.close(client, local)
    assert len(per_worker) == 2 and len({os.getpid(), *(pid for _, (_, pids) in per_worker.items() for pid in pids)}) == 3
    for config, pids in per_worker.values():
        assert config == {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "500ms",
                          "distributed.scheduler.allowed-failures": 0}
        assert len(pids) == 1  # one thread per worker: one sandbox, started before any task
    deadline = time.monotonic() + 10
    pids = [pid for _, ps in per_worker.values() for pid in ps]
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids), "the sandboxes outlived their cluster"


def test_one_worker_runs_in_this_process_and_closing_stops_its_sandbox():
    from uavcosim.campaign import worker

    client, local = cluster.ClusterStart(1, None).get()
    try:
        ((_, pids),) = client.run(_config_and_sandboxes).values()
    finally:
        cluster.close(client, local)
    assert len(pids) == 1
    assert worker._idle == [] and not _alive(pids[0])  # closed and reaped, not left to the next campaign


def test_a_failure_to_start_reaches_the_caller_and_discard_is_quiet(monkeypatch):
    def refuse(workers, scheduler):
        raise InputError(f"--scheduler {scheduler}: cannot connect: refused")

    monkeypatch.setattr(cluster, "connect", refuse)
    started = cluster.ClusterStart(None, "tcp://127.0.0.1:9")
    with pytest.raises(InputError, match="--scheduler tcp://127.0.0.1:9: cannot connect"):
        started.get()
    started.discard()  # nothing was started: nothing to close, no error


def test_a_scheduler_address_nobody_answers_fails_at_once():
    t0 = time.monotonic()
    with pytest.raises(InputError, match=r"--scheduler tcp://127.0.0.1:9: cannot connect: .*refused"):
        cluster.connect(None, "tcp://127.0.0.1:9")  # the discard port: nothing listens
    assert time.monotonic() - t0 < 5  # not Dask's 20 s of retries
