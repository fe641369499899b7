"""Is an FMU's binary for this platform there, named after its modelIdentifier, loadable, and
(FMI 2.0) can it be instantiated?

Checked before anything runs (``validate``, and ``run`` before it starts), in a throw-away
subprocess (``probe_host.py``), so a binary that crashes the loader (garbage, a wrong
architecture, a constructor that segfaults) costs that subprocess only. A pythonfmu FMU (ours
among them: ``resources/slavemodule.txt``) is also instantiated there once, with logging on: it
imports its bundled Python code at instantiation, so a missing module or a syntax error in it (or
one of our FMUs edited in place) is reported with the FMU's own words before the run, not as a
failure in the middle of it. That probe runs with the run's interpreter and environment (such an
FMU may import the environment's packages); other FMUs are only loaded (``-I -S``: fast, nothing
of the environment). Results are cached per file (path, size, modification time) for the
life of the process.

:func:`initialisation_problem` goes one step further for one component: start values of the
scenario, then initialisation mode, so the FMU's own checks of its parameters run (our plant
refuses a pitch at the Euler singularity there).
"""
from __future__ import annotations

import functools
import json
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

LOAD_TIMEOUT_S = 20.0
PROBE_HOST = Path(__file__).resolve().with_name("probe_host.py")
PYTHONFMU_MARKER = "resources/slavemodule.txt"  # a pythonfmu FMU: the module its library imports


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


def binary_problem(path: Path, model_identifier: str, fmi3: bool = False, guid: str | None = None) -> str | None:
    """Why the FMU's binary for this platform cannot be used, or None; with ``guid`` (FMI 2.0)
    also why a pythonfmu FMU cannot be instantiated."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return None  # a missing FMU file is reported by the reader
    return _binary_problem(str(path.resolve()), st.st_size, st.st_mtime_ns, model_identifier, fmi3,
                           None if fmi3 else guid)


def initialisation_problem(path: Path, model_identifier: str, guid: str, start: tuple, start_time: float) -> str | None:
    """Why the FMI 2.0 FMU cannot be initialised with ``start`` ((type, value reference, value),
    set before initialisation mode as the run does) at ``start_time``, or None."""
    path = Path(path)
    st = path.stat()
    return _initialisation_problem(str(path.resolve()), st.st_size, st.st_mtime_ns, model_identifier, guid,
                                   tuple(start), float(start_time))


@functools.lru_cache(maxsize=256)
def _initialisation_problem(path: str, _size: int, _mtime: int, model_identifier: str, guid: str, start: tuple,
                            start_time: float) -> str | None:
    member = f"binaries/{platform_folder()}/{model_identifier}{library_suffix()}"
    return _probe(Path(path), member, {"guid": guid, "start": [list(s) for s in start], "start_time": start_time})


@functools.lru_cache(maxsize=256)
def _binary_problem(path: str, _size: int, _mtime: int, model_identifier: str, fmi3: bool,
                    guid: str | None = None) -> str | None:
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
    python_inside = PYTHONFMU_MARKER in names  # only then is there code that instantiation imports
    return _probe(fmu, want, {"guid": guid} if guid is not None and python_inside else None)


def _probe(fmu: Path, member: str, instantiate: dict | None) -> str | None:
    """Run probe_host.py on the FMU's library ``member``: load it and, with ``instantiate``
    (guid, optional start values), instantiate (and initialise) it; the problem, or None."""
    with tempfile.TemporaryDirectory(prefix="uavcosim-bin-") as tmp:
        root = fmu if fmu.is_dir() else Path(tmp)
        if not fmu.is_dir():  # the library may need the other libraries beside it; instantiation the resources
            folder = member.rsplit("/", 1)[0] + "/"
            with zipfile.ZipFile(fmu) as z:
                z.extractall(tmp, [n for n in z.namelist() if n.startswith(folder)
                                   or instantiate is not None and n.startswith("resources/")])
        lib = root / member
        spec = {"library": str(lib)}
        if instantiate is not None:
            (root / "resources").mkdir(exist_ok=True)
            spec.update(instantiate, instantiate=True, resources=(root / "resources").as_uri())
        # loading only: -I -S (no site packages, no environment; only ctypes is needed, faster);
        # instantiating: the run's interpreter and environment, which the FMU's code will see, but
        # never the script's own folder on sys.path (-P): a module there would shadow the standard
        # library's for the FMU's code
        flags = ["-I", "-S"] if instantiate is None else ["-P"]
        try:
            r = subprocess.run([sys.executable, *flags, str(PROBE_HOST), json.dumps(spec)], capture_output=True,
                               text=True, timeout=LOAD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            what = "loading it" if instantiate is None else "loading and instantiating it"
            return f"{member}: {what} did not finish within {LOAD_TIMEOUT_S:g} s"
    if r.returncode == 0:
        return None
    if r.returncode < 0:
        return f"{member}: loading it killed the test process (signal {-r.returncode})"
    if r.returncode == 3:  # the FMU refused; its words name files of the temporary copy: name them as in the FMU
        return _refusal(json.loads(r.stdout.strip().splitlines()[-1].replace(f"{root}/", "")))
    last = (r.stderr.strip().splitlines() or ["(no message)"])[-1].replace(str(lib), member)
    return f"{member} cannot be loaded: {last}"


def _refusal(answer: dict) -> str:
    labels = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
    said = "\n    ".join(f"[{labels[s] if 0 <= s < len(labels) else s}] {m}".replace("\n", "\n      ")
                          for s, m in answer["log"])
    what = "returned NULL" if answer["failed"] == "fmi2Instantiate" else f"returned status {answer['status']}"
    return (f"{answer['failed']} {what} in a test process before the run; "
            + (f"FMU log:\n    {said}" if said else "the FMU logged nothing"))
