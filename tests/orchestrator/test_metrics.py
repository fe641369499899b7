"""Metrics as pure functions against hand-computed values."""
import math

import numpy as np
import pytest

from uavcosim import metrics as M
from uavcosim.model import FitnessSpec, MetricsSpec, TrackingSpec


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
