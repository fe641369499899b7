"""A campaign on an existing Dask cluster: a real ``dask scheduler`` and two ``dask worker`` processes,
each in an empty folder, reached with --scheduler over loopback. The scenario and FMU files travel
with the tasks; nothing of the repository is on the workers' paths."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from campaign_helpers import REPO, uavcosim

DASK = shutil.which("dask")


def _start(args: list[str], cwd: Path, env: dict) -> subprocess.Popen:
    log = open(cwd / "log.txt", "wb")  # noqa: SIM115 - owned by the process for its lifetime
    return subprocess.Popen([DASK, *args], cwd=cwd, stdout=log, stderr=subprocess.STDOUT, env=env)


@pytest.fixture
def cluster(tmp_path):
    """(scheduler address, [worker folders]); every process is stopped by its pid afterwards."""
    assert DASK, "the `dask` command (package distributed) is not installed"
    procs: list[subprocess.Popen] = []
    sched_dir = tmp_path / "scheduler"
    sched_dir.mkdir()
    sfile = sched_dir / "scheduler.json"
    env = {k: v for k, v in os.environ.items() if k not in ("UAVCOSIM_FMU_DIR", "UAVCOSIM_CAMPAIGN_CACHE")}
    try:
        procs.append(_start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                             "--scheduler-file", str(sfile)], sched_dir, env))
        folders = []
        for i in range(2):
            d = tmp_path / f"worker{i}"
            d.mkdir()
            folders.append(d)
            # each worker's cache inside its own empty folder, so the test can see what travelled
            wenv = {**env, "UAVCOSIM_CAMPAIGN_CACHE": str(d / "cache")}
            procs.append(_start(["worker", "--scheduler-file", str(sfile), "--host", "127.0.0.1", "--nthreads", "1",
                                 "--no-dashboard", "--name", f"w{i}", "--local-directory", str(d / "dask")], d, wenv))
        deadline = time.monotonic() + 60
        while not sfile.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, folders
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_campaign_on_an_existing_cluster_via_scheduler(cluster, write_campaign, crashy_scenario, tmp_path):
    address, folders = cluster
    camp = write_campaign(f"""
        name = "on_cluster"
        scenarios = ["{crashy_scenario}", "{REPO / 'scenarios/paper/nas_nominal.toml'}"]
        [grid]
        "simulation.stop_time" = [0.5, 1.0]
        """)
    client_dir = tmp_path / "client"
    client_dir.mkdir()
    proc = uavcosim("campaign", camp, "--scheduler", address, "--out", client_dir / "out", "--fmu-dir", REPO / "build/fmus",
                    "--no-plots", cwd=client_dir)
    assert proc.returncode == 0, proc.stderr
    rows = pq.read_table(client_dir / "out" / "runs.parquet").to_pylist()
    assert len(rows) == 4 and all(r["status"] == "complete" for r in rows), [r["message"] for r in rows]
    assert {r["scenario"] for r in rows} == {"crashy", "nas_nominal"}
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)
    # the FMUs travelled: whichever worker ran a nas_nominal point holds its components, by content hash
    shipped = {p.name for d in folders for p in (d / "cache" / "fmus").glob("*/*.fmu")}
    assert {"Crashy.fmu", "QuadrotorPlant.fmu", "AttitudeNAS.fmu", "PositionPD.fmu", "ReferenceTrajectory.fmu"} <= shipped
    assert any(list((d / "cache" / "trees").rglob("base.toml")) for d in folders)  # the scenario travelled with its base
    assert not any((d / "build").exists() or (d / "scenarios").exists() for d in folders)
