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
