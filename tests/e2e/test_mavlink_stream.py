"""The MAVLink stream of a real flight (the paper's NAS run, paced), received with pymavlink on
127.0.0.1 while `uavcosim run --realtime --mavlink` goes, decoded and compared with results.csv
at the same times: positions, velocities, attitudes, rates and estimates, to float32 rounding.
MAVProxy, a ground station, on the same stream: its telemetry log holds the same values."""
import math
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from _e2e import ROOT, uavcosim
from pymavlink import mavutil

SCENARIO = ROOT / "scenarios" / "paper" / "nas_nominal.toml"


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Receiver(threading.Thread):
    """pymavlink's own UDP listener (what a ground station opens), collecting every message."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
        # room for a few seconds of the stream: this thread competes for a CPU with the run it listens to
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.messages, self.done = [], threading.Event()

    def run(self):
        while not self.done.is_set():
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() != "BAD_DATA":
                self.messages.append(m)

    def stop(self):
        self.done.set()
        self.join(5)
        self.conn.close()

    def of(self, kind: str) -> list:
        return [m for m in self.messages if m.get_type() == kind]


def f32(x) -> float:
    return float(np.float32(x))


def results(out: Path):
    """results.csv: {time in ms: row}, {column: index}."""
    cols = (out / "results.csv").read_text().splitlines()[0].split(",")
    data = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    return {round(1000 * t): row for t, row in zip(data[:, 0], data)}, {name: i for i, name in enumerate(cols)}


def assert_pose_matches(att: list, pos: list, out: Path, expected_ms: list[int]) -> None:
    """ATTITUDE and LOCAL_POSITION_NED messages equal results.csv's plant outputs at their times, in NED/FRD, to float32."""
    row_at, c = results(out)
    assert [m.time_boot_ms for m in att] == expected_ms and [m.time_boot_ms for m in pos] == expected_ms
    moved = 0
    for a, p in zip(att, pos):
        row = row_at[a.time_boot_ms]
        v = {n: row[c[f"plant.{n}"]] for n in ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")}
        assert (p.x, p.y, p.z) == (f32(v["x"]), f32(-v["y"]), f32(-v["z"])), a.time_boot_ms
        assert (p.vx, p.vy, p.vz) == (f32(v["vx"]), f32(-v["vy"]), f32(-v["vz"]))
        yaw = (-v["psi"] + math.pi) % (2 * math.pi) - math.pi
        assert (a.roll, a.pitch, a.yaw) == (f32(v["phi"]), f32(-v["theta"]), f32(yaw))
        assert (a.rollspeed, a.pitchspeed, a.yawspeed) == (f32(v["p"]), f32(-v["q"]), f32(-v["r"]))
        moved += p.z < -0.01  # climbing: up is negative z in NED
    assert moved > len(expected_ms) // 2  # the first move is 1 m up: the comparison saw a vehicle that flies


EXPECTED_MS = list(range(0, 2001, 20))  # 50 Hz of simulated time: every 4th 5 ms row, t = 0 .. 2 s
RUN = ("run", SCENARIO, "--stop-time", "2", "--realtime", "4", "--set", "mavlink.rate_hz=50", "--no-plots")


def test_stream_equals_results_csv(tmp_path):
    port = free_udp_port()
    rx = Receiver(port)
    rx.start()
    try:
        proc = uavcosim(*RUN, "--mavlink", f"udpout:127.0.0.1:{port}", "--out", tmp_path)
    finally:
        rx.stop()
    assert proc.returncode == 0, proc.stderr
    assert "mavlink    udpout:127.0.0.1" in proc.stdout and "realtime   x4: 401 steps released" in proc.stdout
    assert_pose_matches(rx.of("ATTITUDE"), rx.of("LOCAL_POSITION_NED"), tmp_path, EXPECTED_MS)
    row_at, c = results(tmp_path)
    est = rx.of("NAMED_VALUE_FLOAT")
    assert {m.name for m in est} == {"I_R_hat", "k_r_hat", "delta_hat"}
    for m in est:
        assert m.value == f32(row_at[m.time_boot_ms][c[f"attitude.{m.name}"]]), (m.name, m.time_boot_ms)
    assert len(est) == 3 * len(EXPECTED_MS)

    beats = rx.of("HEARTBEAT")
    assert beats and all(b.type == mavutil.mavlink.MAV_TYPE_QUADROTOR and b.get_srcSystem() == 1 for b in beats)
    # 0.5 s of wall time at x4: the first heartbeat at the start, at most one more per wall second
    assert 1 <= len(beats) <= 3


def mavproxy() -> str:
    exe = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent)) or shutil.which("mavproxy.py")
    if exe is None:  # a third-party ground station, not ours: optional (pip install -e '.[groundstation]')
        pytest.skip("MAVProxy is not installed (pip install -e '.[groundstation]', or pip install --no-deps mavproxy pyserial)")
    return exe


def test_mavproxy_receives_the_stream(tmp_path):
    """MAVProxy listens as a ground station (docs/live.md), detects the vehicle, sees it armed, and
    logs what it received: the same values as results.csv."""
    port, tlog = free_udp_port(), tmp_path / "gs" / "flight.tlog"
    tlog.parent.mkdir()
    gs = subprocess.Popen([mavproxy(), f"--master=udpin:127.0.0.1:{port}", f"--logfile={tlog}", "--daemon", "--non-interactive"],
                          cwd=tlog.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(gs.stdout), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 60
        while not any("Waiting for heartbeat" in x for x in lines) and time.monotonic() < deadline:
            time.sleep(0.1)
        # at x1 and 25 Hz (125 messages a wall second): MAVProxy, a Python program on a loaded machine,
        # reads them all; at x4 and 50 Hz its socket buffer overflowed here and it lost some (UDP)
        proc = uavcosim(*RUN[:4], "--realtime", "1", "--no-plots", "--mavlink", f"udpout:127.0.0.1:{port}", "--out", tmp_path / "run")
        size = -1
        while (not any("ARMED" in x for x in lines) or tlog.stat().st_size != size) and time.monotonic() < deadline:
            size = tlog.stat().st_size if tlog.exists() else -1
            time.sleep(0.5)  # until MAVProxy has logged everything it received
    finally:
        gs.terminate()
        gs.wait(30)
        reader.join(5)
    assert proc.returncode == 0, proc.stderr
    said = "".join(lines)
    assert "Detected vehicle 1:1" in said and "ARMED" in said, said
    log = mavutil.mavlink_connection(str(tlog))
    got: dict[str, list] = {"ATTITUDE": [], "LOCAL_POSITION_NED": []}
    while (m := log.recv_match(type=list(got))) is not None:
        if m.get_srcSystem() == 1:  # ours, not what MAVProxy itself sent
            got[m.get_type()].append(m)
    assert_pose_matches(got["ATTITUDE"], got["LOCAL_POSITION_NED"], tmp_path / "run", list(range(0, 2001, 40)))
