"""One instantiated FMU: fmpy's ``FMU2Slave`` with a logger that keeps the FMU's last messages,
status checks that raise :class:`~uavcosim.errors.RunError` naming the component, the time and
the FMU's log, and the raw ctypes entry points for the hot loop.

The only module that uses fmpy's private API (``FMU2Slave._functions``, ``fmpy.logging``,
``fmpy.fmi1.FMICallException``); pyproject.toml bounds fmpy's version for that reason.
"""
from __future__ import annotations

import ctypes
import math
import shutil
from pathlib import Path
from typing import Any

from ..errors import ComponentDiverged, RunError, Terminated
from ..outcome import FMU_LOG
from . import log_proxy
from .fmu_log import FmuLog

# --------------------------------------------------------------------------------------------
# instances

# FMUs are extracted once per process and the folders kept until the process exits: FMUs that run
# Python inside this interpreter (pythonfmu) leave modules in sys.modules that point into their
# folder, and a later instance (of the same or another FMU bundling the same package) may import
# more from there. Deleting the folder after a run would break the next run in the same process.
_EXTRACTED: dict[tuple, Path] = {}
_EXTRACT_ROOT: list[Path] = []


def extracted(path: Path, ours: bool = False) -> Path:
    """The folder where ``path`` is extracted (once per process, per file version). ``ours`` (an
    FMU ``uavcosim build`` wrote): once per content, in the user cache, kept (fmi/unpacked.py)."""
    from fmpy import extract

    path = Path(path).resolve()
    if path.is_dir():  # an extracted FMU is used where it is
        return path
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    d = _EXTRACTED.get(key)
    if d is not None and d.is_dir():
        return d
    if ours:
        from .unpacked import unpacked

        d = unpacked(path)
        if d is not None:
            _EXTRACTED[key] = d
            return d
    if not _EXTRACT_ROOT:
        import atexit
        import tempfile

        root = Path(tempfile.mkdtemp(prefix="uavcosim_fmus_"))
        _EXTRACT_ROOT.append(root)
        atexit.register(remove_extracted)
    d = _EXTRACT_ROOT[0] / f"{len(_EXTRACTED)}_{path.stem}"
    extract(str(path), unzipdir=str(d))
    _EXTRACTED[key] = d
    return d


def remove_extracted() -> None:
    """Remove the extraction folders (at exit; or by the watchdog before it ends the process with
    os._exit, which runs no atexit handler)."""
    for root in _EXTRACT_ROOT:
        shutil.rmtree(root, True)


def _bare(fn):
    """A ctypes function at the address of ``fn`` returning c_int, without argument conversion."""
    f = ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(fn, ctypes.c_void_p).value)
    f.argtypes = None
    return f


FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = 2, 3  # fmi2StatusKind
DIVERGED_WORDS = ("diverged", "divergence")  # in a failing call's message: the component detected a divergence


def _says_diverged(log_line: str) -> bool:
    low = log_line.lower()
    return low.startswith(("[discard]", "[error]", "[fatal]")) and any(w in low for w in DIVERGED_WORDS)


class Instance:
    """One instantiated FMU2Slave with a logger that keeps the FMU's last messages."""

    LOG_KEEP = 20  # messages of any level kept, and problems apart (fmu_log.py)
    fmi_version = 2  # in messages: fmi2Warning, fmi3Warning
    # A call returned fmi2Fatal (fmi3Fatal): FMI allows no further call, fmi2FreeInstance included,
    # so terminate_and_free leaves the instance alone. Not a formality: pythonfmu 0.7's error path
    # has already released the Python instance, its class and its log queue when it returns
    # fmi2Fatal, and its fmi2FreeInstance releases them again (reads and decrements freed memory:
    # a segfault of the whole process now and then, every time under PYTHONMALLOC=debug). The
    # instance's memory is left to the process's end. Our own components compensate (base.py).
    fatal = False

    def __init__(self, cm, logging_on: bool = True):
        """``cm``: a :class:`~uavcosim.system.ComponentModel` (name, path, md)."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
        )

        self.cm = cm
        self.name = cm.name
        self.log = FmuLog(self.LOG_KEEP)
        self.warnings = 0  # warning messages logged
        self.warn_calls = 0  # FMI calls that returned fmi2Warning (counted by the master's loop)
        self.failure_logged = False  # an ERROR/FATAL message was logged
        self.unzip_dir = None
        self.fmu = None
        try:
            from ..system import built_by_us

            self.unzip_dir = extracted(cm.path, ours=built_by_us(cm.md))
            self.fmu = FMU2Slave(
                guid=cm.md.guid,
                unzipDirectory=str(self.unzip_dir),
                modelIdentifier=cm.md.coSimulation.modelIdentifier,
                instanceName=cm.name,
            )
        except Exception as exc:
            self.cleanup()
            raise RunError(f"component '{cm.name}' ({cm.path}): cannot load the FMU's shared library: {exc}") from None

        def logger(instance_name, status, category, message):
            label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status] if 0 <= status <= 5 else str(status)
            text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
            self.log.append(f"[{label}] {text}")
            if status == 1:
                self.warnings += 1
            elif status >= 3:
                self.failure_logged = True

        callbacks = fmi2CallbackFunctions()
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # our per-instance formatting proxy, not fmpy's one-process-wide one (see log_proxy.py)
        self._log_keepalive = log_proxy.install(callbacks, logger)
        self._callbacks = callbacks
        self.t = math.nan
        self.phase = "instantiate"
        self.call("instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=logging_on))
        declared = [c.name for c in (cm.md.logCategories or [])]
        if logging_on and declared:  # every category (none named = all): the level is filtered here (fmu_log.py)
            self.call("fmi2SetDebugLogging", lambda: self.fmu.setDebugLogging(True, []))
        # raw entry points (status returned, not raised) for the hot loop
        f = self.fmu._functions
        self.c = self.fmu.component
        self.raw_set_real = f["fmi2SetReal"]
        self.raw_get_real = f["fmi2GetReal"]
        self.raw_do_step = f["fmi2DoStep"]
        # the same entry points without argtypes, for the hot loop: callers pass ready ctypes
        # objects (c_void_p component, c_size_t counts, c_double times), which saves the per-call
        # argument conversion (about 0.5 us per call)
        self.bare_set_real = _bare(self.raw_set_real)
        self.bare_get_real = _bare(self.raw_get_real)
        self.bare_do_step = _bare(self.raw_do_step)
        self.c_obj = ctypes.c_void_p(self.c)

    def bare(self, name: str):
        """An FMI function of this FMU without argument conversion (see ``bare_set_real``)."""
        return _bare(self.fmu._functions[name])

    # -- error reporting

    def log_text(self) -> str:
        """The FMU's last messages for a message of ours: every problem kept, with the last
        messages of any level around them (see fmu_log.py)."""
        if not self.log:
            return "the FMU logged nothing"
        return f"{FMU_LOG}\n    " + "\n    ".join(m.replace("\n", "\n      ") for m in self.log)

    def fail(self, what: str, status: int | None = None, t: float | None = None) -> RunError:
        """The error of a failed call: Terminated when a discarded fmi2DoStep says the
        FMU has terminated, ComponentDiverged when the FMU's message says it diverged, else a
        RunError (a discarded step names fmi2LastSuccessfulTime).

        A discard counts as the FMU's wish to end only if it logged no ERROR/FATAL message:
        pythonfmu-based FMUs answer fmi2Terminated = true after every discarded step, so the
        error they log (our components' guards) makes it a failure or a divergence."""
        t = self.t if t is None else t
        if status == 4:
            self.fatal = True
        label = {2: "discard", 3: "error", 4: "fatal"}.get(status, str(status)) if status is not None else ""
        when = f"at t = {t:.9g} s" if not math.isnan(t) else f"during {self.phase}"
        st = f" with status {status} ({label})" if status is not None else ""
        head = f"component '{self.name}' ({self.cm.path.name})"
        if status == 2 and what.startswith("fmi2DoStep"):
            terminated = not self.failure_logged and self._status_query("getBooleanStatus", FMI2_TERMINATED)
            last = self._status_query("getRealStatus", FMI2_LAST_SUCCESSFUL_TIME)
            if terminated:  # the row of the time it reached is kept (FMI 2.0: outputs valid at fmi2LastSuccessfulTime)
                reached = last if isinstance(last, float) and math.isfinite(last) and last >= t else t
                said = f", fmi2LastSuccessfulTime = {last:.9g} s" if last is not None else ""
                words = f"; {self.log_text()}" if self.log else ""  # e.g. a safety monitor's reason
                return Terminated(f"{head} ended the simulation at t = {reached:.9g} s "
                                  f"({what}: fmi2Discard, fmi2Terminated = true{said}){words}", self.name, reached)
            if last is not None:
                st += f", fmi2LastSuccessfulTime = {last:.9g} s"
        text = f"{head}: {what} failed{st} {when}; {self.log_text()}"
        if status is not None and status > 1 and any(_says_diverged(m) for m in self.log):
            return ComponentDiverged(f"{head} detected a divergence: {text}", self.name, t)
        return RunError(text)

    def _status_query(self, method: str, kind: int):
        """fmi2GetBooleanStatus/fmi2GetRealStatus of ``kind``; None if the FMU does not answer."""
        try:
            return getattr(self.fmu, method)(kind)
        except Exception:  # optional in FMI 2.0: an FMU may refuse (fmi2Discard/Error) or lack it
            return None

    def call(self, what: str, fn):
        from fmpy.fmi1 import FMICallException

        try:
            return fn()
        except FMICallException as exc:
            raise self.fail(exc.function, exc.status) from None
        except RunError:
            raise
        except Exception as exc:
            raise self.fail(f"{what} ({exc})") from None

    def check(self, status: int, what: str, t: float) -> None:
        if status > 1:
            raise self.fail(what, status, t)

    # -- setting start values (typed)

    def set_value(self, v, value: Any) -> None:
        fmu = self.fmu
        if v.type == "Real":
            self.call(f"fmi2SetReal({v.name})", lambda: fmu.setReal([v.vr], [float(value)]))
        elif v.type in ("Integer", "Enumeration"):
            self.call(f"fmi2SetInteger({v.name})", lambda: fmu.setInteger([v.vr], [int(value)]))
        elif v.type == "Boolean":
            self.call(f"fmi2SetBoolean({v.name})", lambda: fmu.setBoolean([v.vr], [bool(value)]))
        else:
            self.call(f"fmi2SetString({v.name})", lambda: fmu.setString([v.vr], [str(value)]))

    def get_value(self, v) -> Any:
        fmu = self.fmu
        if v.type == "Real":
            return self.call(f"fmi2GetReal({v.name})", lambda: fmu.getReal([v.vr]))[0]
        if v.type in ("Integer", "Enumeration"):
            return self.call(f"fmi2GetInteger({v.name})", lambda: fmu.getInteger([v.vr]))[0]
        if v.type == "Boolean":
            return self.call(f"fmi2GetBoolean({v.name})", lambda: fmu.getBoolean([v.vr]))[0]
        return self.call(f"fmi2GetString({v.name})", lambda: fmu.getString([v.vr]))[0]

    # -- the FMU's state as bytes (Get + Serialize FMU state; checkpoints)

    # (FMI function prefix, the FMU slave's spelling of "FMUstate", of "deSerialize"): FMI 3.0
    # and fmpy's FMU3Slave spell them "FMUState" and "deserialize" (Instance3 overrides this)
    STATE_API = ("fmi2", "FMUstate", "deSerialize")

    def _state_calls(self):
        fmi, st, de = self.STATE_API
        fmu = self.fmu
        get, set_, free = (getattr(fmu, f"{verb}{st}") for verb in ("get", "set", "free"))
        return fmi, st, de, fmu, get, set_, free

    def serialized_state(self) -> bytes:
        """The FMU's whole state now, serialised by the FMU itself; the FMU-side state is freed."""
        fmi, st, _, fmu, get, _, free = self._state_calls()
        state = self.call(f"{fmi}Get{st}", get)
        try:
            return bytes(self.call(f"{fmi}Serialize{st}", lambda: getattr(fmu, f"serialize{st}")(state)))
        finally:
            self.call(f"{fmi}Free{st}", lambda: free(state))

    def restore_serialized_state(self, data: bytes) -> None:
        """Put the FMU into a state written by :meth:`serialized_state` (of an instance of the same FMU)."""
        fmi, st, de, fmu, _, set_, free = self._state_calls()
        state = self.call(f"{fmi}{de[0].upper()}{de[1:]}{st}", lambda: getattr(fmu, f"{de}{st}")(data))
        try:
            self.call(f"{fmi}Set{st}", lambda: set_(state))
        finally:
            self.call(f"{fmi}Free{st}", lambda: free(state))

    def terminate_and_free(self, terminate: bool = True) -> None:
        if self.fmu is None:
            return
        if self.fatal:  # no call after fmi2Fatal (see `fatal`)
            self.fmu = None
            self.cleanup()
            return
        try:
            if terminate:
                self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        self.fmu = None
        self.cleanup()

    def cleanup(self) -> None:
        self.unzip_dir = None  # the folder stays until the process exits (see `extracted`)
