"""The live view's observer: the variables of the scenario's ``[[plots]]``, taken from the signal
vector at a decimated rate into a ring buffer that the page's thread reads.

The loop calls :meth:`LiveFeed.bind`'s observer once per macro step (only when the live view is
on); it keeps one point in ``every`` (about :data:`RATE_HZ` points per simulated second) and
copies those values into the ring: a modulo test per step and an ``np.take`` per kept point,
never a lock or a call into the web server. The page's thread reads the rows below ``n``
(complete: the writer increments ``n`` after a row is written) and stays less than half the
ring behind, so the rows it reads are never being overwritten.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import InputError

RATE_HZ = 50.0  # points per simulated second: a 30 s flight is 1500 points per line, smooth at any zoom a page offers
CAPACITY = 20_000  # points kept for the page (400 s of flight at RATE_HZ; the page shows the last CAPACITY)


class LiveFeed:
    """Values of ``names`` (``comp.var`` as written in the plots) as the run goes.

    After :meth:`bind`: ``ring[i % capacity]`` holds point i (time, then one value per name) for
    i < ``n``; ``events`` is the run's fault-event logs (lists the faults append to as they fire);
    ``t_stop`` the planned end; ``status`` is set by whoever ends the run."""

    def __init__(self, names: list[str], rate_hz: float = RATE_HZ, capacity: int = CAPACITY):
        self.names = list(dict.fromkeys(names))
        self.rate_hz = rate_hz
        self.capacity = capacity
        self.ring = np.full((capacity, 1 + len(self.names)), np.nan)
        self.n = 0
        self.t0 = 0.0
        self.t_stop = 0.0
        self.status = "starting"
        self.fault_logs: list[list[dict]] = []

    def bind(self, system, layout, faults: list) -> Callable[[int, float, np.ndarray], None]:
        """The per-step observer ``observe(k, t, sig)`` for this run's signal layout. ``faults``:
        the run's instantiated faults (their ``log`` lists fill as events happen)."""
        sc = system.scenario
        self.t0, self.t_stop = sc.start_time, sc.stop_time
        self.fault_logs = [f.log for f in faults]
        position = {c: i for i, c in enumerate(layout.columns)}
        idx = []
        for name in self.names:
            column = system.column(name)
            j = position.get(column)
            if j is None or j - 1 >= len(layout.rec_idx):  # not recorded, or read with a typed get per row
                raise InputError(f"{sc.path}: --live: '{name}' is not a recorded numeric variable of the signal vector; "
                                 f"the live view shows the [[plots]] variables, which must be recorded ([record] variables)")
            idx.append(layout.rec_idx[j - 1])
        take_idx = np.array(idx, dtype=np.intp)
        every = max(1, int(round(1.0 / (self.rate_hz * sc.step))))
        ring, cap = self.ring, self.capacity
        self.status = "running"

        def observe(k: int, t: float, sig: np.ndarray) -> None:
            if k % every:
                return
            row = ring[self.n % cap]
            row[0] = t
            np.take(sig, take_idx, out=row[1:])
            self.n += 1  # after the row is complete: the page reads rows below n

        return observe

    def since(self, i: int) -> tuple[np.ndarray, int]:
        """The points from index ``i`` on (at most half the ring: older ones may be overwritten
        while read) and the index to ask from next time."""
        n = self.n
        lo = max(i, n - self.capacity // 2)
        if n <= lo:
            return self.ring[:0], n
        return self.ring[np.arange(lo, n) % self.capacity], n

    def fault_times(self) -> list[float]:
        """Times of the fault events so far (onsets and ends), sorted."""
        return sorted({e["time"] for log in self.fault_logs for e in list(log)})
