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
from typing import NamedTuple

from . import probe_cache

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
    return binary_problems([(path, model_identifier, fmi3, guid)])[0]


def binary_problems(requests: list[tuple]) -> list[str | None]:
    """:func:`binary_problem` for each ``(path, model_identifier, fmi3, guid[, ours])``, the probes
    of all of them in as few throw-away processes as possible (:func:`_probe_all`); ``ours``: an FMU
    ``uavcosim build`` wrote, instantiated from the folder the run will use (fmi/unpacked.py)."""
    answers: list = [None] * len(requests)
    jobs: dict[int, _Job] = {}
    for i, (path, model_identifier, fmi3, guid, *ours) in enumerate(requests):
        path = Path(path)
        try:
            st = path.stat()
        except OSError:
            continue  # a missing FMU file is reported by the reader
        found = _binary_job(str(path.resolve()), st.st_size, st.st_mtime_ns, model_identifier, fmi3,
                            None if fmi3 else guid)
        if isinstance(found, _Job):
            jobs[i] = found._replace(ours=bool(ours and ours[0]))
        else:
            answers[i] = found
    for i, why in zip(jobs, _probe_all(list(jobs.values()))):
        answers[i] = why
    return answers


def initialisation_problem(path: Path, model_identifier: str, guid: str, start: tuple, start_time: float) -> str | None:
    """Why the FMI 2.0 FMU cannot be initialised with ``start`` ((type, value reference, value),
    set before initialisation mode as the run does) at ``start_time``, or None."""
    return initialisation_problems([(path, model_identifier, guid, start, start_time)])[0]


def initialisation_problems(requests: list[tuple]) -> list[str | None]:
    """:func:`initialisation_problem` for each ``(path, model_identifier, guid, start, start_time[, ours])``,
    all probed in one throw-away process (one per FMU only if that process dies)."""
    jobs = []
    for path, model_identifier, guid, start, start_time, *ours in requests:
        member = f"binaries/{platform_folder()}/{model_identifier}{library_suffix()}"
        jobs.append(_Job(Path(path).resolve(), member, {"guid": guid, "start": [list(s) for s in start],
                                                        "start_time": float(start_time)}, bool(ours and ours[0])))
    return _probe_all(jobs)


class _Job(NamedTuple):
    """One probe: load the FMU's library ``member`` and, with ``instantiate`` (guid, optional
    start values and start time), instantiate (and initialise) it."""

    fmu: Path
    member: str
    instantiate: dict | None
    ours: bool = False  # written by `uavcosim build`: instantiated from its unpacked folder (fmi/unpacked.py)


@functools.lru_cache(maxsize=256)
def _binary_job(path: str, _size: int, _mtime: int, model_identifier: str, fmi3: bool,
                guid: str | None = None) -> _Job | str | None:
    """What the archive's listing says (a problem, or None when there is nothing to probe), or
    the probe that must run."""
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
    return _Job(fmu, want, {"guid": guid} if guid is not None and python_inside else None)


def _probe_all(jobs: list[_Job]) -> list[str | None]:
    """Each job's problem, or None. A job that passed before with the same FMU content, probe and
    interpreter is answered from the disk cache (probe_cache.py); the others run in one probe
    process per kind (loading only, or instantiating), and whatever that process did not answer
    (it died or hung on one of them) runs again one job per process, so that a crash is told
    apart and blamed on its own FMU."""
    answers: list = [None] * len(jobs)
    todo: dict[int, str] = {}  # job index -> cache key
    for i, job in enumerate(jobs):
        key = probe_cache.key(job.fmu, job.member, job.instantiate)
        if key in _ANSWERED:  # this process asked before (a run checks its system twice)
            answers[i] = _ANSWERED[key]
        elif not probe_cache.passed(key):
            todo[i] = key
    for instantiating in (False, True):
        group = [i for i in todo if (jobs[i].instantiate is not None) == instantiating]
        if not group:
            continue
        done = _run_probe([jobs[i] for i in group]) if len(group) > 1 else {}
        for pos, i in enumerate(group):
            answers[i] = _ANSWERED[todo[i]] = done[pos] if pos in done else _run_probe([jobs[i]])[0]
            if answers[i] is None:
                probe_cache.record_pass(todo[i])
    return answers


_ANSWERED: dict[str, str | None] = {}  # cache key -> answer, for the life of the process


def _run_probe(jobs: list[_Job]) -> dict[int, str | None]:
    """Run probe_host.py on ``jobs`` (all loading only, or all instantiating) in one process;
    the answers it gave, by position (a job missing: the process died or hung there)."""
    instantiating = jobs[0].instantiate is not None
    with tempfile.TemporaryDirectory(prefix="uavcosim-bin-") as tmp:
        specs, roots = [], []
        for n, job in enumerate(jobs):
            root = job.fmu if job.fmu.is_dir() else _unpacked(job) if job.ours and instantiating else None
            if root is None:
                root = Path(tmp) / str(n)  # the library may need the other libraries beside it; instantiation the resources
                folder = job.member.rsplit("/", 1)[0] + "/"
                with zipfile.ZipFile(job.fmu) as z:
                    z.extractall(root, [m for m in z.namelist() if m.startswith(folder)
                                        or instantiating and m.startswith("resources/")])
            spec = {"library": str(root / job.member)}
            if instantiating:
                (root / "resources").mkdir(parents=True, exist_ok=True)
                spec.update(job.instantiate, instantiate=True, resources=(root / "resources").as_uri())
            specs.append(spec)
            roots.append(root)
        # loading only: -I -S (no site packages, no environment; only ctypes is needed, faster);
        # instantiating: the run's interpreter and environment, which the FMU's code will see, but
        # never the script's own folder on sys.path (-P): a module there would shadow the standard
        # library's for the FMU's code
        flags = ["-P"] if instantiating else ["-I", "-S"]
        try:
            r = subprocess.run([sys.executable, *flags, str(PROBE_HOST)], input=json.dumps(specs), capture_output=True,
                               text=True, timeout=LOAD_TIMEOUT_S + 2.0 * (len(jobs) - 1))
            out, err, returncode = r.stdout, r.stderr, r.returncode
        except subprocess.TimeoutExpired as exc:
            out = exc.stdout.decode(errors="replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            err, returncode = "", None
    answers: dict[int, str | None] = {}
    for line in out.splitlines():
        try:
            answer = json.loads(line)
            n = answer["index"]
        except (ValueError, KeyError, TypeError):
            continue  # something the FMU printed
        answers[n] = _verdict(answer, jobs[n].member, specs[n]["library"], roots[n])
    if len(jobs) == 1 and 0 not in answers:  # a single job always gets an answer
        member = jobs[0].member
        if returncode is None:
            what = "loading and instantiating it" if instantiating else "loading it"
            answers[0] = f"{member}: {what} did not finish within {LOAD_TIMEOUT_S:g} s"
        elif returncode < 0:
            answers[0] = f"{member}: loading it killed the test process (signal {-returncode})"
        else:
            last = (err.strip().splitlines() or ["(no message)"])[-1].replace(specs[0]["library"], member)
            answers[0] = f"{member} cannot be loaded: {last}"
    return answers


def _unpacked(job: _Job) -> Path | None:
    """Our FMU's folder in the user cache, where the run will find it, its code compiled once for
    the probes and the run alike; None: unpack into the probe's temporary folder."""
    from .unpacked import unpacked

    return unpacked(job.fmu)


def _verdict(answer: dict, member: str, lib: str, root: Path) -> str | None:
    if answer.get("load_error") is not None:
        return f"{member} cannot be loaded: {answer['load_error'].replace(lib, member)}"
    if not answer.get("failed"):
        return None
    # the FMU refused; its words name files of the temporary copy: name them as in the FMU
    return _refusal(json.loads(json.dumps(answer).replace(f"{root}/", "")))


def _refusal(answer: dict) -> str:
    labels = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
    said = "\n    ".join(f"[{labels[s] if 0 <= s < len(labels) else s}] {m}".replace("\n", "\n      ")
                          for s, m in answer["log"])
    what = "returned NULL" if answer["failed"] == "fmi2Instantiate" else f"returned status {answer['status']}"
    return (f"{answer['failed']} {what} in a test process before the run; "
            + (f"FMU log:\n    {said}" if said else "the FMU logged nothing"))
