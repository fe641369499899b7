"""Metrics over recorded samples: pure functions on numpy arrays, and the scenario's [metrics] table.

* :func:`fitness` — the paper's Eq. 43: ``100 * (1 - ||nu_d - nu||_2 / ||nu||_2)``, and
  :func:`error_to_signal`, its conditioning ``||nu_d - nu|| / ||nu||`` (above
  :data:`ILL_CONDITIONED` the signal barely moves against its error: the fitness is negative and says
  little about tracking);
* :func:`rms`, :func:`max_abs` — tracking error statistics;
* :func:`window_mask` — samples with ``t_from <= t <= t_to``;
* :func:`compute` — everything a :class:`~uavcosim.model.MetricsSpec` asks for.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def window_mask(t: np.ndarray, window: tuple[float, float] | None, eps: float = 1e-9) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.shape, dtype=bool)
    a, b = window
    return (t >= a - eps) & (t <= b + eps)


def fitness(reference, actual) -> float | None:
    """``100 * (1 - ||reference - actual||_2 / ||actual||_2)``; None if there are no samples or ||actual|| = 0."""
    r = np.asarray(reference, dtype=float)
    a = np.asarray(actual, dtype=float)
    if r.size == 0:
        return None
    den = float(np.linalg.norm(a))
    if den == 0.0 or not math.isfinite(den):
        return None
    return 100.0 * (1.0 - float(np.linalg.norm(r - a)) / den)


ILL_CONDITIONED = 1.0  # ||error|| / ||signal|| beyond which Eq 43 (then < 0 %) is flagged in the run summary


def error_to_signal(reference, actual) -> float | None:
    """``||reference - actual||_2 / ||actual||_2`` (Eq 43 is ``100 * (1 - this)``); None as :func:`fitness`."""
    f = fitness(reference, actual)
    return None if f is None else 1.0 - f / 100.0


def rms(e) -> float | None:
    e = np.asarray(e, dtype=float)
    return None if e.size == 0 else float(np.sqrt(np.mean(e * e)))


def max_abs(e) -> float | None:
    e = np.asarray(e, dtype=float)
    return None if e.size == 0 else float(np.max(np.abs(e)))


def mean_of(values) -> float | None:
    vals = [v for v in values if v is not None]
    if not vals or len(vals) != len(list(values)):
        return None
    return float(sum(vals) / len(vals))


def compute(spec, t: np.ndarray, get: Callable[[str], np.ndarray]) -> dict:
    """Evaluate a MetricsSpec. ``t``: the time column; ``get(name)``: the samples of a variable."""
    out: dict = {}
    for g in spec.fitness:
        m = window_mask(t, g.window)
        res: dict = {}
        ratios: dict = {}
        for label, (ref, act) in g.pairs.items():
            r, a = get(ref)[m], get(act)[m]
            res[label] = fitness(r, a)
            ratios[label] = error_to_signal(r, a)
        res["mean"] = mean_of([res[label] for label in g.pairs])
        res["error_to_signal"] = ratios
        res["window"] = list(g.window) if g.window else [float(t[0]), float(t[-1])] if len(t) else None
        res["samples"] = int(m.sum())
        out[g.name] = res
    for g in spec.tracking:
        res = {}
        for label, (ref, act) in g.pairs.items():
            e = get(ref) - get(act)
            entry = {"rms": rms(e), "max": max_abs(e)}
            if g.windows:
                entry["windows"] = []
                for w in g.windows:
                    m = window_mask(t, w)
                    entry["windows"].append({"window": list(w), "rms": rms(e[m]), "max": max_abs(e[m]), "samples": int(m.sum())})
            res[label] = entry
        out[g.name] = res
    if spec.final:
        out["final"] = {name: (float(get(name)[-1]) if len(t) else None) for name in spec.final}
    return out
