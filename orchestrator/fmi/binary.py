"""Is an FMU's binary for this platform there, named after its modelIdentifier, and loadable?

Checked before anything is instantiated (``validate``, and ``run`` before it starts): the
library is loaded in a throw-away subprocess, so a binary that crashes the loader (garbage, a
wrong architecture, a constructor that segfaults) costs that subprocess only. Results are cached
per file (path, size, modification time) for the life of the process.
"""
from __future__ import annotations

import functools
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

LOAD_TIMEOUT_S = 20.0
_LOAD_SNIPPET = "import ctypes, sys; ctypes.CDLL(sys.argv[1])"


def platform_folder(fmi3: bool = False) -> str | None:
    """binaries/<folder> for this interpreter (None where we do not know it): FMI 2.0's
    ``linux64``, FMI 3.0's platform tuple ``x86_64-linux``."""
    import platform

    if fmi3:
        system = {"Linux": "linux", "Darwin": "darwin", "Windows": "windows"}.get(platform.system())
        arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(platform.machine().lower())
        return None if system is None or arch is None else f"{arch}-{system}"
    bits = "64" if sys.maxsize > 2**32 else "32"
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}.get(platform.system())
    return None if system is None else f"{system}{bits}"


def library_suffix() -> str:
    return {"linux": ".so", "darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")


def binary_problem(path: Path, model_identifier: str, fmi3: bool = False) -> str | None:
    """Why the FMU's binary for this platform cannot be used, or None."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return None  # a missing FMU file is reported by the reader
    return _binary_problem(str(path.resolve()), st.st_size, st.st_mtime_ns, model_identifier, fmi3)


@functools.lru_cache(maxsize=256)
def _binary_problem(path: str, _size: int, _mtime: int, model_identifier: str, fmi3: bool) -> str | None:
    folder = platform_folder(fmi3)
    if folder is None:
        return None
    want = f"binaries/{folder}/{model_identifier}{library_suffix()}"
    fmu = Path(path)
    if fmu.is_dir():
        names = [str(p.relative_to(fmu)).replace("\\", "/") for p in (fmu / "binaries").rglob("*") if p.is_file()]
    else:
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
    if want not in names:
        ours = sorted(n for n in names if n.startswith(f"binaries/{folder}/") and n.endswith(library_suffix()))
        if ours:
            return (f"no {want} for modelIdentifier '{model_identifier}'; the archive has {', '.join(ours)} "
                    "(is the modelIdentifier in modelDescription.xml right?)")
        have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        return f"no binary for this platform ({want}); binaries for: {', '.join(have) or 'none'}"
    return _load_problem(fmu, want)


def _load_problem(fmu: Path, member: str) -> str | None:
    with tempfile.TemporaryDirectory(prefix="uavcosim-bin-") as tmp:
        if fmu.is_dir():
            lib = fmu / member
        else:  # the platform folder: the library may need the other libraries beside it
            folder = member.rsplit("/", 1)[0] + "/"
            with zipfile.ZipFile(fmu) as z:
                z.extractall(tmp, [n for n in z.namelist() if n.startswith(folder)])
            lib = Path(tmp) / member
        try:  # -I -S: no site packages, no environment; only ctypes is needed, and startup is faster
            r = subprocess.run([sys.executable, "-I", "-S", "-c", _LOAD_SNIPPET, str(lib)], capture_output=True, text=True,
                               timeout=LOAD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return f"{member}: loading it did not finish within {LOAD_TIMEOUT_S:g} s"
    if r.returncode == 0:
        return None
    if r.returncode < 0:
        return f"{member}: loading it killed the test process (signal {-r.returncode})"
    last = (r.stderr.strip().splitlines() or ["(no message)"])[-1].replace(str(lib), member)
    return f"{member} cannot be loaded: {last}"
