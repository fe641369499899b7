"""A progress indicator on stderr: a bar on a TTY; on a pipe, a line every 10 % once the run is long.
Both say the rate: simulated seconds per wall second (the realtime factor so far) when the macro
step is known, else macro steps per second; and the bar an estimate of the time left.

Why our own and not tqdm or rich: off a terminal (CI, a service, ``2> log``) tqdm keeps writing
carriage-return redraws into the file and rich draws nothing until the end; what a log wants is a
plain line every 10 %, which this writes. The rate a run's user reads is the realtime factor,
not iterations per second, and a campaign's line carries counts by status: both would be
formatting on top of either library, for a dependency that replaces some fifty lines."""
from __future__ import annotations

import sys
import time


class Progress:
    """Callable ``(k, n)`` for the ``progress`` hook of :func:`uavcosim.api.run_scenario`."""

    LONG_S = 3.0  # a non-TTY gets lines only for runs longer than this

    def __init__(self, label: str = "", stream=None, enabled: bool = True, width: int = 30, step: float | None = None):
        self.step = step  # the macro step (s): the rate in simulated seconds per wall second
        self.first: tuple[int, float] | None = None  # (k, time) of the first call: a resumed run's rate is its own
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
        if self.first is None:
            self.first = (k, now)
        if self.tty:
            if now - self.last < 0.1 and k < n:
                return
            self.last = now
            if elapsed < 0.5 and k < n and not self.drawn:
                return  # short runs: no bar at all
            fill = int(self.width * frac)
            eta = elapsed / frac - elapsed if frac > 0 else 0.0
            self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {100 * frac:5.1f}%  {elapsed:6.1f}s  "
                              f"eta {eta:5.1f}s  {self.rate(k, now)}\x1b[K")
            self.stream.flush()
            self.drawn = True
        elif elapsed > self.LONG_S:
            d = int(10 * frac)
            if d > self.last_decile:
                self.last_decile = d
                self.stream.write(f"{self.label} {100 * frac:.0f}% ({elapsed:.1f}s, {self.rate(k, now)})\n")
                self.stream.flush()

    def rate(self, k: int, now: float) -> str:
        """'x12.3 real time' (simulated per wall second), or 'N steps/s', since the first call."""
        k0, t0 = self.first or (k, now)
        dt = now - t0
        if dt <= 0 or k <= k0:
            return "rate -"
        if self.step:
            return f"x{(k - k0) * self.step / dt:.3g} real time"
        return f"{(k - k0) / dt:.3g} steps/s"

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
