"""A progress indicator on stderr: a bar on a TTY; on a pipe, a line every 10 % once the run is long."""
from __future__ import annotations

import sys
import time


class Progress:
    """Callable ``(k, n)`` for the ``progress`` hook of :func:`uavcosim.api.run_scenario`."""

    LONG_S = 3.0  # a non-TTY gets lines only for runs longer than this

    def __init__(self, label: str = "", stream=None, enabled: bool = True, width: int = 30):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label = label
        self.width = width
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.last_decile = -1
        self.drawn = False

    def __call__(self, k: int, n: int) -> None:
        if not self.enabled or n <= 0:
            return
        now = time.perf_counter()
        frac = k / n
        elapsed = now - self.t0
        if self.tty:
            if now - self.last < 0.1 and k < n:
                return
            self.last = now
            if elapsed < 0.5 and k < n and not self.drawn:
                return  # short runs: no bar at all
            fill = int(self.width * frac)
            eta = elapsed / frac - elapsed if frac > 0 else 0.0
            self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {100 * frac:5.1f}%  {elapsed:6.1f}s  eta {eta:5.1f}s")
            self.stream.flush()
            self.drawn = True
        elif elapsed > self.LONG_S:
            d = int(10 * frac)
            if d > self.last_decile:
                self.last_decile = d
                self.stream.write(f"{self.label} {100 * frac:.0f}% ({elapsed:.1f}s)\n")
                self.stream.flush()

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
