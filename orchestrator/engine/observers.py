"""Observers of a run: the recorder (rows, divergence check, hand-off to the results writer) and
the profiler. Progress is a plain callback ``progress(k, n_steps)`` (e.g.
:class:`uavcosim.progress.Progress`); the CSV writers are in :mod:`uavcosim.results`.
"""
from __future__ import annotations

import shutil
import tempfile
import time as _time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RunError


class Recorder:
    """Recorded rows between flushes: a preallocated batch, checked for divergence every few rows
    and handed to the writer when full or at the end. The flushed rows are kept in memory only
    when ``keep`` (a run without results.csv); ``store`` receives the columns the metrics and
    plots need, so a long run with a file does not grow in memory."""

    FLUSH_ROWS = 500  # rows per write to results.csv
    CHECK_ROWS = 25  # rows per divergence check (a multiple divides FLUSH_ROWS)

    def __init__(self, columns: list[str], n_recorded: int, bound: float, writer, rows: int | None = None,
                 keep: bool = True, store: ColumnStore | None = None):
        rows = rows or self.FLUSH_ROWS
        self.columns = columns
        # room for `rows` and 2 more: the final row and the row where a terminating component
        # ended (engine/execution.py), both recorded after the loop's last flush
        self.batch = np.empty((rows + 2, len(columns)))
        self.rows = [self.batch[i, 1:1 + n_recorded] for i in range(rows + 2)]  # preallocated row views
        self.tcol = self.batch[:, 0]
        self.size = rows
        self.bound = bound
        self.writer = writer
        self.blocks: list[np.ndarray] = []
        self.keep = keep
        self.store = store
        self.n_flushed = 0  # rows handed on so far
        self.t_last: float | None = None  # the time of the last row handed on
        self.nb = 0  # rows filled
        self.checked = 0  # rows already checked for divergence
        self.handed = 0  # rows already handed to the writer (at each check: a crash loses at most CHECK_ROWS)
        self.bad_t: float | None = None

    def check(self) -> str | None:
        """Divergence check of the unchecked rows; on a hit, drop the rows after it."""
        nb, lo = self.nb, self.checked
        self.checked = nb
        if nb <= lo:
            return None
        blk = self.batch[lo:nb, 1:]
        ok = np.abs(blk) <= self.bound  # False for nan too
        if ok.all():
            self._hand_over(nb)
            return None
        i, j = np.argwhere(~ok)[0]
        self.nb = self.checked = lo + int(i) + 1
        self.bad_t = float(self.tcol[lo + i])
        return f"'{self.columns[j + 1]}' = {float(blk[i, j])!r} at t = {self.bad_t:.9g} s (bound {self.bound:g})"

    def _hand_over(self, nb: int) -> None:
        """Rows up to ``nb`` (checked) to the writer now: if this process dies (an FMU crashes in it),
        the forked writer still writes them."""
        if nb > self.handed:
            self._write(self.batch[self.handed:nb])
            self.handed = nb

    def _write(self, block: np.ndarray) -> None:
        """A writer that fails is dropped (its RunError propagates once); from then on the rows
        have no file, so they are kept in memory."""
        if self.writer is not None:
            try:
                self.writer.write_block(block)
            except RunError:
                self.writer = None
                self.keep = True
                raise

    def flush(self) -> None:
        """Hand the filled rows on (kept in memory if ``keep``, to the column store, to the
        writer those not handed yet); the batch starts empty again."""
        nb, handed = self.nb, self.handed
        blk = self.batch[:nb].copy() if nb else None
        self.nb = self.checked = self.handed = 0
        if blk is not None:
            self._take(blk, handed)

    def _take(self, blk: np.ndarray, handed: int = 0) -> None:
        """Rows that leave the batch: counted, stored, written (from row ``handed`` on: those
        before are with the writer already) and, if ``keep``, kept in memory."""
        self.n_flushed += len(blk)
        self.t_last = float(blk[-1, 0])
        if self.store is not None:
            self.store.append(blk)
        try:
            if len(blk) > handed:
                self._write(blk[handed:])
        finally:
            if self.keep:  # also after a failed write: _write has set keep, the rows have no file
                self.blocks.append(blk)

    def check_and_flush(self) -> str | None:
        bad = self.check()
        self.flush()
        return bad

    def snapshot(self) -> tuple[np.ndarray, int, int]:
        """For a checkpoint: every row so far, how many of them are not flushed yet, how many of
        those are checked for divergence. Needs the rows in memory (``keep``: a run that saves
        checkpoints keeps them, engine/execution.py)."""
        if not self.keep:
            raise RunError("a checkpoint needs every recorded row, and this run does not keep them in memory")
        rows = np.vstack(self.blocks + [self.batch[:self.nb]]) if self.blocks else self.batch[:self.nb].copy()
        return rows, self.nb, self.checked

    def restore(self, rows: np.ndarray, pending: int, checked: int) -> None:
        """Continue from a :meth:`snapshot`: the flushed rows are kept and written again (the
        resumed run's results.csv is the whole run's), the pending ones go back into the batch."""
        if rows.ndim != 2 or rows.shape[1] != self.batch.shape[1] or not 0 <= checked <= pending <= min(len(rows), self.size - 1):
            raise RunError(f"recorded rows of shape {rows.shape} (pending {pending}, checked {checked}) do not fit "
                           f"this run's {self.batch.shape[1]} columns")
        done = len(rows) - pending
        self.batch[:pending] = rows[done:]
        self.nb, self.checked, self.handed = pending, checked, 0  # this run's writer has none of them yet
        if done:
            self._take(rows[:done].copy())

    def data(self) -> np.ndarray:
        return np.vstack(self.blocks) if self.blocks else np.zeros((0, max(1, len(self.columns))))


class ColumnStore:
    """Some columns of the recorded rows, each appended to its own raw float64 file as the run
    goes and read back whole, one at a time, afterwards: the values are the recorded ones bit for
    bit (so metrics over them equal metrics over rows kept in memory), and memory holds a few
    columns at a time instead of every row. Lives in a hidden temporary folder that
    :meth:`remove` deletes."""

    def __init__(self, parent: Path, columns: list[str], wanted: list[str]):
        index = {c: i for i, c in enumerate(columns)}
        self.wanted = [c for c in dict.fromkeys(["time", *wanted]) if c in index]
        self.idx = [index[c] for c in self.wanted]
        parent.mkdir(parents=True, exist_ok=True)
        self.dir = Path(tempfile.mkdtemp(prefix=".columns-", dir=parent))
        self.files = {c: open(self.dir / f"{i}.f64", "wb") for i, c in enumerate(self.wanted)}
        self.rows = 0

    def append(self, block: np.ndarray) -> None:
        for c, i in zip(self.wanted, self.idx):
            self.files[c].write(np.ascontiguousarray(block[:, i]).tobytes())
        self.rows += len(block)

    def __contains__(self, column: str) -> bool:
        return column in self.files and not self.files[column].closed

    def column(self, column: str) -> np.ndarray:
        f = self.files[column]
        f.flush()
        return np.fromfile(f.name, dtype=np.float64)

    def remove(self) -> None:
        for f in self.files.values():
            f.close()
        shutil.rmtree(self.dir, ignore_errors=True)


class Profiler:
    """Time inside FMI calls: wraps each slot's FMI functions with a timer, so that the loop that
    runs is the same loop, the same statuses and warnings, only slower by the timers."""

    NOTE = "profiling adds two perf_counter calls per FMI call; overhead includes them"

    def __init__(self):
        self.times: dict[str, list] = {}  # component -> [set_s, do_step_s, get_s, do_step calls]

    def wrap(self, slots: dict) -> None:
        for name, cp in slots.items():
            acc = self.times[name] = [0.0, 0.0, 0.0, 0]
            cp.b_set = _timed(cp.b_set, acc, 0)
            cp.b_step = _timed(cp.b_step, acc, 1, count=True)
            cp.b_get = _timed(cp.b_get, acc, 2)
            cp.io_in = [(_timed(fn, acc, 0), *rest) for fn, *rest in cp.io_in]
            cp.io_out = [(_timed(fn, acc, 2), *rest) for fn, *rest in cp.io_out]

    def report(self, loop_time: float, steps: int) -> dict[str, Any]:
        per = {}
        fmu_total = 0.0
        for n, (s, d, g, calls) in self.times.items():
            fmu_total += s + d + g
            per[n] = {"set_s": s, "do_step_s": d, "get_s": g, "calls": calls, "us_per_call": 1e6 * (s + d + g) / max(1, calls)}
        overhead = loop_time - fmu_total
        return {
            "loop_s": loop_time, "fmu_s": fmu_total, "overhead_s": overhead, "steps": steps,
            "overhead_us_per_step": 1e6 * overhead / max(1, steps),
            "fmu_us_per_step": 1e6 * fmu_total / max(1, steps),
            "components": per, "note": self.NOTE,
        }


def _timed(fn, acc: list, i: int, count: bool = False):
    pc = _time.perf_counter

    def call(*args):
        a = pc()
        code = fn(*args)
        acc[i] += pc() - a
        if count:
            acc[3] += 1
        return code

    return call
