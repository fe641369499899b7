"""A modified build of PositionPD, for the tests that each FMU runs its own bundled code.

Its thrust is the original's plus 1 mN, and a step at t >= 2 s fails on purpose: an importer that
ran the working tree's (or another FMU's) PositionPD instead would show neither.
"""
from uavcosim_fmus.components.position_pd import PositionPD as _Original

THRUST_OFFSET = 0.001  # small: the closed loop must still fly until FAIL_AT
FAIL_AT = 2.0


class PositionPD(_Original):
    def compute_outputs(self) -> None:
        super().compute_outputs()
        self.thrust += THRUST_OFFSET

    def step(self, t: float, h: float) -> None:
        if t >= FAIL_AT:
            self.fail(f"the modified PositionPD build fails at t >= {FAIL_AT} s, as designed")
        super().step(t, h)
