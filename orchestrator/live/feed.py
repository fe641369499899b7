"""The live view's feed: the variables of the scenario's ``[[plots]]``, taken from the signal
vector at a decimated rate into a ring buffer that the page's thread reads.

:meth:`LiveFeed.hook` is the run's step hook (engine/ticks.py, after pacing and telemetry, so a
paced run's page moves with the wall clock): it asks for one row in ``every`` (about
:data:`RATE_HZ` points per simulated second) and for the final row wherever it falls, and copies
those values into the ring: an ``np.take`` per kept point, never a lock or a call into the web
server; the loop's other steps pay nothing for it beyond the ticks' integer comparison. The
page's thread reads the rows below ``n`` (complete: the writer increments ``n`` after a row is
written) and stays less than half the ring behind, so the rows it reads are never being overwritten.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

RATE_HZ = 50.0  # points per simulated second: a 30 s flight is 1500 points per line, smooth at any zoom a page offers
CAPACITY = 20_000  # points kept for the page (400 s of flight at RATE_HZ; the page shows the last CAPACITY)


class LiveFeed:
    """Values of ``names`` (``comp.var`` as written in the plots) as the run goes.

    After :meth:`hook`: ``ring[i % capacity]`` holds point i (time, then one value per name) for
    i < ``n``; ``events`` is the run's fault-event logs (lists the faults append to as they fire);
    ``t_stop`` the planned end; ``status`` and ``ending`` are set by whoever ends the run."""

    def __init__(self, names: list[str], rate_hz: float = RATE_HZ, capacity: int = CAPACITY):
        self.names = list(dict.fromkeys(names))
        self.rate_hz = rate_hz
        self.capacity = capacity
        self.ring = np.full((capacity, 1 + len(self.names)), np.nan)
        self.n = 0
        self.t0 = 0.0
        self.t_stop = 0.0
        self.status = "starting"
        self.ending: str | None = None  # how the run ended, in one line (set with status "run over")
        self.fault_logs: list[list[dict]] = []

    def hook(self, system, layout, sig: np.ndarray, faults: list) -> LiveHook:
        """The step hook that feeds this ring from ``sig`` (this run's signal vector, laid out by
        ``layout``). ``faults``: the run's instantiated faults (their ``log`` lists fill as events
        happen). InputError naming the variable if a plotted one is not in the signal vector."""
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
        every = max(1, int(round(1.0 / (self.rate_hz * sc.step))))
        self.status = "running"
        return LiveHook(self, sig, np.array(idx, dtype=np.intp), every)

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


class LiveHook:
    """The step hook (engine/ticks.py) that copies row k of the signal vector into ``feed``'s ring
    at every ``every``-th step (k = 0, every, 2 every, ...: the same grid whatever step a resumed
    run starts at) and at the final row (``last_row``)."""

    block = None  # nothing for metrics.json: what the page showed is in results.csv
    last_row = True  # the page must end where the run ended, on the grid or not

    def __init__(self, feed: LiveFeed, sig: np.ndarray, take_idx: np.ndarray, every: int):
        self.feed, self.sig, self.take_idx, self.every = feed, sig, take_idx, every
        self.k_prev = -1

    def first(self, k0: int) -> int:
        return -(-k0 // self.every) * self.every  # the first multiple of `every` >= k0

    def at(self, k: int, t: float) -> int:
        if k != self.k_prev:  # a run a component ended is ticked twice at its last step: one point
            feed = self.feed
            row = feed.ring[feed.n % feed.capacity]
            row[0] = t
            np.take(self.sig, self.take_idx, out=row[1:])
            feed.n += 1  # after the row is complete: the page reads rows below n
            self.k_prev = k
        return (k // self.every + 1) * self.every

    def report(self) -> dict:
        return {}

    def warning(self) -> str | None:
        return None

    def close(self) -> None:
        pass
