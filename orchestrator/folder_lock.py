"""One run per output folder: an exclusive ``flock`` on a lock file in the folder, holding the pid.

Why: two runs writing one folder leave one run's results.csv beside the other's metrics.json, or
rows of both interleaved. The lock is taken before the folder is touched and kept until every
output is written; a second run is refused with exit 2, naming the folder and the process that
holds it. The kernel drops a flock when its holders die, so a crashed run never leaves a stale
lock (its file may stay, with the dead pid: it is only read when the lock is held).
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path

from .errors import InputError

LOCK_FILE = ".uavcosim.lock"


class FolderLock:
    """``with FolderLock(folder):`` the run's exclusive use of ``folder`` (created if needed)."""

    def __init__(self, folder: Path | str):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{self.folder}: cannot create the output folder: {exc.strerror or exc}") from None
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise InputError(f"{self.folder}: output folder in use by another run ({holder}; lock file {self.path}); "
                                 "wait for it to end, or choose another --out") from None
            # the previous holder removes the file when it ends: if it did so between our open and
            # our flock, we hold a lock on a file nobody else will see; take the new one instead
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path)  # while still holding it (see acquire)
        except OSError:
            pass
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _holder(fd: int) -> str:
    """'process 1234 (uavcosim run s.toml)' from the lock file and /proc, as far as known."""
    try:
        pid = int(os.pread(fd, 32, 0).decode().strip() or 0)
    except (OSError, ValueError):
        pid = 0
    if not pid:
        return "a process that has not written its pid yet"
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8", "replace").strip()
    except OSError:
        cmd = ""
    return f"process {pid}" + (f": {cmd}" if cmd else "")
