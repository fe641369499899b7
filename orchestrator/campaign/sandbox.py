"""A long-lived child process per worker thread that runs the points, so that a bad FMU cannot take
the Dask worker down with it.

Why a child and not the worker itself: an FMU is untrusted native code. A segfault inside the
worker would kill it, and Dask would then reschedule the run elsewhere (``allowed-failures``, a
setting of the scheduler, which on an existing cluster is not ours to change) - a silent retry.
A hang inside a C call cannot be interrupted in-process at all. In a child, a crash is a
return code (a ``crashed`` row) and a timeout is a SIGKILL (a ``timeout`` row); the worker
carries on with a fresh child. The child lives for many runs, so imports and FMU extraction
are paid once, not per run (see benchmarks/bench_campaign.py for the overhead), and it is
replaced after ``max_runs`` runs so that memory stays bounded even if an FMU leaks.

Protocol: pickled requests on the child's stdin, pickled replies on a duplicate of its original
stdout; the child's fd 1 is pointed at its log file, so FMUs that print cannot corrupt it.
"""
from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

_LEN = struct.Struct("<Q")
LOG_TAIL = 2000  # bytes of the child's log quoted when it crashes


def _send(f, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    f.write(_LEN.pack(len(data)) + data)
    f.flush()


def _read_exact(f, n: int) -> bytes:
    buf = b""
    while len(buf) < n:
        chunk = f.read(n - len(buf))
        if not chunk:
            raise EOFError
        buf += chunk
    return buf


def _recv(f) -> Any:
    (n,) = _LEN.unpack(_read_exact(f, _LEN.size))
    return pickle.loads(_read_exact(f, n))


class Sandbox:
    """Runs requests in a child process; ``run`` returns the reply or a crashed/timeout outcome.

    ``max_runs`` (default ``$UAVCOSIM_SANDBOX_MAX_RUNS`` or 200; 0: never) replaces the child after
    that many runs."""

    def __init__(self, log_dir: Path, max_runs: int | None = None):
        self.log_dir = Path(log_dir)
        self.max_runs = int(os.environ.get("UAVCOSIM_SANDBOX_MAX_RUNS", "200")) if max_runs is None else max_runs
        self.proc: subprocess.Popen | None = None
        self.runs = 0

    def start(self) -> None:
        """Start the child now if none runs (else :meth:`run` starts it)."""
        if self.proc is None:
            self._start()

    def _start(self) -> None:
        # The child's output goes to an unnamed temporary file: this side keeps a descriptor to quote
        # its end after a crash, and the file vanishes with the last process holding it.
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.log = tempfile.TemporaryFile(dir=self.log_dir)  # noqa: SIM115 - lives as long as the child
        self.proc = subprocess.Popen([sys.executable, "-P", "-m", "uavcosim.campaign.sandbox"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.log, close_fds=True)
        self.runs = 0

    def ask_to_exit(self) -> None:
        """Close the child's requests: it exits after the one in progress (:meth:`close` waits)."""
        if self.proc is not None:
            try:
                self.proc.stdin.close()
            except OSError:
                pass

    def abandon(self) -> None:
        """Kill the child from another thread while :meth:`run` waits for it: that run returns a
        crashed outcome at once (nobody will use it: the campaign is ending)."""
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.kill()

    def close(self) -> None:
        if self.proc is not None:
            try:
                self.ask_to_exit()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
            self._gone()

    def _kill(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self._gone()

    def _gone(self) -> None:
        """The child has exited: forget it and its output (a crash's message has quoted it already)."""
        self.proc = None
        self.log.close()

    def _log_tail(self) -> str:
        fd = self.log.fileno()
        size = os.fstat(fd).st_size
        return os.pread(fd, LOG_TAIL, max(0, size - LOG_TAIL)).decode(errors="replace").strip()

    def run(self, request: dict, timeout: float) -> dict:
        """The child's reply, or ``{"status": "crashed"|"timeout", "message": ...}``."""
        if self.proc is not None and self.proc.poll() is not None:
            # it died between runs, so no point is lost: e.g. the thread that started it ended
            # (PR_SET_PDEATHSIG follows the starting thread), as a closed in-process cluster's do
            self._gone()
        if self.proc is None or (self.max_runs and self.runs >= self.max_runs):
            self.close()
            self._start()
        self.runs += 1
        proc = self.proc
        try:
            _send(proc.stdin, request)
            ready, _, _ = select.select([proc.stdout], [], [], timeout)
            if not ready:
                self._kill()
                return {"status": "timeout", "message": f"no result within the per-run timeout of {timeout:g} s; the run was killed"}
            return _recv(proc.stdout)
        except (EOFError, BrokenPipeError, OSError):
            code = proc.wait()
            how = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exited with code {code}"
            tail = self._log_tail()
            self._gone()
            return {"status": "crashed", "message": f"the process running the point {how}" + (f"; its last output:\n{tail}" if tail else "")}


def _die_with_parent() -> None:
    """Linux: the kernel kills this child when the worker dies (even by SIGKILL)."""
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _import_the_run_path() -> None:
    """What every run needs, imported before the first request rather than inside it: a child is
    started early (worker.start_sandboxes), so this overlaps the campaign's own start-up."""
    import fmpy.fmi2  # noqa: F401
    import numpy  # noqa: F401

    from .. import api, run_outputs, system  # noqa: F401
    from ..engine import checkpoint, execution  # noqa: F401
    from ..load import load  # noqa: F401


def main() -> None:  # pragma: no cover - runs in the child
    _die_with_parent()
    # Ctrl-C at the terminal reaches the whole process group; the campaign decides what it means,
    # and a run cut short here must not come back as a 'crashed' row
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything printed (by us or an FMU) goes to the log, never into the replies
    sys.stdout = sys.stderr
    requests = sys.stdin.buffer
    from .worker import execute

    _import_the_run_path()

    while True:
        try:
            req = _recv(requests)
        except EOFError:  # the worker closed us, or went away
            return
        _send(replies, execute(req))


if __name__ == "__main__":  # pragma: no cover
    main()
