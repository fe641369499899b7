"""FaultBlock FMU: an actuator fault as a component, to sit on a connection inside an SSP.

y = k(t)·u + b(t), with (k, b) piecewise constant over a schedule of up to four events: before
the first event (k0, b0), from event i on (k_i, b_i). This covers the orchestrator's ``gain``
fault (k, b = 0; inactive = k 1) and ``bias`` fault (k = 1, b; inactive = b 0), with a window or
an event list; ``uavcosim export-ssp`` translates a scenario's faults into these parameters.

Timing is the orchestrator's fault block's: an event at t_i takes effect at the first
communication point t_k >= t_i (tolerance 1e-9·h). It is a sampled feedthrough component:
after ``do_step(t_k, h)`` the output is k(t_k)·u(t_k) + b(t_k), held over [t_k, t_k + h). Like
the orchestrator's faults it is not applied at initialisation (y = u there).

Units: FMI units are static, so the block has to name one. u, y and b are in N.m because the
faults of the paper act on the attitude torques; on another signal the block still computes the
right numbers, but an importer that checks units will (rightly) report the mismatch.

Under Jacobi coupling (libcosim, Ecos, ``coupling = "jacobi"``) the block is one more feedthrough
stage, so the signal it sits on gets one extra macro step of delay (docs/external-tools.md).
"""
from __future__ import annotations

from math import isfinite

from .base import UavComponent

MAX_EVENTS = 4


class FaultBlock(UavComponent):
    description = ("Fault block on one signal: y = k(t) u + b(t), k and b piecewise constant over "
                   "up to 4 scheduled events (loss of effectiveness, bias)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.integer_parameter("n_events", 0, f"Number of scheduled events used (0..{MAX_EVENTS}); "
                                              "events beyond it are ignored", allowed=(0, MAX_EVENTS))
        self.parameter("k0", 1.0, "1", "Gain before the first event (1: no loss of effectiveness)")
        self.parameter("b0", 0.0, "N.m", "Bias before the first event")
        for i in range(1, MAX_EVENTS + 1):
            self.parameter(f"t{i}", 0.0, "s", f"Time of event {i}: from the first step with t_k >= t{i} on, "
                                               f"k = k{i} and b = b{i} (times must increase)")
            self.parameter(f"k{i}", 1.0, "1", f"Gain from event {i} on")
            self.parameter(f"b{i}", 0.0, "N.m", f"Bias from event {i} on")
        self.input("u", 0.0, "N.m", "Clean signal (the producer's output)")
        self.output("y", 0.0, "N.m", "Faulted signal (to the consumer's input): k u + b",
                    depends_on=("u",))
        self._times: tuple[float, ...] = ()
        self._values: tuple[tuple[float, float], ...] = ()

    def check_parameters(self) -> None:
        n = self.n_events
        names = ["k0", "b0"] + [f"{p}{i}" for i in range(1, n + 1) for p in "tkb"]
        self.require_finite(*names)
        times = self._event_times()
        for a, b in zip(times, times[1:]):
            if not b > a:
                self.fail(f"event times must increase, got {', '.join(f'{t:g}' for t in times)}")

    def _event_times(self) -> tuple[float, ...]:
        return tuple(float(getattr(self, f"t{i}")) for i in range(1, self.n_events + 1))

    def derive(self) -> None:
        n = self.n_events
        self._times = self._event_times()
        self._values = ((float(self.k0), float(self.b0)),) + tuple(
            (float(getattr(self, f"k{i}")), float(getattr(self, f"b{i}"))) for i in range(1, n + 1))

    def compute_outputs(self) -> None:
        if not isfinite(self.u):
            self.fail(f"input u is not finite: {self.u!r}")
        self.y = self.u  # faults act from the first sample on, not at initialisation

    def step(self, t: float, h: float) -> None:
        u = self.u
        if not isfinite(u):
            self.fail(f"input u is not finite: {u!r}")
        limit = t + 1e-9 * h
        i = 0
        for ti in self._times:
            if ti <= limit:
                i += 1
            else:
                break
        k, b = self._values[i]
        self.y = k * u + b
