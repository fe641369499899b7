"""The flight gain set (docs/flight-test.md, "Flight gain set (the study)").

Pins both halves of the study's result through the command line, as a user runs it:
- the flight files carry `flight_5ms` (fmus/params/gains.toml) and fly the 30 s flight on the
  steps without a crash for several noise seeds, for NAS and CAS;
- the 5 ms set (`*_nominal_gs5ms.toml`) is what made the new set necessary: from t = 0 the
  motors saturate, the yaw rate oscillates with a sign change every one or two steps (the rate
  loop with the sensors' step of delay is unstable and saturation bounds the oscillation), and
  the run ends on a crash flag within seconds.
The campaign files of the study are checked to load, every point with the scenario's own checks.
"""
import csv
import json

import numpy as np
import pytest
from _e2e import ROOT, uavcosim

from uavcosim.api import load_scenario
from uavcosim.campaign._runner import load_point
from uavcosim.campaign.spec import load_campaign
from uavcosim_fmus.core import params

FLIGHT = ROOT / "scenarios" / "flight"
GAIN_KEYS = {"nas": ("lambda1", "lambda2", "lambda3"), "cas": ("gamma1", "gamma2", "gamma3")}
SET_KEY = {"nas": "nas_lambda", "cas": "cas_gamma"}
# lambda1 of the Mambo plant: the paper-vehicle value scaled for its physical I_R and k_f (docs/model.md)
MAMBO_LAMBDA1_SCALE = 5.4e-8


def attitude_parameters(path):
    return load_scenario(path).components["attitude"].parameters


@pytest.mark.parametrize("file", ["nominal", "fault10", "multifault", "truestate"])
@pytest.mark.parametrize("scheme", ["nas", "cas"])
def test_the_flight_files_carry_the_flight_gain_set(scheme, file):
    g, p = params.gains("flight_5ms"), attitude_parameters(FLIGHT / f"{scheme}_{file}.toml")
    assert (p["alpha"], p["alpha_discretisation"], p["K_eta"]) == (g["alpha"], g["alpha_discretisation"], g["K_eta"])
    assert [p[k] for k in GAIN_KEYS[scheme]] == g[SET_KEY[scheme]]


@pytest.mark.parametrize("scheme", ["nas", "cas"])
def test_the_gs5ms_files_carry_the_5ms_set(scheme):
    g, p = params.gains("gs_5ms"), attitude_parameters(FLIGHT / f"{scheme}_nominal_gs5ms.toml")
    assert (p["alpha"], p["alpha_discretisation"], p["K_eta"]) == (g["alpha"], g["alpha_discretisation"], g["K_eta"])
    expected = list(g[SET_KEY[scheme]])
    if scheme == "nas":
        expected[0] *= MAMBO_LAMBDA1_SCALE
    assert [p[k] for k in GAIN_KEYS[scheme]] == pytest.approx(expected, rel=1e-12)


def run(tmp_path, scenario, *sets, stop_time=None):
    out = tmp_path / "out"
    args = ["run", scenario, "--out", out, "--no-plots", "--quiet", *(a for s in sets for a in ("--set", s))]
    if stop_time is not None:
        args += ["--stop-time", stop_time]
    proc = uavcosim(*args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads((out / "metrics.json").read_text()), proc


def columns(out, *names):
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    idx = [rows[0].index(n) for n in ("time", *names)]
    data = np.array([[float(r[i]) for i in idx] for r in rows[1:]])
    return data[:, 0], *(data[:, k + 1] for k in range(len(names)))


@pytest.mark.parametrize("scheme,seed", [("nas", 1), ("nas", 2), ("cas", 3)])
def test_the_flight_gain_set_flies_30_s_on_the_steps_without_a_crash(tmp_path, scheme, seed):
    _, metrics, _ = run(tmp_path, FLIGHT / f"{scheme}_nominal.toml", f"sensors.seed={seed}")
    assert metrics["status"] == "complete", metrics["message"]
    assert metrics["simulated_time_s"] == pytest.approx(30.0)
    m = metrics["metrics"]
    assert m["final"]["safety.crash_flag"] == 0
    # Table 6's fitness over [23, 30] s on every axis: flying near the reference, not just aloft
    # (80 %: the window's rms error is under a fifth of the reference's spread; the study saw 89-99 %)
    assert min(m["position_fitness"][a] for a in "xyz") > 80.0, m["position_fitness"]


def test_the_5ms_set_is_a_saturated_yaw_rate_oscillation_from_t0_and_crashes(tmp_path):
    out, metrics, _ = run(tmp_path / "gs5ms", FLIGHT / "nas_nominal_gs5ms.toml", stop_time=6.0)
    assert metrics["status"] == "terminated", metrics["message"]
    assert "component 'safety' (FlightSafety.fmu) ended the simulation" in metrics["message"]
    assert metrics["simulated_time_s"] < 6.0
    t, r, sat = columns(out, "plant.r", "mixer.saturated")
    late = (t >= 0.5) & (t <= 3.0)
    assert sat[late].mean() > 0.9  # the motors are at their limits nearly every step
    # a sign change every one or two steps: an oscillation of period at most 4 steps, not noise
    # (the noise would need the yaw rate to cross zero, which the flight set's hover below does not)
    assert np.mean(np.diff(np.sign(r[late])) != 0) > 0.4
    # the same window with the flight set: no saturation, a yaw rate at least 10x smaller
    out_f, metrics_f, _ = run(tmp_path / "flight", FLIGHT / "nas_nominal.toml", stop_time=3.0)
    assert metrics_f["status"] == "complete", metrics_f["message"]
    t_f, r_f, sat_f = columns(out_f, "plant.r", "mixer.saturated")
    late_f = (t_f >= 0.5) & (t_f <= 3.0)
    assert sat_f[late_f].max() == 0.0
    assert np.abs(r[late]).max() > 10 * np.abs(r_f[late_f]).max()


CAMPAIGNS = sorted((ROOT / "scenarios" / "campaigns").glob("flight_gains*.toml"))


@pytest.mark.parametrize("path", CAMPAIGNS, ids=[p.stem for p in CAMPAIGNS])
def test_the_flight_gain_study_campaigns_load_every_point(path):
    campaign = load_campaign(path)
    points = campaign.points()
    assert points
    for p in points:
        load_point(campaign.scenarios[p.scenario], p.overrides, label=path.name)
