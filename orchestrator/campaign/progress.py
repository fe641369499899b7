"""The campaign's progress line on stderr: done/total, counts by status, elapsed time, the rate
(runs per minute, this invocation's) and an estimate of the rest (why not tqdm or rich:
uavcosim/progress.py)."""
from __future__ import annotations

import math
import time

from ..progress import Progress

STATUS_ORDER = ("complete", "diverged", "failed", "timeout", "crashed")


class CampaignProgress(Progress):
    """``update(status)`` after each finished run; a redrawn bar on a TTY, a line every 10 % (or 30 s) on a pipe.
    (The stream, TTY detection and ``close`` are those of a single run's :class:`~uavcosim.progress.Progress`.)"""

    def __init__(self, label: str, total: int, already: list[str] | None = None, stream=None, enabled: bool = True,
                 width: int = 24):
        super().__init__(label=label, stream=stream, enabled=enabled and total > 0, width=width)
        self.total = total
        self.counts: dict[str, int] = {}
        for s in already or []:
            self.counts[s] = self.counts.get(s, 0) + 1
        self.before = len(already or [])  # finished in an earlier invocation: not part of the rate
        self.last_draw = 0.0

    @property
    def done(self) -> int:
        return sum(self.counts.values())

    def line(self) -> str:
        done, elapsed = self.done, time.perf_counter() - self.t0
        ran = done - self.before
        eta = elapsed / ran * (self.total - done) if ran else float("nan")
        fill = int(self.width * done / self.total)
        statuses = sorted(self.counts, key=lambda s: STATUS_ORDER.index(s) if s in STATUS_ORDER else 99)
        counts = "  ".join(f"{s} {self.counts[s]}" for s in statuses)
        eta_text = "eta -" if math.isnan(eta) else f"eta {eta:.0f} s"
        rate = f"{60 * ran / elapsed:.3g} runs/min, " if ran and elapsed > 0 else ""
        return (f"{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total}  {counts}  "
                f"| {elapsed:.0f} s, {rate}{eta_text}")

    def update(self, status: str) -> None:
        self.counts[status] = self.counts.get(status, 0) + 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            if now - self.last_draw < 0.2 and self.done < self.total:
                return
            self.last_draw = now
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.drawn = True
        else:
            decile = int(10 * self.done / self.total)
            if decile > self.last_decile or now - self.last_draw > 30:
                self.last_decile, self.last_draw = decile, now
                self.stream.write(self.line() + "\n")
        self.stream.flush()
