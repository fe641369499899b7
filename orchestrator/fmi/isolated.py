"""An FMU instance in its own worker process (``isolation = "process"``), behind the interface of
:class:`~uavcosim.fmi.instance.Instance` (FMI 2.0: :class:`IsolatedInstance`) or
:class:`~uavcosim.fmi.instance3.Instance3` (FMI 3.0: :class:`IsolatedInstance3`): the engine binds
and steps it exactly as an in-process instance, only its construction differs (:func:`isolated`).

Why: a third-party FMU may crash (SIGSEGV), hang, or refuse a second instance in one process
(``canBeInstantiatedOnlyOncePerProcess``). In a worker, a crash or a call that outlives
``step_timeout`` ends the run with a :class:`~uavcosim.errors.RunError` naming the component,
the FMI call, the simulation time and the signal or the timeout; the run keeps its rows.

One round trip per macro step: the bare entry points the hot loop calls (``bare_set_real``,
``bare_do_step``, ``bare_get_real`` and the Integer/Boolean ones from :meth:`bare`) defer the
setters into the next request, and ``do_step`` sends them with the step; the outputs read after a
step are learnt on the first read and then fetched in the step's reply (any other call in between
drops them). Each entry point carries its C type (FMI 3.0: ``fmi3SetInt8`` with ``c_int8``, ...),
so the worker's buffers are the ones the in-process instance would use. Start values and single
reads (``set_value``/``get_value``: arrays, strings, binaries) and the FMU state of a checkpoint
(``serialized_state``/``restore_serialized_state``: the bytes the FMU serialises, sent in chunks)
are run by the worker's own instance, so their results and messages are the in-process ones.
The protocol is in :mod:`uavcosim.fmi.worker`.
"""
from __future__ import annotations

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
from .fmu_log import FmuLog
from .instance import Instance
from .instance3 import C_TYPES, Instance3
from .model_description import is_fmi3
from .worker import MARKER, MAX_PACKET, PREFETCH_BASE, STATE_CHUNK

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
                [sys.executable, "-P", "-m", "uavcosim.fmi.worker", str(child.fileno()), str(mfile.fileno())],
                pass_fds=(child.fileno(), mfile.fileno()), stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            child.close()
            mfile.close()
        self.sock = parent
        self.buf = bytearray(MAX_PACKET)
        self.view = memoryview(self.buf)
        self.poll = select.poll()
        self.poll.register(parent, select.POLLIN)
        self.parts: list[bytes] = []  # the chunks of an FMU state the worker sent before its reply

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
            if msg[0] == "part":
                self.parts.append(msg[1])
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


def isolated(cm, logging_on: bool = True, *, timeout: float | None = None) -> IsolatedInstance:
    """The isolated instance of ``cm``'s FMU: FMI 3.0 or FMI 2.0 by its model description."""
    return (IsolatedInstance3 if is_fmi3(cm.md) else IsolatedInstance)(cm, logging_on, timeout=timeout)


def _ctype_of(fn: str):
    """The C type of the buffer of FMI function ``fn`` (``fmi2SetReal``, ``fmi3GetUInt16``, ...)."""
    type_ = fn[7:]  # after fmi2Set / fmi3Get
    if type_ in ("Real", "Float64"):
        return ctypes.c_double
    if fn.startswith("fmi2"):  # fmi2Integer and fmi2Boolean are C ints
        return ctypes.c_int
    return C_TYPES[type_]


class IsolatedInstance(Instance):
    """An FMI 2.0 :class:`Instance` whose FMU lives in a worker process (see the module docstring)."""

    # FMI function names in messages (IsolatedInstance3: FMI 3.0's)
    INSTANTIATE, FREE = "fmi2Instantiate", "fmi2Terminate/fmi2FreeInstance"
    SET_REAL, GET_REAL, DO_STEP = "fmi2SetReal", "fmi2GetReal", "fmi2DoStep"

    def __init__(self, cm, logging_on: bool = True, *, timeout: float | None = None):  # noqa: D107 - no Instance.__init__: nothing loads here
        self.cm, self.name = cm, cm.name
        self.log = FmuLog(self.LOG_KEEP)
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
            self.request([("init", _what_the_worker_needs(cm), logging_on)], self.INSTANTIATE)
        except RunError:
            self._ch.close()
            raise
        self.fmu = _RemoteFMU(self)
        self.c = self.c_obj = None  # the component pointer lives in the worker
        self.raw_set_real = self.bare_set_real = self.bare(self.SET_REAL)
        self.raw_get_real = self.bare_get_real = self.bare(self.GET_REAL)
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
        kind = _ctype_of(name)
        size = ctypes.sizeof(kind)
        if name[4:7] == "Set":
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

    def _key(self, fn: str, vr, n: int, kind) -> int:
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
        code, got = self.request([("step", t, h)], f"{self.DO_STEP}(t = {t:.9g}, h = {h:g})")[-1]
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
            return f"{self._fn_of(key)} (outputs, after {self.DO_STEP})"
        if not 0 <= i < len(ops):
            return "a call between FMI calls"
        op = ops[i]
        fmi, st, de = self.STATE_API
        if op[0] == "step":
            return f"{self.DO_STEP}(t = {op[1]:.9g}, h = {op[2]:g})"
        if op[0] in ("set", "get"):
            return f"{self._fn_of(op[1])} ({'inputs' if op[0] == 'set' else 'outputs'})"
        if op[0] == "call":
            return self.INSTANTIATE if op[1] == "instantiate" else self._fmi_name(op[1])
        if op[0] in ("setv", "getv"):
            return f"{self._value_call(op[0][:3].capitalize(), op[1])}({op[1].name})"
        if op[0] == "state_get":
            return f"{fmi}Get{st}/{fmi}Serialize{st}"
        if op[0] == "state_set":
            return f"{fmi}{de[0].upper()}{de[1:]}{st}/{fmi}Set{st}"
        return {"init": self.INSTANTIATE, "free": self.FREE}.get(op[0], op[0])

    def _fn_of(self, key: int | None) -> str:
        return next((ident[2] for ident, k in self._keys.items() if k == key), self.GET_REAL)

    def _fmi_name(self, method: str) -> str:
        """fmpy's method name as the FMI function (``setupExperiment`` -> ``fmi2SetupExperiment``)."""
        return f"fmi{self.fmi_version}{method[:1].upper()}{method[1:]}"

    @staticmethod
    def _value_call(verb: str, v) -> str:
        """The FMI 2.0 function that sets/gets ``v`` (``Set``/``Get``)."""
        return f"fmi2{verb}" + {"Enumeration": "Integer"}.get(v.type, v.type)

    # -- typed single values and FMU states: run by the worker's own instance

    def set_value(self, v, value) -> None:
        self.request([("setv", v, value, self.phase, self.t)], f"{self._value_call('Set', v)}({v.name})")

    def get_value(self, v):
        return self.request([("getv", v, self.phase, self.t)], f"{self._value_call('Get', v)}({v.name})")[-1]

    def serialized_state(self) -> bytes:
        """The FMU's state, serialised in the worker, as the bytes it sent (see the worker)."""
        self._ch.parts = []
        ops = [("state_get", self.phase, self.t, STATE_CHUNK)]
        size = self.request(ops, self._describe(ops, 0))[-1]
        data, self._ch.parts = b"".join(self._ch.parts), []
        if len(data) != size:  # pragma: no cover - a lost packet would be a bug in the protocol
            raise RunError(f"component '{self.name}' ({self.cm.path.name}): its worker sent {len(data)} of the FMU state's {size} bytes")
        return data

    def restore_serialized_state(self, data: bytes) -> None:
        """Send the state's bytes in chunks; the worker deserialises and sets it."""
        chunks = [data[i:i + STATE_CHUNK] for i in range(0, len(data), STATE_CHUNK)] or [b""]
        for chunk in chunks[:-1]:
            self.request([("state_put", chunk)], "sending the FMU state to the worker")
        ops = [("state_put", chunks[-1]), ("state_set", self.phase, self.t)]
        self.request(ops, self._describe(ops, 1))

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


class IsolatedInstance3(IsolatedInstance, Instance3):
    """An FMI 3.0 :class:`Instance3` whose FMU lives in a worker process. Its typed entry points
    (:meth:`Instance3.typed_buffers`) come from :meth:`scalars`, forwarded here to the worker,
    whose Instance3 handles nValues and array elements; messages name the FMI 3.0 calls
    (``fail`` and ``fmi_version`` are Instance3's)."""

    INSTANTIATE, FREE = "fmi3InstantiateCoSimulation", "fmi3Terminate/fmi3FreeInstance"
    SET_REAL, GET_REAL, DO_STEP = "fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"

    def scalars(self, name: str):
        return self.bare(name)

    def _fmi_name(self, method: str) -> str:
        if method == "setupExperiment":  # FMI 3.0 has no such call: Instance3 applies it at initialisation
            return "fmi3EnterInitializationMode (start/stop/tolerance)"
        return super()._fmi_name(method)

    @staticmethod
    def _value_call(verb: str, v) -> str:
        return f"fmi3{verb}" + {"Enumeration": "Int64"}.get(v.type, v.type)


def _what_the_worker_needs(cm) -> SimpleNamespace:
    """The part of a ComponentModel an Instance or Instance3 reads (small whatever the model
    description's size: one request is one socket packet): for FMI 3.0 also the event-mode flag
    (its message), the array elements and the variables that stand for them (their start values)."""
    md = cm.md
    elements = dict(getattr(cm, "elements", {}) or {})
    element_vars = {name: v for name, v in cm.vars.items() if v.vr in elements} if elements else {}
    return SimpleNamespace(name=cm.name, path=cm.path, elements=elements, vars=element_vars, md=SimpleNamespace(
        guid=md.guid, fmiVersion=md.fmiVersion,
        coSimulation=SimpleNamespace(modelIdentifier=md.coSimulation.modelIdentifier,
                                     hasEventMode=getattr(md.coSimulation, "hasEventMode", False)),
        logCategories=[SimpleNamespace(name=c.name) for c in (md.logCategories or [])]))
