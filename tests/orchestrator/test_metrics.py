"""Metrics as pure functions against hand-computed values."""
import math

import numpy as np
import pytest

from uavcosim import metrics as M
from uavcosim.model import FitnessSpec, MetricsSpec, StepResponseSpec, TrackingSpec


def test_fitness_eq43_hand_computed():
    ref = [1.0, 2.0, 2.0]
    act = [1.0, 2.0, 4.0]  # ||ref-act|| = 2, ||act|| = sqrt(21)
    assert M.fitness(ref, act) == pytest.approx(100 * (1 - 2 / math.sqrt(21)))
    assert M.fitness(act, act) == 100.0
    assert M.fitness([], []) is None
    assert M.fitness([1.0], [0.0]) is None


def test_rms_max():
    e = np.array([3.0, -4.0])
    assert M.rms(e) == pytest.approx(math.sqrt(12.5))
    assert M.max_abs(e) == 4.0
    assert M.rms([]) is None


def test_window_mask_inclusive():
    t = np.round(np.arange(0, 1.0001, 0.1), 12)
    m = M.window_mask(t, (0.2, 0.5))
    assert list(t[m]) == pytest.approx([0.2, 0.3, 0.4, 0.5])


def test_compute_from_spec():
    t = np.arange(0.0, 5.0)  # 0..4
    data = {"r.p": np.array([0.0, 1.0, 1.0, 1.0, 1.0]), "y.p": np.array([0.0, 0.0, 1.0, 2.0, 1.0]),
            "r.x": np.zeros(5), "y.x": np.array([0.0, 1.0, -2.0, 0.0, 0.0])}
    spec = MetricsSpec(
        fitness=[FitnessSpec("fitness", (1.0, 3.0), {"p": ("r.p", "y.p")})],
        tracking=[TrackingSpec("pos", {"x": ("r.x", "y.x")}, [(0.0, 1.0), (3.0, 4.0)])],
        final=["y.p"],
    )
    out = M.compute(spec, t, data.__getitem__)
    # window [1, 3]: ref (1,1,1), act (0,1,2): ||e|| = sqrt(2), ||act|| = sqrt(5)
    assert out["fitness"]["p"] == pytest.approx(100 * (1 - math.sqrt(2) / math.sqrt(5)))
    assert out["fitness"]["mean"] == out["fitness"]["p"]
    assert out["fitness"]["samples"] == 3
    assert out["pos"]["x"]["rms"] == pytest.approx(math.sqrt(5 / 5))
    assert out["pos"]["x"]["max"] == 2.0
    assert out["pos"]["x"]["windows"][0]["max"] == 1.0
    assert out["pos"]["x"]["windows"][1]["rms"] == 0.0
    assert out["final"] == {"y.p": 1.0}


# --- step response (Table 7): a piecewise-linear answer on a 0.25 s grid, every crossing exact
T = np.arange(0.0, 10.0 + 1e-9, 0.25)


def _ramp_and_back():
    """Reference 0 -> 2 at t = 2 s; the answer rises at 1 m/s to 2.5 m (t = 4.5 s), falls back to 2 m at 5 s."""
    ref = np.where(T > 2.0, 2.0, 0.0)
    act = np.clip(T - 2.0, 0.0, None)
    act = np.where(T > 4.5, np.maximum(2.5 - (T - 4.5), 2.0), act)
    return ref, act


def test_step_response_rise_peak_overshoot_hand_computed():
    ref, act = _ramp_and_back()
    out = M.step_response(T, ref, act, start=2.0)
    # 10 % of 2 m = 0.2 m at t = 2.2 s (between the samples 2.0 and 2.25), 90 % = 1.8 m at 3.8 s
    assert out["rise_10"] == pytest.approx(0.2, abs=1e-12)
    assert out["rise_90"] == pytest.approx(1.8, abs=1e-12)
    assert out["peak_time"] == pytest.approx(2.5, abs=1e-12)
    assert out["overshoot"] == pytest.approx(25.0, abs=1e-12)
    assert out["step"] == 2.0 and out["start"] == 2.0 and out["end"] == 10.0


def test_step_response_levels_and_window_end():
    ref, act = _ramp_and_back()
    out = M.step_response(T, ref, act, start=2.0, end=4.0, levels=(50.0, 100.0))
    assert set(out) >= {"rise_50", "rise_100"} and "rise_10" not in out
    assert out["rise_50"] == pytest.approx(1.0, abs=1e-12) and out["rise_100"] == pytest.approx(2.0, abs=1e-12)
    # the window ends at 4 s, before the peak: the largest value there is exactly the step, no overshoot
    assert out["overshoot"] == 0.0 and out["peak_time"] is None and out["end"] == 4.0


def test_step_response_downward_step_without_overshoot():
    ref = np.where(T > 1.0, -1.0, 1.0)  # a step of -2 m at 1 s
    act = np.where(T > 1.0, np.maximum(1.0 - (T - 1.0), -1.0), 1.0)  # -1 m/s until it arrives, at 3 s
    out = M.step_response(T, ref, act, start=1.0)
    assert out["step"] == -2.0
    assert out["rise_10"] == pytest.approx(0.2, abs=1e-12) and out["rise_90"] == pytest.approx(1.8, abs=1e-12)
    assert out["overshoot"] == 0.0 and out["peak_time"] is None


def test_step_response_initial_value_is_the_reference_before_the_start():
    # a reference that has switched at the start sample itself: r0 is the sample before (0), not 2
    ref = np.where(T >= 2.0, 2.0, 0.0)
    act = np.clip(T - 2.0, 0.0, 2.0)
    assert M.step_response(T, ref, act, start=2.0)["rise_90"] == pytest.approx(1.8, abs=1e-12)
    # from the first sample (z's step at 0 s) r0 is the reference's first value
    ref0 = np.where(T > 0.0, 1.0, 0.0)
    out = M.step_response(T, ref0, np.clip(T, 0.0, 1.0), start=0.0)
    assert out["step"] == 1.0 and out["rise_10"] == pytest.approx(0.1, abs=1e-12)


def test_step_response_there_at_once_never_there_and_no_step():
    ref = np.where(T > 2.0, 1.0, 0.0)
    early = np.where(T >= 1.0, 0.5, 0.0)  # halfway before the step, never beyond
    out = M.step_response(T, ref, early, start=2.0)
    assert out["rise_10"] == 0.0 and out["rise_90"] is None and out["overshoot"] == 0.0
    flat = M.step_response(T, np.ones_like(T), T, start=2.0)
    assert flat["step"] is None and flat["rise_10"] is None and flat["overshoot"] is None and flat["peak_time"] is None
    empty = M.step_response(T, ref, early, start=20.0)
    assert empty["end"] is None and empty["rise_90"] is None


def test_compute_step_response_group():
    ref, act = _ramp_and_back()
    data = {"r.x": ref, "y.x": act}
    spec = MetricsSpec(step_response=[StepResponseSpec("steps", {"x": ("r.x", "y.x")}, {"x": 2.0}, {"x": 4.0})])
    out = M.compute(spec, T, data.__getitem__)
    assert out["steps"]["x"] == M.step_response(T, ref, act, 2.0, 4.0)
    assert spec.variables() == ["r.x", "y.x"]


def test_an_ill_conditioned_eq43_column_is_flagged_with_the_column_to_read_instead():
    """Eq 43 on a signal that barely moves (r at -238 % in the README's main job): the summary says
    so and names the absolute-error column of the same pair; the well-conditioned ones are not flagged."""
    import numpy as np

    from uavcosim.cmd_run import ill_conditioned_notes
    from uavcosim.metrics import error_to_signal, fitness

    t = np.linspace(0, 1, 101)
    moving, still = np.sin(6 * t), 1e-4 * np.sin(6 * t)
    assert error_to_signal(moving + 0.01, moving) == pytest.approx(1 - fitness(moving + 0.01, moving) / 100)
    ratio = error_to_signal(still + 3e-4 * np.cos(5 * t), still)
    assert ratio > 1 and fitness(still + 3e-4 * np.cos(5 * t), still) < 0
    metrics = {"rate_fitness": {"p": 98.2, "r": -238.3, "mean": -70.0, "window": [15.0, 25.0],
                                "error_to_signal": {"p": 0.018, "r": 3.383}},
               "rate_error": {"p": {"rms": 5e-4, "max": 6e-3}, "r": {"rms": 2.9e-4, "max": 3e-3}}}
    notes = ill_conditioned_notes(metrics)
    assert len(notes) == 2
    assert "rate_fitness.r = -238.3 % is ill-conditioned" in notes[0] and "3.38 x" in notes[0]
    assert "over [15, 25] s" in notes[0] and "read rate_error.r" in notes[0]
    assert "rate_fitness.mean averages r in: read rate_fitness.p for Eq 43" in notes[1]
    metrics["rate_fitness"]["error_to_signal"]["r"] = 0.5
    assert ill_conditioned_notes(metrics) == []
