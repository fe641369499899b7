"""One run per output folder (uavcosim.folder_lock): a second holder is refused naming the folder
and the process; released, the folder is free again and the lock file gone."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from uavcosim.errors import InputError
from uavcosim.folder_lock import LOCK_FILE, FolderLock


def test_a_second_lock_on_a_folder_in_use_is_refused_naming_folder_and_process(tmp_path):
    out = tmp_path / "out"
    # the holder is another process (flock is per open file: a second open in one process conflicts too)
    holder = subprocess.Popen([sys.executable, "-c", f"""
import sys, time
from uavcosim.folder_lock import FolderLock
with FolderLock({str(out)!r}):
    print("held", flush=True)
    sys.stdin.readline()
"""], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError) as e:
            FolderLock(out).acquire()
        assert e.value.exit_code == 2
        assert str(e.value).startswith(f"{out}: output folder in use by another run (process {holder.pid}")
    finally:
        holder.communicate("\n", timeout=30)
    assert not (out / LOCK_FILE).exists()
    with FolderLock(out) as lock:  # free again
        assert (out / LOCK_FILE).read_text() == f"{os.getpid()}\n"
        assert lock.path == out / LOCK_FILE


def test_an_output_folder_that_cannot_be_created_is_bad_input(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="cannot create the output folder"):
        FolderLock(tmp_path / "file" / "out").acquire()
