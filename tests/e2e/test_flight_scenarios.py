"""The flight scenarios (scenarios/flight/): what their files promise, checked.

- every flight file validates against the built FMUs (exit 0);
- the plant of base.toml is the `mambo_flight` vehicle set, the mixer and the estimator use the
  same arm, drag factor, thrust coefficient and gravity as that plant, and the drone starts
  with the thrust that holds it (m g);
- swapping: the flight loop runs with the true-state pass-through in the estimator's place, and
  both our estimator and the pass-through fit the `state_estimator` role.
"""
import csv
import json
import math
import tomllib

import pytest
from _e2e import ROOT, uavcosim

from uavcosim_fmus.core import params

FLIGHT = ROOT / "scenarios" / "flight"
FILES = sorted(p.name for p in FLIGHT.glob("*.toml") if p.name != "base.toml" and not p.name.startswith("report"))


def _base() -> dict:
    return tomllib.loads((FLIGHT / "base.toml").read_text())


def test_the_flight_folder_has_the_paper_cases_for_both_schemes():
    for scheme in ("nas", "cas"):
        for case in ("nominal", "fault10", "multifault", "truestate"):
            assert f"{scheme}_{case}.toml" in FILES


@pytest.mark.parametrize("name", FILES)
def test_every_flight_file_validates(name):
    proc = uavcosim("validate", FLIGHT / name)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_plant_is_the_mambo_flight_set_and_the_mixer_and_estimator_agree_with_it():
    comps = _base()["components"]
    plant, mixer, estimator = (comps[c].get("parameters", {}) for c in ("plant", "mixer", "estimator"))
    vehicle = params.vehicle("mambo_flight")
    for key, value in plant.items():
        assert value == pytest.approx(vehicle[key], rel=1e-12), key
    for key in ("m", "Ix", "Iy", "Iz", "l", "d", "k_f", "I_R"):  # what differs from Table 1
        assert key in plant, key
    for key in ("l", "d", "k_f"):
        assert mixer[key] == plant[key], key
    # g: the plant, the controllers and the estimator all keep 9.8 (base.toml says why)
    assert "g" not in plant and "g" not in estimator
    assert params.vehicle("paper")["g"] == 9.8
    thrust0 = comps["plant"]["start"]["thrust"]
    assert thrust0 == pytest.approx(plant["m"] * 9.8, rel=1e-4)


def test_the_controllers_keep_table_1_the_mismatch_of_the_real_flight():
    comps = _base()["components"]
    for comp in ("position", "attitude"):
        assert not set(comps[comp].get("parameters", {})) & {"m", "Ix", "Iy", "Iz", "g"}, comp
    assert params.vehicle("paper")["Ix"] != params.vehicle("mambo_flight")["Ix"]


def test_the_flight_loop_runs_with_the_true_state_in_the_estimators_place(tmp_path):
    proc = uavcosim("run", FLIGHT / "nas_truestate.toml", "--out", tmp_path, "--stop-time", "2", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "complete", metrics["message"]
    assert math.isclose(metrics["simulated_time_s"], 2.0)
    rows = list(csv.DictReader((tmp_path / "results.csv").open()))
    # the controllers see the truth: every row but the last (where the pass-through, a feedthrough
    # component, still shows what it passed in the final step) has estimator.* == plant.*
    for row in rows[:-1]:
        for v in ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r"):
            assert row[f"estimator.{v}"] == row[f"plant.{v}"], (row["time"], v)


@pytest.mark.parametrize("fmu", ["StateEstimator", "StatePassThrough"])
def test_both_estimators_fit_the_state_estimator_role(fmu):
    proc = uavcosim("check", ROOT / "build" / "fmus" / f"{fmu}.fmu", "--as", "state_estimator")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _rows(path):
    return [{k: float(v) for k, v in row.items()} for row in csv.DictReader((path / "results.csv").open())]


def _max_diff(a, b, column, window=(0.0, 30.0), other=None):
    return max(abs(ra[column] - rb[other or column]) for ra, rb in zip(a, b) if window[0] <= ra["time"] <= window[1])


def test_a_noiseless_flight_differs_from_the_true_state_flight_only_by_the_estimators_lag(tmp_path):
    """With noise at zero (biases and scale factors are undone exactly by the estimator's calibration,
    the motor lag is 0 by default) and no motor saturated, what is left between the flight loop and
    the true-state loop is the sensors' step of delay and the filters' lag: docs/flight-test.md states
    the bounds this test holds (measured: x, y 0.13 m during their steps, where the velocity filter
    lags; 0.4 mm in hover before the x step; z 1 cm in the take-off, where the sonar is below its floor)."""
    flight, truth = tmp_path / "flight", tmp_path / "truth"
    for path, name, extra in ((flight, "nas_nominal", ("--set", "sensors.noise_scale=0")), (truth, "nas_truestate", ())):
        proc = uavcosim("run", FLIGHT / f"{name}.toml", "--out", path, "--no-plots", "--quiet", *extra)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    f, t = _rows(flight), _rows(truth)
    assert len(f) == len(t) == 6001
    assert max(r["mixer.saturated"] for r in f) == 0.0 and max(r["mixer.saturated"] for r in t) == 0.0
    for v in ("x", "y"):
        assert _max_diff(f, t, f"plant.{v}", (8.0, 10.0)) < 1e-3, v  # hover after take-off: the same flight
        assert _max_diff(f, t, f"plant.{v}") < 0.2, v
        assert _max_diff(f, f, f"plant.{v}", other=f"estimator.{v}") < 0.03, v  # the estimate's own error
    assert _max_diff(f, t, "plant.z") < 0.015
    assert _max_diff(f, f, "plant.z", other="estimator.z") < 0.015
    for v in ("phi", "theta"):
        assert _max_diff(f, t, f"plant.{v}") < 0.02, v
