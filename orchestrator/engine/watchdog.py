"""The watchdog of a run whose FMUs run in its own process: a signal, or ``step_timeout``, while an
FMU call in this process does not return.

Why a thread: a signal's Python handler runs only when the main thread executes Python, so
while it waits inside an FMU's C code (a hanging ``fmi2DoStep``) the signal is never acted on,
and ``step_timeout`` cannot be enforced from inside the call. The watchdog learns of signals
through :func:`signal.set_wakeup_fd` (the C-level handler writes the signal's number to a pipe
whatever the main thread does) and sees where the run's thread is from its Python stack
(:func:`sys._current_frames`): the hot loop's locals name the component and the call, so the
loop pays nothing for being watched. A call seen in progress without change for ``GRACE``
seconds after a signal, or for ``step_timeout`` seconds, makes the watchdog take over:
``abandon(exc)`` writes what the run computed (every row, metrics.json, the lock and the
extraction folders removed) and returns the exit code; then the process ends with
:func:`os._exit`, as the hung thread can be neither resumed nor killed.

Only calls into FMUs loaded in this process are watched; an isolated component's calls have
their own bound (:mod:`uavcosim.fmi.isolated`). Without a signal handler of ours installed
(:func:`uavcosim.interrupts.handled`) and without ``step_timeout`` there is no watchdog at all.
"""
from __future__ import annotations

import inspect
import os
import select
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from .. import interrupts
from ..errors import RunError
from ..fmi.instance import Instance
from ..fmi.isolated import IsolatedInstance
from ..interrupts import Interrupted
from . import algorithm

GRACE = 2.0  # s a signal waits for the FMU call in progress to return (the step boundary) before the watchdog ends the run
POLL = 0.1  # s between looks at the run's thread while a signal waits or step_timeout is set


@dataclass(frozen=True)
class Call:
    """An FMU call in progress: ``key`` is the same while it is the same call; ``text`` names the
    component, the call and the time as the run's failure messages do."""

    key: tuple
    text: str
    inst: Instance


def _loop_calls() -> dict[int, tuple[str, str]]:
    """The lines of :func:`algorithm.run_loop` that call into an FMU: line -> (FMI 2.0 name, FMI 3.0 name)."""
    lines, first = inspect.getsourcelines(algorithm.run_loop)
    found: dict[int, tuple[str, str]] = {}
    for i, line in enumerate(lines):
        if "cp.b_set(" in line:
            found[first + i] = ("fmi2SetReal (inputs)", "fmi3SetFloat64 (inputs)")
        elif "cp.b_step(" in line:
            found[first + i] = ("fmi2DoStep", "fmi3DoStep")
        elif "cp.b_get(" in line and "out_vr" in line:
            found[first + i] = ("fmi2GetReal (outputs)", "fmi3GetFloat64 (outputs)")
        elif "cp.b_get(" in line and "extra_vr" in line:
            found[first + i] = ("fmi2GetReal (recorded variables)", "fmi3GetFloat64 (recorded variables)")
    if len(found) != 4:  # a test fails too (test_watchdog): the loop was changed without this map
        raise RuntimeError(f"watchdog: found {len(found)} of the 4 FMU calls in algorithm.run_loop")
    return found


LOOP_CALLS = _loop_calls()
_RUN_LOOP = algorithm.run_loop.__code__
_IO = {algorithm.set_io.__code__: "Integer/Boolean inputs", algorithm.get_io.__code__: "Integer/Boolean outputs"}
_CALL = Instance.call.__code__
_FREE = Instance.terminate_and_free.__code__


def _head(inst: Instance) -> str:
    return f"component '{inst.name}' ({inst.cm.path.name})"


def current_call(thread_id: int) -> Call | None:
    """The in-process FMU call the thread ``thread_id`` is in, or None (it runs the master's own
    code, or waits for an isolated component, which bounds its own calls)."""
    frame = sys._current_frames().get(thread_id)
    while frame is not None:
        code = frame.f_code
        if code is _RUN_LOOP:
            names = LOOP_CALLS.get(frame.f_lineno)
            loc = frame.f_locals
            cp, t = loc.get("cp"), loc.get("t")
            if names is None or cp is None or isinstance(cp.inst, IsolatedInstance):
                return None
            name = names[cp.inst.fmi_version == 3]
            what = f"{name}(t = {t:.9g}, h = {cp.H_c.value:g})" if name.endswith("DoStep") else name
            return Call((id(frame), frame.f_lineno, loc.get("k"), cp.name), f"{_head(cp.inst)}: {what} at t = {t:.9g} s", cp.inst)
        if code in _IO:
            loc = frame.f_locals
            cp, t = loc.get("cp"), loc.get("t")
            if cp is None or isinstance(cp.inst, IsolatedInstance):
                return None
            return Call((id(frame), t, cp.name), f"{_head(cp.inst)}: setting/getting its {_IO[code]} at t = {t:.9g} s", cp.inst)
        if code is _CALL or code is _FREE:
            loc = frame.f_locals
            inst = loc.get("self")
            if not isinstance(inst, Instance) or isinstance(inst, IsolatedInstance):
                return None
            what = loc.get("what") if code is _CALL else f"fmi{inst.fmi_version}Terminate/fmi{inst.fmi_version}FreeInstance"
            when = f"at t = {inst.t:.9g} s" if inst.t == inst.t else f"during {inst.phase}"  # t is NaN before the loop
            return Call((id(frame), inst.name, what), f"{_head(inst)}: {what} {when}", inst)
        frame = frame.f_back
    return None


class Watchdog:
    """Watches the calling thread (the one that runs the FMUs) from :meth:`start` to :meth:`stop`."""

    def __init__(self, *, step_timeout: float | None, signals: bool, abandon: Callable[[BaseException], int]):
        self.step_timeout = step_timeout
        self.signals = signals
        self.abandon = abandon
        self.thread_id = threading.get_ident()
        self._lock = threading.Lock()
        self._state = "idle"  # idle | watching | stopped | taken (the watchdog ends the run)
        self._thread: threading.Thread | None = None
        self._pipes: list[int] = []
        self._previous_wakeup = -1

    @classmethod
    def for_run(cls, *, step_timeout: float | None, in_process: bool, abandon: Callable[[BaseException], int]) -> Watchdog | None:
        """A watchdog if there is something to watch: FMUs in this process, and our signal
        handlers (the main thread of the CLI) or a ``step_timeout``; else None."""
        if not in_process:
            return None
        signals = interrupts.installed() and threading.current_thread() is threading.main_thread()
        if not signals and step_timeout is None:
            return None
        return cls(step_timeout=step_timeout, signals=signals, abandon=abandon)

    def start(self) -> Watchdog:
        sig_r = -1  # no signals watched
        stop_r, stop_w = os.pipe()  # stop() wakes the thread through it
        self._pipes = [stop_r, stop_w]
        if self.signals:
            sig_r, sig_w = os.pipe()
            os.set_blocking(sig_w, False)
            self._pipes += [sig_r, sig_w]
            self._previous_wakeup = signal.set_wakeup_fd(sig_w, warn_on_full_buffer=False)
        self._state = "watching"
        self._thread = threading.Thread(target=self._watch, args=(sig_r, stop_r), name="uavcosim-watchdog", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """The run's thread is past its FMU calls. If the watchdog has already taken over, this
        thread must not go on writing: it waits for the process to end."""
        with self._lock:
            if self._state in ("idle", "stopped"):  # never started (start-up failed), or stopped already
                return
            taken = self._state == "taken"
            if not taken:
                self._state = "stopped"
        if taken:
            while True:  # the watchdog writes the outputs and ends the process (os._exit)
                time.sleep(3600)
        if self.signals:
            signal.set_wakeup_fd(self._previous_wakeup)
        os.write(self._pipes[1], b"x")
        if self._thread is not None:
            self._thread.join()
        for fd in self._pipes:
            os.close(fd)
        self._pipes = []

    def _watch(self, sig_r: int, stop_r: int) -> None:
        fds = [stop_r] + ([sig_r] if sig_r >= 0 else [])
        signum, signalled_at, at_once = 0, 0.0, False
        seen: Call | None = None
        since = 0.0
        while True:
            polling = signum or self.step_timeout is not None
            ready, _, _ = select.select(fds, [], [], POLL if polling else None)
            if stop_r in ready:
                return
            now = time.monotonic()
            if sig_r in ready:
                got = [b for b in os.read(sig_r, 64) if b in interrupts.SIGNALS]
                if got and signum:  # a second signal: no more waiting
                    at_once = True
                elif got:
                    signum, signalled_at = got[0], now
                    if not interrupts.STOP.signum:  # what the handler does when the thread runs Python
                        interrupts.STOP.signum = signum
            call = current_call(self.thread_id)
            if call is None or seen is None or call.key != seen.key:
                seen, since = call, now
            if call is None:
                continue
            if signum and (at_once or now - max(since, signalled_at) >= GRACE):
                waited = "by a second signal" if at_once else f"within {GRACE:g} s of the signal"
                where = f"while {call.text} did not return {waited} (the run's process ends: a call inside it cannot be abandoned)"
                self._take_over(Interrupted(signum, f"{where}; {call.inst.log_text()}"))
            elif self.step_timeout is not None and now - since >= self.step_timeout:
                self._take_over(RunError(
                    f"{call.text} did not return within step_timeout = {self.step_timeout:g} s (the FMU runs in the run's "
                    f"process, which ends: a call inside it cannot be abandoned; isolation = \"process\" would end only "
                    f"its worker); {call.inst.log_text()}"))

    def _take_over(self, exc: BaseException) -> None:
        with self._lock:
            if self._state != "watching":
                return
            self._state = "taken"
        code = 1
        try:
            code = self.abandon(exc)
        except BaseException:  # the process ends all the same; say why the outputs may be short
            traceback.print_exc()
        finally:
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except Exception:
                    pass
            os._exit(code)
