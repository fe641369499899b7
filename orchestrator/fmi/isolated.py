"""An FMU instance in its own worker process (``isolation = "process"``), behind the interface of
:class:`~uavcosim.fmi.instance.Instance`: the engine binds and steps it exactly as an in-process
instance, only its construction differs.

Why: a third-party FMU may crash (SIGSEGV), hang, or refuse a second instance in one process
(``canBeInstantiatedOnlyOncePerProcess``). In a worker, a crash or a call that outlives
``step_timeout`` ends the run with a :class:`~uavcosim.errors.RunError` naming the component,
the FMI call, the simulation time and the signal or the timeout; the run keeps its rows.

One round trip per macro step: the bare entry points the hot loop calls (``bare_set_real``,
``bare_do_step``, ``bare_get_real`` and the Integer/Boolean ones from :meth:`bare`) defer the
setters into the next request, and ``do_step`` sends them with the step; the outputs read after a
step are learnt on the first read and then fetched in the step's reply (any other call in between
drops them). The protocol is in :mod:`uavcosim.fmi.worker`.
"""
from __future__ import annotations

import collections
import ctypes
import math
import mmap
import pickle
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from types import SimpleNamespace

from .. import errors
from ..errors import RunError
from ..interrupts import STOP, Interrupted
from .instance import Instance
from .worker import MARKER, MAX_PACKET, PREFETCH_BASE

START_TIMEOUT = 60.0  # s for a fresh interpreter to import fmpy and say ready (not an FMI call)
FREE_TIMEOUT = 5.0  # s for fmi2Terminate + fmi2FreeInstance at the end before the worker is killed
POLL_SLICE = 0.25  # s between looks at the signal flag while a call is in progress
INTERRUPT_GRACE = 2.0  # s a signal waits for the call in progress (the boundary) before its worker is killed


class WorkerDied(Exception):
    """The worker ended (crash, kill) or did not answer in time; ``why`` says which."""

    def __init__(self, why: str):
        super().__init__(why)
        self.why = why


class WorkerHangs(Exception):
    """A signal came while the worker was in a call that then did not return within INTERRUPT_GRACE."""


class _Channel:
    """The parent's end of one worker: the process, its socket and the shared marker page."""

    def __init__(self, name: str):
        parent, child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        for s in (parent, child):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, MAX_PACKET)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, MAX_PACKET)
        mfile = tempfile.TemporaryFile(prefix=f"uavcosim_{name}_")
        mfile.truncate(mmap.PAGESIZE)
        self.marker = mmap.mmap(mfile.fileno(), mmap.PAGESIZE)
        MARKER.pack_into(self.marker, 0, -1)
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "uavcosim.fmi.worker", str(child.fileno()), str(mfile.fileno())],
                pass_fds=(child.fileno(), mfile.fileno()), stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            child.close()
            mfile.close()
        self.sock = parent
        self.buf = bytearray(MAX_PACKET)
        self.view = memoryview(self.buf)
        self.poll = select.poll()
        self.poll.register(parent, select.POLLIN)

    def receive(self, timeout: float | None, on_log) -> tuple:
        """The next reply; log packets on the way go to ``on_log``. WorkerDied on EOF or timeout,
        WorkerHangs when a signal has waited INTERRUPT_GRACE for the call to return."""
        deadline = None if timeout is None else time.monotonic() + timeout
        signalled_at = None
        while True:
            now = time.monotonic()
            wait = POLL_SLICE if deadline is None else min(POLL_SLICE, deadline - now)
            if wait <= 0:
                raise WorkerDied(f"did not return within step_timeout = {timeout:g} s (timeout; its worker process was killed)")
            if not self.poll.poll(1000 * wait):  # nothing yet: a signal may be waiting for this call
                if STOP.signum:
                    signalled_at = now if signalled_at is None else signalled_at
                    if now - signalled_at >= INTERRUPT_GRACE:
                        raise WorkerHangs()
                continue
            try:
                n = self.sock.recv_into(self.buf)
            except OSError:
                n = 0
            if n == 0:
                raise WorkerDied(self._death())
            msg = pickle.loads(self.view[:n])
            if msg[0] == "log":
                on_log(msg[1])
                continue
            return msg

    def _death(self) -> str:
        try:
            code = self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            return "its worker process closed its socket but did not exit"
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            return f"crashed: its worker process died of {name}"
        return f"crashed: its worker process exited with status {code}"

    def where(self) -> int:
        return MARKER.unpack_from(self.marker, 0)[0]

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass

    def close(self, grace: float = 0.0) -> None:
        """Let the worker exit by itself within ``grace`` seconds, else kill it; free the channel."""
        if grace:
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
        self.kill()
        self.sock.close()
        self.marker.close()


class _RemoteFMU:
    """What the engine calls on ``inst.fmu`` (fmpy FMU2Slave methods), forwarded to the worker."""

    def __init__(self, owner: IsolatedInstance):
        self._owner = owner

    def __getattr__(self, method: str):
        owner = self._owner

        def call(*args, **kwargs):
            return owner.request([("call", method, args, kwargs, owner.phase, owner.t)], method)[-1]

        return call


class IsolatedInstance(Instance):
    """An :class:`Instance` whose FMU lives in a worker process (see the module docstring)."""

    def __init__(self, cm, logging_on: bool = True, *, timeout: float | None = None):  # noqa: D107 - no Instance.__init__: nothing loads here
        self.cm, self.name = cm, cm.name
        self.log = collections.deque(maxlen=self.LOG_KEEP)
        self.warnings = self.warn_calls = 0
        self.failure_logged = False  # as Instance: an ERROR/FATAL message makes a discard a failure
        self.unzip_dir = None
        self.t, self.phase = math.nan, "instantiate"
        self.timeout = timeout
        self.fmu = None
        self._pending: list[tuple] = []  # deferred setters (and registrations), sent with the next request
        self._keys: dict[tuple, int] = {}  # (id(vr array), count, function) -> key in the worker's table
        self._alive: list = []  # the registered vr arrays (their ids stay unique while registered)
        self._fresh: dict[int, tuple[int, bytes]] = {}  # outputs fetched with the last step
        self._ops_in_flight: list[tuple] = []
        self._prefetched: list[int] = []  # keys the worker reads after each step, in its order
        self._ch = _Channel(cm.name)
        try:
            self._expect_ready()
            self.request([("init", _what_the_worker_needs(cm), logging_on)], "fmi2Instantiate")
        except RunError:
            self._ch.close()
            raise
        self.fmu = _RemoteFMU(self)
        self.c = self.c_obj = None  # the component pointer lives in the worker
        self.raw_set_real = self.bare_set_real = self.bare("fmi2SetReal")
        self.raw_get_real = self.bare_get_real = self.bare("fmi2GetReal")
        self.raw_do_step = self.bare_do_step = self._do_step

    def _expect_ready(self) -> None:
        try:
            self._ch.receive(START_TIMEOUT, self._on_log)
        except WorkerDied as exc:
            self._ch.kill()
            raise RunError(f"component '{self.name}' ({self.cm.path.name}): its worker process did not start: {exc.why}") from None

    def _on_log(self, text: str) -> None:
        self.log.append(text)
        if text.startswith("[WARNING]"):
            self.warnings += 1
        elif text.startswith(("[ERROR]", "[FATAL]")):
            self.failure_logged = True

    # -- the entry points of the hot loop

    def bare(self, name: str):
        """``name``'s entry point with the FMI signature ``(c, vr, n, buffer) -> status``: a setter
        is deferred into the next request; a getter answers from the last step's reply."""
        kind = "d" if name.endswith("Real") else "i"
        size = ctypes.sizeof(ctypes.c_double if kind == "d" else ctypes.c_int)
        if name.startswith("fmi2Set"):
            def setter(c, vr, n, buf):
                n = getattr(n, "value", n)
                self._fresh = {}
                self._pending.append(("set", self._key(name, vr, n, kind), ctypes.string_at(buf, size * n)))
                return 0

            return setter

        def getter(c, vr, n, buf):
            n = getattr(n, "value", n)
            key = self._key(name, vr, n, kind)
            got = self._fresh.pop(key, None)
            if got is None:
                if key not in self._prefetched:
                    self._prefetched.append(key)
                got = self.request([("get", key), ("prefetch", key)], name)[-2]
            code, data = got
            ctypes.memmove(buf, data, len(data))
            return code

        return getter

    def _key(self, fn: str, vr, n: int, kind: str) -> int:
        ident = (id(vr), n, fn)
        key = self._keys.get(ident)
        if key is None:
            key = self._keys[ident] = len(self._keys)
            self._alive.append(vr)
            self._pending.append(("reg", key, fn, list(vr)[:n], kind))
        return key

    def _do_step(self, c, t, h, no_prior):
        t, h = getattr(t, "value", t), getattr(h, "value", h)
        self.t = t
        code, got = self.request([("step", t, h)], f"fmi2DoStep(t = {t:.9g}, h = {h:g})")[-1]
        self._fresh = {key: (c_, data) for key, c_, data in got}
        return code

    # -- one round trip

    def request(self, ops: list[tuple], what: str) -> list:
        """Send the deferred setters and ``ops``; the results of ``ops``. RunError names the call."""
        ops = self._pending + ops
        self._pending, self._fresh = [], {}
        self._ops_in_flight = ops
        try:
            self._ch.sock.send(pickle.dumps(ops, protocol=pickle.HIGHEST_PROTOCOL))
            reply = self._ch.receive(self.timeout, self._on_log)
        except WorkerDied as exc:
            raise self._died(exc.why, what) from None
        except WorkerHangs:  # the user asked to stop and the FMU does not return: end it, as interrupted
            died = self._died(f"did not return within {INTERRUPT_GRACE:g} s of the signal, so its worker process was killed", what)
            raise Interrupted(STOP.signum, f"while {died}") from None
        except OSError as exc:  # the socket is gone: the worker has died
            raise self._died(self._ch._death() if self._ch.proc.poll() is not None else str(exc), what) from None
        _, results, error = reply
        for op, res in zip(ops, results):
            if op[0] == "set" and res == 1:
                self.warn_calls += 1
        if error is not None:
            self._raise(ops, error)
        return results

    def _raise(self, ops: list[tuple], error: tuple) -> None:
        i, kind, detail = error
        if kind == "runerror":
            name, message, component, t = detail
            if name in ("ComponentDiverged", "Terminated"):  # the outcome a component decided (errors.py)
                raise getattr(errors, name)(message, component, t)
            raise RunError(message)
        what = self._describe(ops, i)
        if kind == "status":
            raise self.fail(what, detail, self.t)
        raise self.fail(f"{what} ({detail})")

    def _describe(self, ops: list[tuple], i: int) -> str:
        """The FMI call of operation ``i`` (or of the prefetch after a step), for messages."""
        if i >= PREFETCH_BASE:
            j = i - PREFETCH_BASE
            key = self._prefetched[j] if j < len(self._prefetched) else None
            return f"{self._fn_of(key)} (outputs, after fmi2DoStep)"
        if not 0 <= i < len(ops):
            return "a call between FMI calls"
        op = ops[i]
        if op[0] == "step":
            return f"fmi2DoStep(t = {op[1]:.9g}, h = {op[2]:g})"
        if op[0] in ("set", "get"):
            return f"{self._fn_of(op[1])} ({'inputs' if op[0] == 'set' else 'outputs'})"
        if op[0] == "call":
            return {"instantiate": "fmi2Instantiate"}.get(op[1], _fmi_name(op[1]))
        return {"init": "fmi2Instantiate", "free": "fmi2Terminate/fmi2FreeInstance"}.get(op[0], op[0])

    def _fn_of(self, key: int | None) -> str:
        return next((ident[2] for ident, k in self._keys.items() if k == key), "fmi2GetReal")

    def _died(self, why: str, what: str) -> RunError:
        where = self._ch.where()
        if where >= 0:
            what = self._describe(self._ops_in_flight, where)
        self._ch.kill()
        when = f"at t = {self.t:.9g} s" if not math.isnan(self.t) else f"during {self.phase}"
        return RunError(f"component '{self.name}' ({self.cm.path.name}): {what} {when} {why}; {self.log_text()}")

    # -- the end

    def terminate_and_free(self, terminate: bool = True) -> None:
        ch = getattr(self, "_ch", None)
        if ch is None:
            return
        self._ch = None
        grace = 0.0
        if ch.proc.poll() is None:
            try:
                ch.sock.send(pickle.dumps([("free", terminate)]))
                ch.receive(FREE_TIMEOUT, self._on_log)
                grace = FREE_TIMEOUT  # freed: it exits by itself
            except (WorkerDied, OSError):
                pass
        ch.close(grace)
        self.fmu = None


def _what_the_worker_needs(cm) -> SimpleNamespace:
    """The part of a ComponentModel an Instance reads (small whatever the model description's size:
    one request is one socket packet)."""
    md = cm.md
    return SimpleNamespace(name=cm.name, path=cm.path, md=SimpleNamespace(
        guid=md.guid, coSimulation=SimpleNamespace(modelIdentifier=md.coSimulation.modelIdentifier),
        logCategories=[SimpleNamespace(name=c.name) for c in (md.logCategories or [])]))


def _fmi_name(method: str) -> str:
    """fmpy's method name as the FMI function (``setupExperiment`` -> ``fmi2SetupExperiment``)."""
    return "fmi2" + method[:1].upper() + method[1:]
