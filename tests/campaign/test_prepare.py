"""Laying shipped files out in a worker's cache (campaign/prepare.py)."""
from __future__ import annotations

import os
import threading

from uavcosim.campaign import prepare


def test_two_writers_of_one_file_at_once_both_succeed(tmp_path, monkeypatch):
    """The embedded cluster's workers are threads of one process (one pid): with a cold cache both
    lay out the same FMU at once. Each writes its own temporary file; both renames succeed (the
    first campaign after a rebuild had a 'failed' row: FileNotFoundError from the second rename)."""
    target = tmp_path / "cache" / "fmus" / "ab12" / "Plant.fmu"
    data = b"the same bytes" * 1000
    both_written = threading.Barrier(2, timeout=10)
    real_replace = os.replace

    def replace_when_both_have_written(src, dst):
        both_written.wait()
        real_replace(src, dst)

    monkeypatch.setattr(prepare.os, "replace", replace_when_both_have_written)
    errors: list[BaseException] = []

    def write():
        try:
            prepare._write_once(target, data)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=write) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert target.read_bytes() == data
    assert sorted(p.name for p in target.parent.iterdir()) == ["Plant.fmu"]  # no temporary file left


def test_a_file_already_laid_out_is_not_written_again(tmp_path):
    target = tmp_path / "f.bin"
    prepare._write_once(target, b"abc")
    before = target.stat().st_mtime_ns, target.stat().st_ino
    prepare._write_once(target, b"abc")
    assert (target.stat().st_mtime_ns, target.stat().st_ino) == before
