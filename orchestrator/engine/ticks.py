"""The loop's one hook for what acts on a run while it goes: pacing to the wall clock
(:mod:`.realtime`), telemetry (:mod:`uavcosim.mavlink`), the live view (:mod:`uavcosim.live.feed`),
any observer of rows as they happen.

The hot loop calls ``tick_k = ticks(k, t)`` when ``k == tick_k``, right after row k is recorded
(the signal vector then holds exactly row k: the values at t_k); ``tick_k`` is -1 when no hook
is on, so a run without them pays one integer comparison per step (the same as the checkpoints'
hook). Each hook says at which step it wants to be called next: pacing every step, telemetry at
its own rate, so an unpaced run with telemetry calls in only at the rows it sends. The final row
(at the stop time, or where a component ended the run) is ticked by the execution after the loop
(:meth:`Ticks.last`): to the hooks due at it, and to those with ``last_row`` true even when their
grid misses it (the live view: its page must end where the run ended).

A hook is an object with ``first(k0) -> int`` (the first step index >= k0 it wants), ``at(k, t)
-> int`` (act at row k, time t; return the next index it wants, > k), and for the end of the run
``block`` (its key in metrics.json; None: no block), ``report() -> dict`` (that block), ``warning() -> str | None``
(what the run should warn about) and ``close()``. Hooks are called in the order given: the pacer
first, so that what follows it (telemetry, the live view) goes out when the row is released.
"""
from __future__ import annotations

import gc
from typing import Any, Protocol

from .realtime import keep_up_warning


class StepHook(Protocol):
    block: str | None
    last_row: bool  # called at the final row even when its own grid misses it

    def first(self, k0: int) -> int: ...

    def at(self, k: int, t: float) -> int: ...

    def report(self) -> dict[str, Any]: ...

    def warning(self) -> str | None: ...

    def close(self) -> None: ...


class Ticks:
    """Dispatches the loop's tick to the hooks due at that step; ``due`` is the next step index any hook wants."""

    def __init__(self, hooks: list[StepHook], k0: int):
        self.hooks = hooks
        self.next = [h.first(k0) for h in hooks]
        self.due = min(self.next)

    def __call__(self, k: int, t: float) -> int:
        nxt = self.next
        for i, h in enumerate(self.hooks):
            if nxt[i] == k:
                nxt[i] = h.at(k, t)
        self.due = min(nxt)
        return self.due

    def last(self, k: int, t: float) -> None:
        """The run's final row, k = the steps done: the hooks due at k, and those with ``last_row``."""
        for i, h in enumerate(self.hooks):
            if self.next[i] == k or h.last_row:
                self.next[i] = h.at(k, t)
        self.due = min(self.next)


class PacingHook:
    """A :class:`~uavcosim.engine.realtime.Pacer` as a hook: every row is released on its deadline.

    While it paces, the objects that exist when the loop starts are frozen out of the cyclic
    garbage collector (``gc.freeze``): a full collection walks every object of the process (fmpy,
    numpy, ...) and took 130 ms here in the middle of a paced 10 s run; frozen, the collections see
    only the objects made since (no full collection in the same run). ``close`` unfreezes them."""

    block = "realtime"
    last_row = False  # due at every row, the last one too

    def __init__(self, pacer):
        self.pacer = pacer

    def first(self, k0: int) -> int:
        gc.freeze()
        return k0

    def at(self, k: int, t: float) -> int:
        self.pacer.release(t)
        return k + 1

    def report(self) -> dict[str, Any]:
        return self.pacer.report()

    def warning(self) -> str | None:
        return keep_up_warning(self.report())

    def close(self) -> None:
        gc.unfreeze()
