"""Metrics over recorded samples: pure functions on numpy arrays, and the scenario's [metrics] table.

* :func:`fitness` — the paper's Eq. 43: ``100 * (1 - ||nu_d - nu||_2 / ||nu||_2)``, and
  :func:`error_to_signal`, its conditioning ``||nu_d - nu|| / ||nu||`` (above
  :data:`ILL_CONDITIONED` the signal barely moves against its error: the fitness is negative and says
  little about tracking);
* :func:`rms`, :func:`max_abs` — tracking error statistics;
* :func:`window_mask` — samples with ``t_from <= t <= t_to``;
* :func:`step_response` — rise times to given fractions of a commanded step, peak time and overshoot
  (the paper's Table 7);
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


def _crossing(t: np.ndarray, e: np.ndarray, level: float) -> float | None:
    """The first time ``e`` reaches ``level`` (s), linearly interpolated between the two samples
    around the crossing; ``t[0]`` if the first sample is already there; None if it never is."""
    hit = np.nonzero(e >= level)[0]
    if hit.size == 0:
        return None
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - e[k - 1]) / (e[k] - e[k - 1]) * (t[k] - t[k - 1]))


def step_response(t, reference, actual, start: float, end: float | None = None,
                  levels: tuple[float, ...] = (10.0, 90.0), eps: float = 1e-9) -> dict:
    """Rise times, peak time and overshoot of ``actual`` answering a step of ``reference`` at ``start``.

    Times in s, measured from ``start`` over the samples with ``start <= t <= end`` (``end``
    None: the last sample). The step is ``r1 - r0``: ``r0`` the reference's last sample before
    ``start`` (its first sample when ``start`` is at or before it), ``r1`` its last sample in the
    window. With ``e = sign(step) * (actual - r0)``:

    * ``rise_<L>`` (L in % of |step|, from ``levels``): first time ``e >= L/100 |step|``, linearly
      interpolated between the samples around the crossing; 0 if it is there at ``start``; None
      if never;
    * ``overshoot`` [%]: ``100 (max e - |step|) / |step|`` if positive, else 0;
    * ``peak_time``: when ``e`` is largest (first such sample), only if there is an overshoot,
      else None (the paper's "no overshoot").

    Every value is None when the window has no sample or the reference does not move (step 0).
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(reference, dtype=float)
    y = np.asarray(actual, dtype=float)
    out: dict = {"start": float(start), "end": None, "step": None, "overshoot": None, "peak_time": None}
    out.update({f"rise_{level:g}": None for level in levels})
    if t.size == 0:
        return out
    m = window_mask(t, (start, float(t[-1]) if end is None else end), eps)
    if not m.any():
        return out
    first = int(np.argmax(m))
    before = np.nonzero(t < start - eps)[0]
    r0 = float(r[before[-1]]) if before.size else float(r[first])
    tw, yw = t[m], y[m]
    step = float(r[m][-1]) - r0
    out["end"] = float(tw[-1])
    if step == 0.0 or not math.isfinite(step):
        return out
    out["step"] = step
    size = abs(step)
    e = math.copysign(1.0, step) * (yw - r0)
    for level in levels:
        when = _crossing(tw, e, level / 100.0 * size)
        out[f"rise_{level:g}"] = None if when is None else when - float(start)
    k = int(np.argmax(e))
    over = 100.0 * (float(e[k]) - size) / size
    out["overshoot"] = max(over, 0.0)
    out["peak_time"] = float(tw[k]) - float(start) if over > 0.0 else None
    return out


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
    for g in spec.step_response:
        out[g.name] = {label: step_response(t, get(ref), get(act), g.start[label], g.end.get(label), g.levels)
                       for label, (ref, act) in g.pairs.items()}
    if spec.final:
        out["final"] = {name: (float(get(name)[-1]) if len(t) else None) for name in spec.final}
    return out
