"""The flight setting's fault options (issue 25; docs/flight-test.md), through `uavcosim run`:

- the gazebo: base.toml (and the true-state files, which restate the connections) feed the crash
  monitor the true x, y and z;
- the option set "hold while saturated" (scenarios/flight/options/hold_while_saturated.toml) is
  base.toml's connections plus the one report, first; with its options off it flies exactly the
  file it extends, with them on a step the mixer reports saturated holds the estimates;
- one rotor losing effectiveness: rotor 1 delivers its share from 2 s, its command unchanged.
"""
import csv
import json
import tomllib

import pytest
from _e2e import ROOT, uavcosim

FLIGHT = ROOT / "scenarios" / "flight"
HOLD = FLIGHT / "options" / "hold_while_saturated.toml"
LINK = "mixer.saturated -> attitude.saturated"
HATS = ("attitude.I_R_hat", "attitude.k_r_hat", "attitude.delta_hat")


def _rows(out):
    return list(csv.DictReader((out / "results.csv").open()))


def _run(tmp_path, name, scenario, *args):
    out = tmp_path / name
    proc = uavcosim("run", scenario, "--out", out, "--no-plots", "--quiet", *args)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.mark.parametrize("name", ["base.toml", "nas_truestate.toml", "cas_truestate.toml"])
def test_the_crash_monitor_sees_the_true_position_for_the_gazebo(name):
    doc = tomllib.loads((FLIGHT / name).read_text())
    conns = doc.get("connections") or tomllib.loads((FLIGHT / "base.toml").read_text())["connections"]
    for axis in "xyz":
        assert f"plant.{axis} -> safety.{axis}_true" in conns, (name, axis)


def test_the_hold_option_set_is_base_tomls_connections_with_the_report_first():
    base = tomllib.loads((FLIGHT / "base.toml").read_text())
    hold = tomllib.loads(HOLD.read_text())
    assert hold["connections"] == [LINK, *base["connections"]]
    assert hold["components"] == {"mixer": {"parameters": {"desaturation": 1}},
                                  "attitude": {"parameters": {"saturation_hold": 1}}}


@pytest.mark.parametrize("scheme", ["nas", "cas"])
def test_the_hold_file_validates_with_the_report_the_delayed_connection(scheme):
    proc = uavcosim("validate", FLIGHT / f"{scheme}_fault10_hold.toml")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    delayed = [line for line in proc.stdout.splitlines() if line.startswith("delayed")]
    assert delayed == [f"delayed    {LINK} (one macro step each)"], proc.stdout  # no torque connection is delayed


def test_the_hold_file_with_its_options_off_flies_exactly_the_file_it_extends(tmp_path):
    off = _run(tmp_path, "off", FLIGHT / "nas_fault10_hold.toml", "--stop-time", "3",
               "--set", "attitude.saturation_hold=0", "--set", "mixer.desaturation=0")
    plain = _run(tmp_path, "plain", FLIGHT / "nas_fault10.toml", "--stop-time", "3")
    a, b = _rows(off), _rows(plain)
    assert len(a) == len(b) == 601
    assert a == b


def test_with_the_hold_a_step_reported_saturated_keeps_the_estimates(tmp_path):
    out = _run(tmp_path, "hold", FLIGHT / "nas_fault10_hold.toml", "--stop-time", "10")  # saturated from 7.7 s
    rows = _rows(out)
    held = 0
    for before, row in zip(rows, rows[1:]):
        if float(before["mixer.saturated"]) == 1.0:  # read by the controller one step late, by design
            assert [row[h] for h in HATS] == [before[h] for h in HATS], row["time"]
            held += 1
    assert held > 10
    assert any(float(r["mixer.sat_tau_r"]) == 1.0 and float(r["mixer.sat_tau_q"]) == 0.0 for r in rows)  # yaw given up, pitch delivered: the desaturating mixer at work


def test_one_rotor_delivers_its_share_from_two_seconds_on(tmp_path):
    out = _run(tmp_path, "rotor", FLIGHT / "nas_rotor1_50.toml", "--stop-time", "2.5")
    rows = _rows(out)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "complete", metrics["message"]
    for row in rows[1:]:
        whole = float(row["mixer.cmd1"]) / 1530.7
        share = 0.5 if float(row["time"]) >= 2.0 - 1e-9 else 1.0
        assert float(row["mixer.f1"]) == pytest.approx(share * whole, rel=1e-12, abs=1e-15), row["time"]
