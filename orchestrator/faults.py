"""Fault-injection blocks: small stateful transforms of one signal plus a time schedule.

Pure Python, no FMI. A :class:`Fault` is applied once per sample of the connection it sits on
(the consumer's sampling instants, index ``k`` on the macro grid, time ``t``):
``y = fault.apply(k, t, u)`` with ``u`` the clean value. While inactive it passes ``u`` through
(a ``delay`` keeps its history filled). The schedule is a list of :class:`Event` on the integer
step index, built from a window or an event list by :func:`build_schedule`.
"""
from __future__ import annotations

import collections
import math
import random
from dataclasses import dataclass, field
from typing import Any

from .model import FAULT_TYPES, is_multiple


@dataclass
class Event:
    k: int  # macro-step index at which the event takes effect
    active: bool
    params: dict[str, Any] = field(default_factory=dict)


def step_index(t: float, t0: float, h: float) -> int:
    """First macro-step index k with t0 + k*h >= t (tolerance 1e-9 h)."""
    x = (t - t0) / h
    return max(0, int(math.ceil(x - 1e-9)))


def build_schedule(start: float | None, end: float | None, events, t0: float, h: float) -> list[Event]:
    """Events from a window ``[start, end)`` or an event list (objects with time/active/params)."""
    if events:
        return [Event(step_index(e.time, t0, h), e.active, dict(e.params)) for e in events]
    sched = [Event(0 if start is None else step_index(start, t0, h), True, {})]
    if end is not None:
        sched.append(Event(step_index(end, t0, h), False, {}))
    return sched


class Fault:
    """Base class: schedule handling, onset bookkeeping and the event log."""

    type = "identity"
    defaults: dict[str, Any] = {}

    def __init__(self, name: str, target: str, params: dict | None = None, schedule: list[Event] | None = None,
                 seed: int = 0, sample_dt: float = 1.0, ratio: int = 1):
        self.name = name
        self.ratio = ratio  # macro steps per sample of the consumer
        self.target = target
        self.params = dict(self.defaults)
        self.params.update(params or {})
        self.schedule = sorted(schedule if schedule is not None else [Event(0, True, {})], key=lambda e: e.k)
        self._next = 0
        self.active = False
        self.t_on = math.nan
        self.seed = seed
        self.sample_dt = sample_dt
        self.last_out: float | None = None
        self.log: list[dict[str, Any]] = []
        self._k_next = self.schedule[0].k if self.schedule else None

    # -- to be specialised
    def on_activate(self, t: float, u: float) -> None:
        pass

    def on_params(self) -> None:
        pass

    def transform(self, k: int, t: float, u: float) -> float:
        return u

    def observe(self, u: float) -> None:
        """Called for every sample, active or not (before transform)."""

    # -- driver
    def _fire(self, k: int, t: float, u: float) -> None:
        while self._next < len(self.schedule) and self.schedule[self._next].k <= k:
            ev = self.schedule[self._next]
            self._next += 1
            self.params.update(ev.params)
            if ev.params:
                self.on_params()
            was = self.active
            self.active = ev.active
            if self.active and not was:
                self.t_on = t
                self.on_activate(t, u)
            self.log.append({"time": t, "fault": self.name, "target": self.target, "type": self.type,
                             "active": self.active, "params": dict(self.params)})
        self._k_next = self.schedule[self._next].k if self._next < len(self.schedule) else None

    def apply(self, k: int, t: float, u: float) -> float:
        if self._k_next is not None and k >= self._k_next:
            self._fire(k, t, u)
        self.observe(u)
        y = self.transform(k, t, u) if self.active else u
        self.last_out = y
        return y


class Gain(Fault):
    """Loss of effectiveness: y = k*u."""

    type = "gain"
    defaults = FAULT_TYPES["gain"]

    def transform(self, k, t, u):
        return self.params["k"] * u


class Bias(Fault):
    type = "bias"
    defaults = FAULT_TYPES["bias"]

    def transform(self, k, t, u):
        return u + self.params["b"]


class Stuck(Fault):
    """Hold the value at onset (or a given ``value``)."""

    type = "stuck"
    defaults = FAULT_TYPES["stuck"]

    def on_activate(self, t, u):
        v = self.params.get("value")
        self.held = u if v is None else float(v)

    def on_params(self):
        v = self.params.get("value")
        if v is not None:
            self.held = float(v)

    def transform(self, k, t, u):
        return self.held


class Drift(Fault):
    type = "drift"
    defaults = FAULT_TYPES["drift"]

    def transform(self, k, t, u):
        return u + self.params["rate"] * (t - self.t_on)


class Noise(Fault):
    """Additive Gaussian noise, std ``sigma``, from a generator seeded per fault."""

    type = "noise"
    defaults = FAULT_TYPES["noise"]

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.rng = random.Random(self.seed)

    def transform(self, k, t, u):
        return u + self.rng.gauss(0.0, self.params["sigma"])


class Delay(Fault):
    """Transport delay of ``steps`` samples (or ``delay`` seconds / sample_dt): y_k = u_{k-n}."""

    type = "delay"
    defaults = FAULT_TYPES["delay"]

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        ns = [self._n(self.params)] + [self._n({**self.params, **e.params}) for e in self.schedule]
        self.hist: collections.deque = collections.deque(maxlen=max(ns) + 1)
        self.n = self._n(self.params)

    def _n(self, p) -> int:
        if p.get("steps") is not None:
            return int(p["steps"]) // self.ratio
        if p.get("delay") is not None:
            d = float(p["delay"])
            if d == 0:
                return 0
            if not is_multiple(d, self.sample_dt):  # validation refuses this; never round it here
                raise ValueError(f"fault '{self.name}': delay {d:g} s is not a whole number of samples of {self.sample_dt:g} s")
            return int(round(d / self.sample_dt))
        return 0

    def on_params(self):
        self.n = self._n(self.params)

    def observe(self, u):
        self.hist.append(u)

    def transform(self, k, t, u):
        h = self.hist
        n = self.n
        return h[-1 - n] if len(h) > n else h[0]


class Dropout(Fault):
    """The value is not updated (the last delivered value is held), each sample with ``probability``."""

    type = "dropout"
    defaults = FAULT_TYPES["dropout"]

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.rng = random.Random(self.seed)

    def transform(self, k, t, u):
        if self.last_out is None:
            return u
        p = self.params["probability"]
        if p >= 1.0 or self.rng.random() < p:
            return self.last_out
        return u


FAULT_CLASSES: dict[str, type[Fault]] = {c.type: c for c in (Gain, Bias, Stuck, Drift, Noise, Delay, Dropout)}


def make_fault(type_: str, name: str, target: str, params=None, schedule=None, seed: int = 0, sample_dt: float = 1.0,
               ratio: int = 1) -> Fault:
    try:
        cls = FAULT_CLASSES[type_]
    except KeyError:
        raise ValueError(f"unknown fault type {type_!r}; expected one of {', '.join(FAULT_CLASSES)}") from None
    return cls(name, target, params, schedule, seed=seed, sample_dt=sample_dt, ratio=ratio)


def from_spec(spec, t0: float, h: float, ratio: int = 1, target: str | None = None) -> Fault:
    """A :class:`Fault` from a :class:`uavcosim.model.FaultSpec`; ``ratio``: macro steps per consumer sample."""
    sched = build_schedule(spec.start, spec.end, spec.events, t0, h)
    return make_fault(spec.type, spec.name, target or str(spec.dst), spec.params, sched, spec.seed, h * ratio, ratio)


class FaultChain:
    """The faults on one connection, applied in declaration order."""

    def __init__(self, faults: list[Fault]):
        self.faults = faults

    def apply(self, k: int, t: float, u: float) -> float:
        for f in self.faults:
            u = f.apply(k, t, u)
        return u
