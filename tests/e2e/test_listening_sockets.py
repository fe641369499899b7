"""Nothing listens beyond the machine unless asked (issue 22): every socket a campaign's embedded
Dask cluster (scheduler, workers, their HTTP servers with /health and /metrics, the dashboard)
and a live run's page opens is on 127.0.0.1 or ::1. The sockets are listed with psutil (installed
with distributed) for the command's process and its children while the runs go, then the command
is ended with SIGINT. The runs are the paper's fine-step NAS experiment (minutes long), so each
listing is taken while they go; nothing here waits a fixed time, only for the state it needs.
"""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from _e2e import ROOT

FINE = ROOT / "scenarios" / "paper" / "nas_nominal_fine.toml"
LOOPBACK = {"127.0.0.1", "::1"}


def listening(pid: int) -> list[tuple[int, str, int]]:
    """(pid, address, port) of every TCP socket listening in process ``pid`` and its children."""
    found = []
    procs = [psutil.Process(pid)]
    procs += procs[0].children(recursive=True)
    for proc in procs:
        try:
            found += [(proc.pid, c.laddr.ip, c.laddr.port) for c in proc.net_connections("tcp") if c.status == psutil.CONN_LISTEN]
        except psutil.NoSuchProcess:
            pass
    return found


def _start(args: list, tmp_path: Path, ready: str):
    """The CLI in a fresh process; waits until its stderr has a line with ``ready``."""
    log = open(tmp_path / "stderr", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "uavcosim.cli", *map(str, args)], cwd=ROOT, stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=log, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        log.seek(0)
        if ready in log.read():
            return proc, log
        assert proc.poll() is None, f"ended before '{ready}':\n{log.read()}"
        time.sleep(0.2)
    proc.kill()
    raise AssertionError(f"no '{ready}' within 300 s")


def _stop(proc, log) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(120)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("dashboard", [None, "none"])
def test_a_local_campaign_listens_on_loopback_only(tmp_path, dashboard):
    camp = tmp_path / "camp.toml"
    camp.write_text(f'name = "sockets"\nscenarios = ["{FINE}"]\n[grid]\n"attitude.alpha" = [250.0]\n', encoding="utf-8")
    args = ["campaign", camp, "--out", tmp_path / "out", "--workers", "2", "--no-plots"]
    if dashboard is not None:
        args += ["--dashboard", dashboard]  # else the default, 127.0.0.1:8787 (Dask takes another port if it is held)
    proc, log = _start(args, tmp_path, "on Dask; its dashboard")
    try:
        sockets = listening(proc.pid)
    finally:
        _stop(proc, log)
    # the scheduler's HTTP server (with or without its dashboard) and each worker's, at least
    assert len(sockets) >= 3, sockets
    assert {ip for _pid, ip, _port in sockets} <= LOOPBACK, sockets


def test_a_live_run_listens_on_loopback_only(tmp_path):
    proc, log = _start(["run", FINE, "--live", "0", "--out", tmp_path / "out", "--no-plots", "--quiet"], tmp_path,
                       "live view at ")
    try:
        sockets = listening(proc.pid)
    finally:
        _stop(proc, log)
    assert sockets and {ip for _pid, ip, _port in sockets} <= LOOPBACK, sockets


def test_an_address_reachable_from_the_network_is_said(tmp_path):
    """``--dashboard 0.0.0.0:PORT`` stays possible, with a warning (the same for --scheduler)."""
    from uavcosim.campaign.cluster import exposure_warning

    assert exposure_warning("--dashboard", "127.0.0.1:8787") is None
    assert exposure_warning("--dashboard", "[::1]:8787") is None
    assert exposure_warning("--scheduler", "tcp://localhost:8786") is None
    said = exposure_warning("--dashboard", "0.0.0.0:8787")
    assert said and "reachable from the network" in said and "0.0.0.0" in said
    said = exposure_warning("--scheduler", "tcp://10.0.0.5:8786")
    assert said and "reachable from the network" in said and "10.0.0.5" in said
    assert "every interface" in exposure_warning("--dashboard", ":8787")


def test_the_campaign_command_says_so_before_it_starts(monkeypatch, capsys):
    """The warning comes from `uavcosim campaign` itself (the cluster is not started here)."""
    from uavcosim.campaign import engine
    from uavcosim.cli import main

    asked = {}
    monkeypatch.setattr(engine, "run_campaign", lambda *a, **kw: asked.update(kw))
    assert main(["campaign", "c.toml", "--dashboard", "0.0.0.0:8787", "--quiet"]) == 0
    assert asked["dashboard"] == "0.0.0.0:8787"  # served as asked
    assert "warning: --dashboard 0.0.0.0:8787: 0.0.0.0 is reachable from the network" in capsys.readouterr().err
    assert main(["campaign", "c.toml", "--quiet"]) == 0
    assert "reachable" not in capsys.readouterr().err  # the default, 127.0.0.1:8787
