"""Toy components for testing the base class and the build before the real components exist.

The module name is unique to this project on purpose: it is bundled into the toy FMUs as a
top-level module, and all pythonfmu FMUs in one process share ``sys.modules``.
"""
from uavcosim_fmus.components.base import UavComponent


class ToyGain(UavComponent):
    description = "Test fixture: y = gain * u, plus a step counter; fails on request."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("gain", 2.0, "1", "Gain from u to y", tunable=True)
        self.parameter("mass", 1.0, "kg", "A parameter that must be positive")
        self.parameter("fail_at", -1.0, "s", "If >= 0: step raises ComponentError once t >= fail_at")
        self.parameter("crash_at", -1.0, "s", "If >= 0: step divides by zero once t >= crash_at")
        self.integer_parameter("mode", 0, "0: y = gain*u, 1: y = gain*u + 1")
        self.input("u", 0.0, "m/s", "Input signal")
        self.input("v", 0.0, "N", "Unused input (no output depends on it)")
        self.output("y", 0.0, "m/s", "gain * u (+1 in mode 1)", depends_on=("u",))
        self.output("count", 0.0, "1", "Number of completed steps", depends_on=())
        self.output("time", 0.0, "s", "End time of the last step", depends_on=())
        self.default_step = 0.005

    def check_parameters(self):
        if not self.mass > 0:
            self.fail(f"mass must be > 0, got {self.mass!r}")

    def compute_outputs(self):
        self.y = self.gain * self.u + (1.0 if self.mode == 1 else 0.0)

    def step(self, t, h):
        if self.fail_at >= 0 and t >= self.fail_at:
            self.fail(f"requested failure: fail_at={self.fail_at}")
        if self.crash_at >= 0 and t >= self.crash_at:
            self.y = 1.0 / 0.0
        self.require_finite("u")
        self.compute_outputs()
        self.count += 1.0
        self.time = t + h


class ToyBadUnit(UavComponent):
    description = "Test fixture with an unknown unit."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", 1.0, "furlong/fortnight", "Speed in silly units")
        self.output("y", 0.0, "1", "Output", depends_on=())

    def step(self, t, h):
        pass
