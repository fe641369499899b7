"""Probes that passed, remembered on disk (``<user cache>/probes``, see uavcosim.user_cache), so
that a repeat run of unchanged FMUs starts no probe process at all.

An entry says "this probe passed" for one key: the SHA-256 of the FMU's content (every byte of
the archive, or every file of an unpacked FMU folder), the probe (which library, instantiated or
not, with which guid, start values and start time) and what the probe's outcome depends on
besides the FMU (the interpreter (its real file), its version and prefix, and the environment variables that
choose a libpython or a Python home). An edited or rebuilt FMU has other content, hence another
key: it is probed again (the sealing-by-content guarantee of the probe stays). A refusal is
never cached: the next run probes again (what was missing may have been installed since).

Safe under concurrent runs and campaigns: an entry is written to a temporary file in the same
folder and renamed into place (``os.replace``, atomic), so a reader sees a whole entry or none;
two writers of one key write the same text. An entry that cannot be read, does not parse, or
names another key is a miss (probed again and rewritten), never trusted. A cache folder that
cannot be created or written costs only the speed: the probe runs every time.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
import tempfile
from pathlib import Path

FORMAT = 1  # bump when an entry's meaning changes: older entries are then misses
ENVIRONMENT = ("UAVCOSIM_PYTHON_LIBRARY", "PYTHONHOME", "PYTHONPATH", "LD_LIBRARY_PATH")


def content_digest(fmu: Path) -> str:
    """SHA-256 of an FMU archive's bytes, or of an unpacked FMU folder's relative paths and bytes."""
    h = hashlib.sha256()
    if fmu.is_dir():
        for f in sorted(p for p in fmu.rglob("*") if p.is_file()):
            h.update(str(f.relative_to(fmu)).replace("\\", "/").encode() + b"\0")
            h.update(hashlib.sha256(f.read_bytes()).digest())
    else:
        with open(fmu, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def key(fmu: Path, member: str, instantiate: dict | None) -> str:
    """The cache key of one probe (hex)."""
    material = {"format": FORMAT, "fmu": digest_of_file(fmu), "member": member, "instantiate": instantiate,
                "python": [os.path.realpath(sys.executable), sys.version, sys.prefix],  # python and python3 alike
                "environment": {k: os.environ.get(k) for k in ENVIRONMENT}}
    return hashlib.sha256(json.dumps(material, sort_keys=True).encode()).hexdigest()


def digest_of_file(fmu: Path) -> str:
    """content_digest, computed once per process for an archive of unchanged size and modification
    time (a folder is hashed each time: a file inside may change without the folder's time)."""
    if fmu.is_dir():
        return content_digest(fmu)
    st = fmu.stat()
    return _archive_digest(str(fmu), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=256)
def _archive_digest(path: str, _size: int, _mtime_ns: int) -> str:
    return content_digest(Path(path))


def _folder() -> Path | None:
    from ..user_cache import cache_subdir

    try:
        return cache_subdir("probes")
    except OSError:
        return None


def _entry(k: str) -> str:
    return json.dumps({"format": FORMAT, "key": k, "passed": True})


def passed(k: str) -> bool:
    """True only when a whole, well-formed entry for exactly this key says the probe passed."""
    folder = _folder()
    if folder is None:
        return False
    try:
        doc = json.loads((folder / f"{k}.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and doc.get("format") == FORMAT and doc.get("key") == k and doc.get("passed") is True


def record_pass(k: str) -> None:
    """Write the entry of a passed probe atomically (temporary file + rename); errors are ignored."""
    folder = _folder()
    if folder is None:
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{k[:16]}-", suffix=".tmp", dir=folder)
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(_entry(k))
            os.replace(tmp, folder / f"{k}.json")
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        pass  # a read-only or full cache: the next run probes again
