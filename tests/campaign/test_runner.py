"""The adapter: a point's overrides land where the scenario's own checks see them, bad keys are named."""
from __future__ import annotations

import pytest
from campaign_helpers import REPO

from uavcosim.campaign import _runner
from uavcosim.errors import InputError

NAS = REPO / "scenarios" / "paper" / "nas_fault10.toml"


def test_overrides_of_every_kind_reach_the_scenario():
    sc = _runner.load_point(NAS, {"attitude.alpha": 250.0, "simulation.stop_time": 12.0, "simulation.divergence_bound": 1e3,
                                  "faults.effectiveness_q.events[0].k": 0.4, "faults.effectiveness_r.seed": 5})
    assert sc.components["attitude"].parameters["alpha"] == 250.0
    assert sc.stop_time == 12.0 and sc.divergence_bound == 1e3
    faults = {f.name: f for f in sc.faults}
    assert faults["effectiveness_q"].events[0].params == {"k": 0.4}
    assert faults["effectiveness_p"].events[0].params == {"k": 0.1}
    assert faults["effectiveness_r"].seed == 5


@pytest.mark.parametrize(("key", "value", "expected"), [
    ("faults.effectivness_p.events[0].k", 0.5, "did you mean 'effectiveness_p'"),
    ("faults.effectiveness_p.events[3].k", 0.5, "has no events[3] (1 event(s))"),
    ("faults.effectiveness_p.events[0].kk", 0.5, "did you mean 'k'"),
    ("faults.effectiveness_p.events[0].k", "high", "expected a number"),
    ("simulation.stop_tme", 5.0, "did you mean 'stop_time'"),
    ("simulation.step", 0.007, "not an integer multiple"),
    ("atitude.alpha", 1.0, "did you mean 'attitude'"),
])
def test_a_bad_key_or_value_is_named(key, value, expected):
    with pytest.raises(InputError) as err:
        _runner.load_point(NAS, {key: value}, label="camp.toml")
    assert expected in str(err.value) and "camp.toml" in str(err.value)


def test_an_unknown_variable_is_found_by_the_fmu_checks(crashy_scenario):
    sc = _runner.load_point(crashy_scenario, {"crashy.mdoe": 1})
    with pytest.raises(InputError, match="did you mean 'mode'"):
        _runner.check_against_fmus(sc)


def test_a_campaign_point_runs_without_the_initialisation_probe(tmp_path, monkeypatch):
    """Prepare probes each kind of point once; a point's run must not start a process per
    component again (for the flight report's 600 flights that cost more than the flights)."""
    from uavcosim import system

    def no_probe(*args, **kwargs):
        raise AssertionError("a campaign point ran the initialisation probe")

    monkeypatch.setattr(system, "_check_initialisation", no_probe)
    fmus = {name: str(REPO / "build" / "fmus" / f"{c}.fmu") for name, c in
            (("trajectory", "ReferenceTrajectory"), ("position", "PositionPD"), ("attitude", "AttitudeNAS"), ("plant", "QuadrotorPlant"))}
    metrics = _runner.run_point(NAS, {"simulation.stop_time": 0.05}, fmus, tmp_path / "run", results_csv=False)
    assert metrics["status"] == "complete"
    with pytest.raises(AssertionError, match="initialisation probe"):  # and the switch is what skips it
        _runner.check_against_fmus(_runner.load_point(NAS, {}), None)
