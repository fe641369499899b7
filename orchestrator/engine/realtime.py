"""Real-time pacing: results released on absolute deadlines of a monotonic clock, and how late each was.

Row k of a run (its values at the communication point t_k, docs/scenario-format.md) is released at

    deadline_k = start + (t_k - t_first) / factor        (s of the monotonic clock)

where ``start`` is the clock when the first row of this run (t_first) was released. Deadlines are
absolute, computed from t_k, never from the previous release: a late step does not shift the
ones after it, so the run does not drift (its end is ``(t_end - t_first) / factor`` after its
start, up to the lateness of the last release). A step whose computation ends after its deadline
is released at once (an *overrun*) and the next deadlines stay where they were: a run that falls
behind catches up if it can, it never skips steps.

Waiting: :func:`sleep_until` sleeps (``time.sleep``, which on Linux is ``clock_nanosleep`` on
CLOCK_MONOTONIC) until ``SPIN_S`` before the deadline (at most a quarter of the step's budget
h / factor: a fast factor must not spin all the time, where SCHED_FIFO's real-time throttling
would stop it for 50 ms a second), then spins on the clock: a sleep alone wakes up some 40-115 us
late (the kernel's timer slack and wake-up latency), the spin lands within a microsecond
(docs/live.md). Sleeps are cut into slices of at most ``SLICE_S`` so that a signal (SIGINT, ...)
ends a slow run within that time.

Pure logic: the clock and the sleep are parameters, so the tests drive a fake clock.
"""
from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from typing import Any

from ..interrupts import STOP

SPIN_S = 0.0005  # s: spin on the clock for the last half millisecond before a deadline
SLICE_S = 0.1  # s: the longest single sleep (a signal is acted on within this)
LATE_S = 0.001  # s: a release later than this after its deadline counts as late


def sleep_until(deadline: float, clock: Callable[[], float], sleep: Callable[[float], None], spin: float | None = None) -> float:
    """Wait until ``clock() >= deadline`` (s); return the clock then. Sleeps until ``spin`` s
    (default SPIN_S) before it (in slices of at most SLICE_S; returns early when a signal is
    pending), then spins."""
    spin = SPIN_S if spin is None else spin
    now = clock()
    while deadline - now > spin:
        sleep(min(deadline - now - spin, SLICE_S))
        now = clock()
        if STOP.signum:  # the loop raises Interrupted after this step
            return now
    while now < deadline:
        now = clock()
    return now


class LatenessStats:
    """Lateness samples (s, >= 0) in bounded memory: count, maximum, and a histogram with bins
    of 2 % relative width from 100 ns up (below: one bin), so that percentiles are known to 2 %
    (reported as the upper edge of their bin: never below the true value) whatever the run's length."""

    FLOOR = 1e-7  # s: the first bin holds everything below
    RATIO = 1.02
    BINS = 1 + math.ceil(math.log(1e4 / FLOOR) / math.log(RATIO))  # up to 10^4 s

    def __init__(self):
        self.counts = [0] * self.BINS
        self.n = 0
        self.max = 0.0

    def add(self, x: float) -> None:
        self.n += 1
        if x > self.max:
            self.max = x
        i = 0 if x < self.FLOOR else min(self.BINS - 1, 1 + int(math.log(x / self.FLOOR) / math.log(self.RATIO)))
        self.counts[i] += 1

    def upper_edge(self, i: int) -> float:
        return self.FLOOR * self.RATIO ** i

    def percentile(self, q: float) -> float:
        """The q-th percentile (0 < q <= 100), to 2 % above; 0 without samples."""
        if not self.n:
            return 0.0
        rank = math.ceil(q / 100 * self.n)
        seen = 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= rank:
                return min(self.upper_edge(i), self.max)
        return self.max


class Pacer:
    """Releases rows on absolute deadlines (``factor`` simulated seconds per wall second) and
    measures each release: lateness (release - deadline), overruns (the deadline had passed
    when the row was ready), the busy time between releases (the computation of the steps)."""

    def __init__(self, factor: float, step: float, *, clock: Callable[[], float] = _time.perf_counter,
                 sleep: Callable[[float], None] = _time.sleep, spin: float | None = None, late: float = LATE_S):
        if not factor > 0 or not math.isfinite(factor):
            raise ValueError(f"realtime factor must be a finite number > 0, got {factor!r}")
        self.factor, self.step = factor, step  # step: the macro step h (s)
        self.clock, self.sleep, self.spin, self.late = clock, sleep, spin, late
        self.stats = LatenessStats()
        self.start: float | None = None  # the clock at the first release
        self.t_first = 0.0  # simulated time of the first release
        self.t_last = 0.0
        self.released = 0.0  # the clock at the last release
        self.overruns = 0
        self.steps_late = 0
        self.busy = 0.0  # s between a release and the next row being ready (the steps' computation)

    def deadline(self, t: float) -> float:
        return self.start + (t - self.t_first) / self.factor

    def release(self, t: float) -> float:
        """Wait for the deadline of the row at simulated time ``t`` (s); returns its lateness (s)."""
        ready = self.clock()
        if self.start is None:  # the first row: the run's clock starts now
            self.start, self.t_first, self.released = ready, t, ready
        self.busy += ready - self.released
        deadline = self.deadline(t)
        if ready >= deadline:
            if ready > deadline:
                self.overruns += 1
            now = ready
        else:
            spin = SPIN_S if self.spin is None else self.spin
            now = sleep_until(deadline, self.clock, self.sleep, min(spin, self.step / self.factor / 4))
        lateness = max(0.0, now - deadline)
        self.stats.add(lateness)
        if lateness > self.late:
            self.steps_late += 1
        self.released, self.t_last = now, t
        return lateness

    def report(self) -> dict[str, Any]:
        """metrics.json's ``realtime`` block (times in s)."""
        s = self.stats
        elapsed = (self.released - self.start) if self.start is not None else 0.0
        expected = (self.t_last - self.t_first) / self.factor
        releases = max(0, s.n - 1)  # busy time is counted between releases
        return {
            "factor": self.factor,
            "steps": s.n,
            "steps_late": self.steps_late,
            "late_threshold_s": self.late,
            "lateness_p50_s": s.percentile(50),
            "lateness_p99_s": s.percentile(99),
            "lateness_max_s": s.max,
            "overruns": self.overruns,
            "expected_s": expected,
            "elapsed_s": elapsed,
            "end_error_s": elapsed - expected,
            "budget_per_step_s": self.step / self.factor,
            "busy_per_step_s": self.busy / releases if releases else 0.0,
        }


def keep_up_warning(block: dict[str, Any]) -> str | None:
    """The warning of a paced run that did not keep up: rows late by more than LATE_S, or steps
    that take longer on average than their budget (None if neither)."""
    slow = block["busy_per_step_s"] > block["budget_per_step_s"]
    if not block["steps_late"] and not slow:
        return None
    why = ""
    if slow:
        why = (f"; a macro step takes {1e6 * block['busy_per_step_s']:.0f} us on average and the budget at this factor is "
               f"{1e6 * block['budget_per_step_s']:.0f} us: this machine cannot run this system at x{block['factor']:g}")
    return (f"realtime x{block['factor']:g}: {block['steps_late']} of {block['steps']} steps were released more than "
            f"{1e3 * block['late_threshold_s']:g} ms after their deadline (max {1e3 * block['lateness_max_s']:.3g} ms, "
            f"{block['overruns']} overruns; ended {1e3 * block['end_error_s']:.3g} ms late){why}")
