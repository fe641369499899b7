"""The one model-description reader's cache: one parse per version of a file, never a stale one."""
from __future__ import annotations

import os
import shutil
import time

import fmpy
import pytest

from uavcosim.fmi import model_description as mdmod

HOUR_AGO = time.time() - 3600


@pytest.fixture
def parses(monkeypatch):
    """The paths fmpy parsed, in order."""
    seen: list[str] = []
    real = fmpy.read_model_description

    def counting(filename, *a, **kw):
        seen.append(str(filename))
        return real(filename, *a, **kw)

    monkeypatch.setattr(fmpy, "read_model_description", counting)
    monkeypatch.setattr(mdmod, "_CACHE", type(mdmod._CACHE)())
    return seen


def _settled_copy(src, dst):
    shutil.copyfile(src, dst)
    os.utime(dst, (HOUR_AGO, HOUR_AGO))  # older than RACY_S: cacheable
    return dst


def test_a_file_is_parsed_once_and_shared(tfmus, tmp_path, parses):
    fmu = _settled_copy(tfmus["Source"], tmp_path / "a.fmu")
    first = mdmod.read_model_description(fmu)
    assert mdmod.read_model_description(str(fmu)) is first
    assert len(parses) == 1


def test_a_replaced_or_rewritten_file_is_read_again(tfmus, tmp_path, parses):
    fmu = _settled_copy(tfmus["Source"], tmp_path / "a.fmu")
    assert mdmod.read_model_description(fmu).modelName == "Source"
    tmp = _settled_copy(tfmus["Integrator"], tmp_path / "b.fmu")
    os.replace(tmp, fmu)  # a new inode, as a build writes
    assert mdmod.read_model_description(fmu).modelName == "Integrator"
    shutil.copyfile(tfmus["Copy"], fmu)  # in place: same inode
    os.utime(fmu, (HOUR_AGO + 60, HOUR_AGO + 60))
    assert mdmod.read_model_description(fmu).modelName == "Copy"
    assert len(parses) == 3


def test_a_file_changed_just_now_is_never_served_from_the_cache(tfmus, tmp_path, parses):
    """File times are coarse: a second in-place write of the same size can keep the time."""
    fmu = tmp_path / "a.fmu"
    shutil.copyfile(tfmus["Source"], fmu)  # mtime: now
    mdmod.read_model_description(fmu)
    mdmod.read_model_description(fmu)
    assert len(parses) == 2


def test_a_bad_file_is_refused_every_time(tmp_path, parses):
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not a zip")
    os.utime(bad, (HOUR_AGO, HOUR_AGO))
    for _ in range(2):
        with pytest.raises(mdmod.InputError, match="not an FMU"):
            mdmod.read_model_description(bad)
