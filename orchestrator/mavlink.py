"""MAVLink telemetry of a run to a ground station (QGroundControl, MAVProxy, ...): ``run --mavlink
udpout:HOST:PORT`` or ``[mavlink]`` (docs/live.md, docs/scenario-format.md).

Messages (MAVLink 2, pymavlink's ``common`` dialect), each row's at its simulated time
(``time_boot_ms`` = t in ms):

* HEARTBEAT once a wall-clock second (and at the start): MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC,
  MAV_STATE_ACTIVE, armed; a ground station drops a link without one for a few wall seconds,
  whatever the simulated rate;
* ATTITUDE (roll, pitch, yaw, and the body rates) and LOCAL_POSITION_NED (position, velocity)
  from the pose signals, converted from our frame to MAVLink's (:func:`flu_to_ned`);
* NAMED_VALUE_FLOAT for each estimate (name at most 10 characters).

Rows are sent every ``every`` macro steps (``max(1, round(1 / (rate_hz h)))``: rate_hz is per
simulated second, so an unpaced run sends faster in wall time); the hook is called only at those
rows, right after each is recorded (engine/ticks.py), so the values are results.csv's row at the
same time. Sending never slows or breaks the run: the socket does not block, and a send that
fails (no route, buffer full, ...) is counted; the run reports the count and the first error
once, as a warning, at its end.
"""
from __future__ import annotations

import math
import socket
import time as _time
from typing import Any

import numpy as np

from .model import MAVLINK_NAME_LEN, POSE_FIELDS, MavlinkSpec

HEARTBEAT_S = 1.0  # wall-clock seconds between HEARTBEATs
ESTIMATE_SUFFIX = "_hat"  # default estimates: every output named like the paper's I_R_hat, k_r_hat, delta_hat


def wrap_pi(a: float) -> float:
    """An angle (rad) in [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def flu_to_ned(x, y, z, vx, vy, vz, phi, theta, psi, p, q, r) -> tuple[float, ...]:
    """Our pose (world x forward, y left, z up; body x forward, y left, z up (FLU); ZYX Euler angles;
    SI: m, m/s, rad, rad/s) in MAVLink's frames (world north-east-down, body forward-right-down).

    Both frames are ours turned half a turn about x: T = diag(1, -1, -1) in the world and in the
    body, so R_ned = T R T = Rz(-psi) Ry(-theta) Rx(phi) (T Rz(a) T = Rz(-a), T Ry(a) T = Ry(-a),
    T Rx(a) T = Rx(a)): roll is the same, pitch and yaw change sign; vectors (position, velocity,
    body rates) keep x and negate y and z. Yaw is wrapped into [-pi, pi) as ATTITUDE expects.
    North is our x: the scenario's x axis is taken as pointing north."""
    return (x, -y, -z, vx, -vy, -vz, phi, -theta, wrap_pi(-psi), p, -q, -r)


def default_estimates(outputs: dict[str, list[str]]) -> tuple[dict[str, str], list[str]]:
    """The estimates sent when ``[mavlink] estimates`` is not given: every output named ``*_hat``
    (``outputs``: component -> its output names), named by the variable. Returns (name -> comp.var,
    warnings about those left out: a name longer than 10 characters, or the same name twice)."""
    found: dict[str, list[str]] = {}
    for comp, names in outputs.items():
        for n in names:
            if n.endswith(ESTIMATE_SUFFIX):
                found.setdefault(n, []).append(f"{comp}.{n}")
    chosen, warnings = {}, []
    for name, refs in found.items():
        if len(refs) > 1:
            warnings.append(f"[mavlink] estimates: {', '.join(refs)} would all be sent as '{name}'; none is sent "
                            "(name them in [mavlink] estimates = {{ NAME = \"comp.var\" }})")
        elif len(name) > MAVLINK_NAME_LEN or not name.isascii():
            warnings.append(f"[mavlink] estimates: '{refs[0]}' is not sent: a NAMED_VALUE_FLOAT name has at most "
                            f"{MAVLINK_NAME_LEN} ASCII characters (name it in [mavlink] estimates)")
        else:
            chosen[name] = refs[0]
    return chosen, warnings


def estimates_of(system, spec: MavlinkSpec) -> tuple[dict[str, str], list[str]]:
    """The estimates a run sends (the scenario's, or :func:`default_estimates`), and warnings."""
    if spec.estimates is not None:
        return dict(spec.estimates), []
    outputs = {name: [v.role for v in cm.by_causality("output")] for name, cm in system.components.items()}
    return default_estimates(outputs)


class UdpOut:
    """A non-blocking UDP socket as the file pymavlink writes to: a send that fails is counted, never raised."""

    def __init__(self, host: str, port: int, sock: socket.socket | None = None):
        self.failures = 0
        self.first_failure: str | None = None
        self.sent = 0
        self.addr: tuple | None = None
        self.sock = sock
        try:
            family, _, _, _, self.addr = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
        except OSError as exc:  # an unknown host: nothing can be sent; the run goes on
            self.first_failure = f"cannot resolve {host!r}: {exc}"
            return
        if self.sock is None:
            self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.setblocking(False)

    def write(self, buf: bytes) -> None:
        if self.addr is None:
            self.failures += 1
            return
        try:
            self.sock.sendto(buf, self.addr)
            self.sent += 1
        except OSError as exc:  # BlockingIOError (buffer full), no route, ...: counted, the run goes on
            self.failures += 1
            if self.first_failure is None:
                self.first_failure = f"{type(exc).__name__}: {exc}"

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()


class MavlinkHook:
    """The step hook (engine/ticks.py) that sends a row every ``every`` macro steps."""

    block = "mavlink"
    last_row = False  # rows on its own grid only

    def __init__(self, system, layout, sig, spec: MavlinkSpec, *, out: UdpOut | None = None, clock=_time.monotonic):
        from pymavlink.dialects.v20 import common as mavlink2  # imported only when telemetry is on (0.2 s)

        self.m = mavlink2
        self.spec = spec
        self.sig = sig
        self.out = out if out is not None else UdpOut(spec.host, spec.port)
        self.mav = mavlink2.MAVLink(self.out, srcSystem=spec.system_id, srcComponent=mavlink2.MAV_COMP_ID_AUTOPILOT1)
        self.pose_idx = np.array([_slot(system, layout, spec.pose[f]) for f in POSE_FIELDS], dtype=np.intp)
        est, _ = estimates_of(system, spec)  # the warnings about those left out: uavcosim.system's check
        self.estimates = [(name.encode("ascii"), _slot(system, layout, ref)) for name, ref in est.items()]
        h = system.scenario.step
        self.every = max(1, round(1.0 / (spec.rate_hz * h)))
        self.rate_hz = 1.0 / (self.every * h)
        self.clock = clock
        self.last_heartbeat: float | None = None
        self.rows = self.heartbeats = 0

    def first(self, k0: int) -> int:
        return -(-k0 // self.every) * self.every  # the first multiple of `every` >= k0: rows on the t0 + n every h grid

    def at(self, k: int, t: float) -> int:
        now = self.clock()
        if self.last_heartbeat is None or now - self.last_heartbeat >= HEARTBEAT_S:
            self.heartbeat()
            self.last_heartbeat = now
        sig, mav, m = self.sig, self.mav, self.m
        x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r = flu_to_ned(*sig.take(self.pose_idx).tolist())
        ms = max(0, round(1000 * t)) & 0xFFFFFFFF  # uint32 ms of simulated time
        mav.send(m.MAVLink_attitude_message(ms, roll, pitch, yaw, p, q, r))
        mav.send(m.MAVLink_local_position_ned_message(ms, x, y, z, vx, vy, vz))
        for name, i in self.estimates:
            mav.send(m.MAVLink_named_value_float_message(ms, name, float(sig[i])))
        self.rows += 1
        return k + self.every

    def heartbeat(self) -> None:
        m = self.m
        self.mav.send(m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, m.MAV_MODE_FLAG_SAFETY_ARMED,
                                                  0, m.MAV_STATE_ACTIVE, 3))
        self.heartbeats += 1

    def report(self) -> dict[str, Any]:
        """metrics.json's ``mavlink`` block."""
        return {
            "url": self.spec.url, "rate_hz": self.rate_hz, "every_steps": self.every, "rows": self.rows,
            "heartbeats": self.heartbeats, "messages": self.out.sent + self.out.failures, "send_failures": self.out.failures,
            "first_failure": self.out.first_failure, "estimates": [n.decode() for n, _ in self.estimates],
        }

    def warning(self) -> str | None:
        o = self.out
        if not o.failures:
            return None
        return (f"mavlink {self.spec.url}: {o.failures} of {o.sent + o.failures} messages could not be sent "
                f"(first: {o.first_failure}); the run went on without them")

    def close(self) -> None:
        self.out.close()


def _slot(system, layout, ref: str) -> int:
    """The index in the signal vector of an output (checked by uavcosim.system before the run)."""
    cm, v = system.var(ref)
    return layout.slot[(cm.name, v.name, "out")]
