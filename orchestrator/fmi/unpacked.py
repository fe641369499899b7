"""Our component FMUs unpacked once per content, in the user cache (``<cache>/unpacked/<sha256>``),
so that a repeat run neither unpacks them again nor compiles their bundled Python again: the
bytecode (``__pycache__``, written when the folder is made) stays beside the code. Compiling the eight flight
FMUs' code was about 0.4 s of every run's start-up (issue 23).

Only for FMUs ``uavcosim build`` wrote (the caller decides): their code never writes into its own
folder, and it checks at every instantiation that its bundled files are exactly those built
(fmus/bundle.py, sealed_problem), so an unpacked copy edited in place is refused as an edited FMU
is. The folder is named by the SHA-256 of the FMU file: a rebuilt or edited FMU gets a folder of
its own.

Safe under concurrent runs and campaigns: an FMU is unpacked into a temporary folder beside the
final one, completed with a marker file, and renamed into place (atomic); a process that loses
the race uses the winner's folder. A folder without its marker is never used (the caller unpacks
into a temporary folder of its own instead). Python writes its bytecode files atomically itself.
Folders not used for ``KEEP_DAYS`` days are removed when a new one is made, so rebuilds do not
fill the disk.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

MARKER = ".uavcosim-unpacked"
KEEP_DAYS = 30


def unpacked(fmu: Path) -> Path | None:
    """The folder holding ``fmu`` unpacked (made now if needed), or None when the cache cannot be
    used (then the caller unpacks as before)."""
    from fmpy import extract

    from ..user_cache import cache_subdir
    from .probe_cache import digest_of_file

    try:
        root = cache_subdir("unpacked")
        final = root / digest_of_file(fmu)
        if (final / MARKER).is_file():
            os.utime(final / MARKER)  # used: kept by the pruning
            return final
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name[:16]}-", dir=root))
    except OSError:
        return None
    try:
        extract(str(fmu), unzipdir=str(tmp))
        _compile(tmp / "resources", final / "resources")
        (tmp / MARKER).write_text(f"{fmu}\n")
        os.rename(tmp, final)  # fails if another process renamed its copy first
    except OSError:
        pass
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # gone after a successful rename
    if not (final / MARKER).is_file():
        return None
    _prune(root, keep=final)
    return final


def _compile(folder: Path, named: Path) -> None:
    """Write the bytecode of the bundled code now, so that it is there even for a process that
    writes none (PYTHONDONTWRITEBYTECODE, a read-only cache); a file that does not compile is left
    to the import, which reports it as before. The code is named by its final folder ``named``
    (tracebacks name the files there, not the temporary folder)."""
    import compileall

    compileall.compile_dir(str(folder), ddir=str(named), quiet=2, workers=1)


def _prune(root: Path, keep: Path) -> None:
    """Remove folders whose marker was not touched for KEEP_DAYS days (and stale temporary ones)."""
    limit = time.time() - KEEP_DAYS * 86400
    for d in root.iterdir():
        if d == keep:
            continue
        try:
            stamp = (d / MARKER).stat().st_mtime if (d / MARKER).is_file() else d.stat().st_mtime
        except OSError:
            continue
        if stamp < limit:
            shutil.rmtree(d, ignore_errors=True)
