"""MAVLink telemetry (uavcosim.mavlink): the frame conversion, the URL, the [mavlink] section and
its checks against the FMUs, the default estimates, and sends that fail without breaking a run.
The stream of a real flight against results.csv: tests/e2e/test_mavlink_stream.py."""
import math
import socket

import numpy as np
import pytest

from uavcosim import api
from uavcosim.load import load
from uavcosim.mavlink import UdpOut, default_estimates, flu_to_ned, wrap_pi
from uavcosim.model import POSE_FIELDS, parse_mavlink_url


def rot(axis, a):
    c, s = math.cos(a), math.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def zyx(phi, theta, psi):
    """Body-to-world rotation of ZYX Euler angles (the plant's, docs/model.md)."""
    return rot("z", psi) @ rot("y", theta) @ rot("x", phi)


def euler_of(R):
    return math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]), math.atan2(R[1, 0], R[0, 0])


T = np.diag([1.0, -1.0, -1.0])  # FLU <-> FRD, and z-up world <-> NED


@pytest.mark.parametrize("phi, theta, psi", [(0.3, -0.2, 0.1), (-0.7, 0.4, 2.9), (0.05, 1.2, -3.0), (0.2, 0.1, 7.0)])
def test_attitude_in_ned_is_the_same_rotation_seen_in_the_turned_frames(phi, theta, psi):
    """The converted angles describe T R T (world and body both turned half a turn about x)."""
    out = flu_to_ned(0, 0, 0, 0, 0, 0, phi, theta, psi, 0, 0, 0)
    roll, pitch, yaw = out[6:9]
    assert np.allclose(zyx(roll, pitch, yaw), T @ zyx(phi, theta, psi) @ T, atol=1e-12)
    assert np.allclose(euler_of(T @ zyx(phi, theta, psi) @ T), (roll, pitch, yaw), atol=1e-12)
    assert -math.pi <= yaw < math.pi


def test_vectors_keep_x_and_negate_y_and_z():
    pos, vel, rates = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.25, 4.0]), np.array([0.1, -0.2, 0.3])
    out = np.array(flu_to_ned(*pos, *vel, 0.0, 0.0, 0.0, *rates))
    assert np.array_equal(out[0:3], T @ pos) and np.array_equal(out[3:6], T @ vel) and np.array_equal(out[9:12], T @ rates)
    # a body rate vector maps as the rotation does: omega_frd = T omega_flu (R' = R [omega]x in both)
    assert out[2] == -3.0  # 3 m up is z = -3 in NED


def test_wrap_pi():
    assert wrap_pi(math.pi) == pytest.approx(-math.pi) and wrap_pi(0.5) == 0.5 and wrap_pi(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


@pytest.mark.parametrize("url, expected", [("udpout:127.0.0.1:14550", ("127.0.0.1", 14550)),
                                           ("udpout:localhost:1", ("localhost", 1)), ("udpout:[::1]:14550", ("::1", 14550))])
def test_url(url, expected):
    assert parse_mavlink_url(url) == expected


@pytest.mark.parametrize("url, why", [("udp:127.0.0.1:14550", "listens for a vehicle"), ("udpin:0.0.0.0:14550", "listens"),
                                      ("tcp:1.2.3.4:5760", "expected 'udpout:HOST:PORT'"), ("udpout:host", "expected"),
                                      ("udpout:h:0", "ports are 1-65535"), ("udpout:h:70000", "ports are 1-65535"), ("udpout::14550", "expected")])
def test_bad_url(url, why):
    with pytest.raises(ValueError, match=why):
        parse_mavlink_url(url)


SCENARIO = """
[simulation]
stop_time = 0.2
step = 0.01
[components.s]
fmu = "{Source}"
[mavlink]
{mavlink}
"""
POSE_ON_SOURCE = "pose = { " + ", ".join(f'{f} = "s.y"' for f in POSE_FIELDS) + " }"


def errors_of(path, **kw):
    sc, problems = load(path, **kw)
    return sc, [p.message for p in problems if p.severity == "error"]


@pytest.mark.parametrize("body, message", [
    ('url = "udp:127.0.0.1:14550"', "mavlink.url: 'udp:127.0.0.1:14550': 'udp:' listens for a vehicle"),
    ('url = 14550', "mavlink.url: expected a string"),
    ('rate = 10', "mavlink.rate: unknown key 'rate' (did you mean 'rate_hz'?)"),
    ('rate_hz = 0', "mavlink.rate_hz: expected a number > 0"),
    ('system_id = 0', "mavlink.system_id: expected an integer 1-255"),
    ('pose = "no such"', "mavlink.pose: expected a component name"),
    ('pose = "est"', "mavlink.pose: unknown component 'est' in 'est.x'"),
    ('pose = { x = "s.y", roll = "s.y" }', "mavlink.pose.roll: unknown key 'roll'"),
    ('pose = { x = "sy" }', "mavlink.pose.x: expected 'component.variable'"),
    ('pose = 3', "mavlink.pose: expected a component name or a table"),
    ('estimates = { k_r_estimate = "s.y" }', "mavlink.estimates.k_r_estimate: a NAMED_VALUE_FLOAT name is 1-10 ASCII characters"),
    ('estimates = { k = "t.y" }', "mavlink.estimates.k: unknown component 't'"),
    ('estimates = ["s.y"]', "mavlink.estimates: expected a table NAME"),
])
def test_section_is_validated(write_scenario, body, message):
    path = write_scenario(SCENARIO.replace("{mavlink}", body))
    sc, errors = errors_of(path)
    assert sc is None and any(f"{path}: {message}" in e for e in errors), errors


def test_override_keys_of_the_section(write_scenario):
    path = write_scenario(SCENARIO.replace("{mavlink}", ""))
    sc, errors = errors_of(path, overrides=['mavlink.url="udpout:127.0.0.1:9"', "mavlink.rate_hz=50", 'mavlink.pose="s"'])
    assert not errors and sc.mavlink.url == "udpout:127.0.0.1:9" and sc.mavlink.port == 9 and sc.mavlink.rate_hz == 50
    assert sc.mavlink.pose["theta"] == "s.theta"
    assert "unknown key 'mavlink.rte_hz' (did you mean 'rate_hz'?)" in errors_of(path, overrides=["mavlink.rte_hz=5"])[1][0]


def test_signals_are_checked_against_the_fmus_only_when_telemetry_is_on(write_scenario):
    path = write_scenario(SCENARIO.replace("{mavlink}", ""))
    assert not [p for p in api.validate(path) if p.severity == "error"]  # no plant, no telemetry: nothing to say
    v = api.check_scenario(path, overrides=['mavlink.url="udpout:127.0.0.1:9"'])
    errors = [p.message for p in v.errors]
    assert any("mavlink.pose.x: no component 'plant' for 'plant.x'" in e and "[mavlink] pose" in e for e in errors), errors
    bad = write_scenario(SCENARIO.replace("{mavlink}", POSE_ON_SOURCE.replace('x = "s.y"', 'x = "s.yy"') + '\nurl = "udpout:127.0.0.1:9"'))
    errors = [p.message for p in api.check_scenario(bad).errors]
    assert any("mavlink.pose.x:" in e and "has no output 'yy'" in e and "did you mean 'y'" in e for e in errors), errors
    param = write_scenario(SCENARIO.replace("{mavlink}", POSE_ON_SOURCE.replace('x = "s.y"', 'x = "s.y0"') + '\nurl = "udpout:127.0.0.1:9"'))
    errors = [p.message for p in api.check_scenario(param).errors]
    assert any("'s.y0' is a parameter Real; telemetry sends numeric outputs" in e for e in errors), errors


def test_default_estimates_are_the_outputs_named_hat():
    chosen, warnings = default_estimates({"attitude": ["tau_p", "I_R_hat", "k_r_hat"], "plant": ["x"], "est": ["velocity_x_hat"]})
    assert chosen == {"I_R_hat": "attitude.I_R_hat", "k_r_hat": "attitude.k_r_hat"}
    assert len(warnings) == 1 and "'est.velocity_x_hat' is not sent" in warnings[0]
    chosen, warnings = default_estimates({"a": ["k_hat"], "b": ["k_hat"]})
    assert chosen == {} and "a.k_hat, b.k_hat would all be sent as 'k_hat'" in warnings[0]


class RefusingSocket:
    """A socket whose every send fails, as one with no route or a full buffer does."""

    def __init__(self, *a, **kw):
        self.closed = False

    def setblocking(self, flag):
        assert flag is False  # sends must never wait

    def sendto(self, buf, addr):
        raise OSError(101, "Network is unreachable")

    def close(self):
        self.closed = True


def test_a_failed_send_is_counted_not_raised(monkeypatch):
    out = UdpOut("127.0.0.1", 9, sock=RefusingSocket())
    for _ in range(3):
        out.write(b"x")
    assert out.failures == 3 and out.sent == 0 and out.first_failure == "OSError: [Errno 101] Network is unreachable"
    def no_dns(*a, **kw):  # no name lookup leaves this machine in a test
        raise socket.gaierror(-2, "Name or service not known")

    monkeypatch.setattr(socket, "getaddrinfo", no_dns)
    unknown = UdpOut("no-such-host.invalid", 9)
    unknown.write(b"x")
    assert unknown.failures == 1 and "cannot resolve 'no-such-host.invalid'" in unknown.first_failure


def test_a_run_whose_sends_all_fail_completes_and_warns_once(write_scenario, tmp_path, monkeypatch):
    import uavcosim.mavlink as mavlink

    monkeypatch.setattr(mavlink.socket, "socket", RefusingSocket)
    path = write_scenario(SCENARIO.replace("{mavlink}", POSE_ON_SOURCE + '\nurl = "udpout:127.0.0.1:9"\nrate_hz = 50'))
    warnings = []
    res = api.run_scenario(path, tmp_path / "out", api.RunOptions(plots=False, warn=warnings.append))
    block = res.metrics["mavlink"]
    assert res.status == "complete" and res.execution.rows == 21
    assert block["rows"] == 11 and block["every_steps"] == 2 and block["rate_hz"] == pytest.approx(50)  # t = 0, 0.02, .., 0.2
    assert block["heartbeats"] == 1 and block["messages"] == 11 * 2 + 1 and block["send_failures"] == block["messages"]
    assert block["estimates"] == []  # the Source has no *_hat output
    said = [w for w in warnings if "mavlink" in w]
    assert len(said) == 1 and "23 of 23 messages could not be sent (first: OSError: [Errno 101]" in said[0]
    assert said == [w for w in res.metrics["warnings"] if "mavlink" in w]


def test_sends_go_out_on_a_socket_that_does_not_block():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    out = UdpOut("127.0.0.1", rx.getsockname()[1])
    try:
        assert out.sock.getblocking() is False
        out.write(b"hello")
        rx.settimeout(5)
        assert rx.recv(100) == b"hello" and out.sent == 1 and out.failures == 0
    finally:
        out.close()
        rx.close()
