"""Results on disk: a streaming CSV writer, the fault-event log, metrics.json and the incomplete marker.

``results.csv`` has a header ``time,comp.var,...`` and one row per recorded communication point,
written in batches and flushed as the run goes, so a run that fails keeps every row computed
before the failure. Values are written with Python's shortest round-trip float repr.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RunError

RESULTS_CSV = "results.csv"
METRICS_JSON = "metrics.json"
FAULT_EVENTS_CSV = "fault_events.csv"
INCOMPLETE_MARKER = "INCOMPLETE"


def _fmt(x: float) -> str:
    return repr(x) if math.isfinite(x) else ("nan" if x != x else ("inf" if x > 0 else "-inf"))


class CsvWriter:
    """Append rows (numpy 2-D blocks) to a CSV file; flush after every block."""

    def __init__(self, path: Path | str, columns: list[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "w", newline="", encoding="utf-8")
        self._f.write(",".join(self.columns) + "\n")
        self._f.flush()
        self.rows = 0

    def write_block(self, block: np.ndarray) -> None:
        if len(block) == 0:
            return
        rows = block.tolist()
        try:
            text = "\n".join(",".join(map(repr, r)) for r in rows)
        except Exception:  # pragma: no cover
            text = "\n".join(",".join(map(_fmt, r)) for r in rows)
        self._f.write(text + "\n")
        self._f.flush()
        self.rows += len(rows)

    def close(self) -> None:
        if not self._f.closed:
            self._f.flush()
            try:
                os.fsync(self._f.fileno())
            except OSError:  # pragma: no cover
                pass
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


WRITER_NICENESS = 19  # os.nice increment of the forked results writer (see BackgroundCsvWriter.__init__)


class BackgroundCsvWriter:
    """Like :class:`CsvWriter`, but the number formatting and writing happen in a forked child
    process, on another core: the run only copies raw blocks into a pipe.

    Formatting doubles as text costs about 0.5 us per value, which for the paper's loop (about 45
    columns every macro step) is a quarter of the master's whole budget. The child writes and
    flushes each block as it arrives; if the parent dies, the child still writes everything it
    received and exits on end-of-file. The child says on a third pipe when the file is open
    (:meth:`start` waits for it). A child that cannot write sends its reason back on a
    second pipe and exits non-zero; :meth:`close` (or the next write) raises
    :class:`~uavcosim.errors.RunError` with it, so the run is never reported complete without its
    file. POSIX only (``os.fork``); use :func:`open_writer`. Fork happens in ``__init__``: create
    it before loading FMUs that might start threads.
    """

    _HEADER = 0xFFFFFFFF
    _END = 0xFFFFFFFE  # sent by close(): end-of-file without it means the run's process died

    def __init__(self, path: Path | str):
        import signal
        import struct

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rows = 0
        self.columns: list[str] = []
        self._struct = struct.Struct("<II")
        r, w = os.pipe()
        er, ew = os.pipe()  # child -> parent: why the child failed
        ar, aw = os.pipe()  # child -> parent: one byte once the file is open (start() waits for it)
        pid = os.fork()
        if pid == 0:  # child: never return into the parent's code, never run its atexit handlers
            code = 0
            try:
                os.close(w)
                os.close(er)
                os.close(ar)
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # they stop the run, not the writer
                    signal.signal(s, signal.SIG_IGN)
                # the lowest priority: the run must never wait for its writer. At nice 0 the child,
                # woken by every handed-over block, delayed the paced run's next wake-up past its
                # deadline (a --realtime 10 run: ~100 of 12001 rows late by > 1 ms, every one at a
                # hand-over; at nice 19: 2-5). Busy cores only make the run block on a full pipe.
                os.nice(WRITER_NICENESS)
                self._child(r, aw)
            except BaseException as exc:  # pragma: no cover - runs in the forked process
                code = 1
                try:
                    os.write(ew, f"{type(exc).__name__}: {exc}".encode("utf-8", "replace")[:4000])
                except OSError:
                    pass
            finally:
                os._exit(code)
        os.close(r)
        os.close(ew)
        os.close(aw)
        self._ack = ar
        self._pid = pid
        self._w = w
        self._err = er
        self._failure: str | None = None

    def _child(self, r: int, ack: int) -> None:  # pragma: no cover - runs in the forked process
        st = self._struct
        f = None  # the file is created when the header arrives (not if the run fails before)
        ended, rows, t_last = False, 0, None
        with os.fdopen(r, "rb") as inp:
            try:
                while True:
                    hdr = inp.read(st.size)
                    if len(hdr) < st.size:
                        break
                    nrows, ncols = st.unpack(hdr)
                    if nrows == self._END:
                        ended = True
                        break
                    if nrows == self._HEADER:
                        f = open(self.path, "w", newline="", encoding="utf-8")
                        f.write(inp.read(ncols).decode("utf-8") + "\n")
                        os.write(ack, b"k")
                        os.close(ack)
                    else:
                        data = inp.read(8 * nrows * ncols)
                        if len(data) < 8 * nrows * ncols or f is None:
                            break
                        block = np.frombuffer(data, dtype=np.float64).reshape(nrows, ncols)
                        f.write("\n".join(",".join(map(repr, row)) for row in block.tolist()) + "\n")
                        rows, t_last = rows + nrows, float(block[-1, 0])
                    f.flush()
            finally:
                if f is not None:
                    f.flush()
                    os.fsync(f.fileno())
                    f.close()
        if not ended:
            self._orphaned(rows, t_last)

    def _orphaned(self, rows: int, t_last: float | None) -> None:  # pragma: no cover - runs in the forked process
        """The run's process died without closing the file (an FMU crashed it, or it was killed)."""
        import sys

        upto = f" (up to t = {t_last:.9g} s)" if t_last is not None else ""
        why = (f"the run's process died before the run ended (an FMU crashed it, or it was killed); {self.path} keeps "
               f"the {rows} rows handed over{upto}. A component run with isolation = \"process\" (or `uavcosim run "
               f"--isolation process`) would have kept the run alive: its crash ends the run as 'failed', with a message "
               f"naming it, and metrics.json")
        print(f"uavcosim: {why}", file=sys.stderr, flush=True)
        try:
            mark_incomplete(self.path.parent, why)
        except OSError:
            pass

    def _send(self, payload: bytes) -> None:
        if self._w is None:
            raise self._error()
        view = memoryview(payload)
        try:
            while view:
                n = os.write(self._w, view)
                view = view[n:]
        except OSError:  # the child has gone (it could not write): say why
            self._wait()
            raise self._error() from None

    def start(self, columns: list[str]) -> None:
        """Send the header and wait until the child has the file open: a file that cannot be
        created fails the run here, before its first step, as in-process (not, depending on how
        fast the child is scheduled, at some later write or only at close)."""
        self.columns = list(columns)
        text = ",".join(self.columns).encode("utf-8")
        self._send(self._struct.pack(self._HEADER, len(text)) + text)
        opened = os.read(self._ack, 1)
        os.close(self._ack)
        self._ack = None
        if opened != b"k":  # the child ended without opening the file: its reason is on the error pipe
            self._wait()
            raise self._error()

    def write_block(self, block: np.ndarray) -> None:
        if len(block) == 0:
            return
        block = np.ascontiguousarray(block, dtype=np.float64)
        self._send(self._struct.pack(block.shape[0], block.shape[1]) + block.tobytes())
        self.rows += len(block)

    def close(self) -> None:
        """Wait for the child; RunError if it could not write everything."""
        self._wait()
        if self._failure is not None:
            raise self._error()

    def _wait(self) -> None:
        if self._ack is not None:  # closed before start()
            os.close(self._ack)
            self._ack = None
        if self._w is None:
            return
        try:
            os.write(self._w, self._struct.pack(self._END, 0))
        except OSError:  # the child has gone already; its status says why
            pass
        os.close(self._w)
        self._w = None
        _, status = os.waitpid(self._pid, 0)
        with os.fdopen(self._err, "rb") as f:
            reason = f.read().decode("utf-8", "replace").strip()
        code = os.waitstatus_to_exitcode(status)
        if code != 0 or reason:
            self._failure = reason or f"the writer process exited with status {code}"

    def _error(self) -> RunError:
        return RunError(f"{self.path}: the results could not be written: {self._failure or 'the writer process has ended'}")


class _InProcessWriter(CsvWriter):
    """CsvWriter with the two-phase interface of BackgroundCsvWriter (file created at ``start``);
    a file that cannot be written raises :class:`~uavcosim.errors.RunError`."""

    def __init__(self, path: Path | str):  # noqa: D401 - deliberately not calling CsvWriter.__init__ yet
        self.path = Path(path)
        self.rows = 0
        self._f = None

    def start(self, columns: list[str]) -> None:
        try:
            CsvWriter.__init__(self, self.path, columns)
        except OSError as exc:
            raise RunError(f"{self.path}: the results could not be written: {exc}") from None

    def write_block(self, block: np.ndarray) -> None:
        try:
            CsvWriter.write_block(self, block)
        except OSError as exc:
            raise RunError(f"{self.path}: the results could not be written: {exc}") from None

    def close(self) -> None:
        if self._f is not None:
            try:
                CsvWriter.close(self)
            except OSError as exc:
                raise RunError(f"{self.path}: the results could not be written: {exc}") from None


def open_writer(path: Path | str, background: bool | None = None):
    """A results writer: in a forked child where possible (``background`` None: on Linux, unless
    ``UAVCOSIM_CSV_INPROCESS`` is set), else in this process. Call ``start(columns)``
    once, then ``write_block``, then ``close``."""
    if background is None:  # Linux only: fork is unsafe with some macOS system libraries
        import sys

        background = sys.platform.startswith("linux") and not os.environ.get("UAVCOSIM_CSV_INPROCESS")
    if background:
        try:
            return BackgroundCsvWriter(path)
        except OSError:  # pragma: no cover - no fork possible
            pass
    return _InProcessWriter(path)


def read_results(path: Path | str) -> tuple[list[str], np.ndarray]:
    """(columns, data) of a results.csv (``nan``/``inf`` allowed)."""
    path = Path(path)
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return header, data


def write_fault_events(path: Path | str, events: list[dict[str, Any]]) -> None:
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["time", "fault", "target", "type", "active", "params"])
        for e in events:
            params = ";".join(f"{k}={v}" for k, v in e["params"].items() if v is not None)
            w.writerow([repr(float(e["time"])), e["fault"], e["target"], e["type"], str(e["active"]).lower(), params])


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    return x


def write_metrics(path: Path | str, data: dict[str, Any]) -> None:
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(_jsonable(data), f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def mark_incomplete(out_dir: Path | str, reason: str) -> None:
    Path(out_dir, INCOMPLETE_MARKER).write_text(reason.rstrip() + "\n", encoding="utf-8")


def clear_incomplete(out_dir: Path | str) -> None:
    p = Path(out_dir, INCOMPLETE_MARKER)
    if p.exists():
        p.unlink()
