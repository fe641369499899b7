"""The worker process of an isolated component (``isolation = "process"``): one FMU instance,
driven through a socket by :class:`uavcosim.fmi.isolated.IsolatedInstance`.

Started as ``python -m uavcosim.fmi.worker SOCKET_FD MARKER_FD``. Each request is one pickled
list of operations, run in order on a real :class:`~uavcosim.fmi.instance.Instance` (FMI 2.0)
or :class:`~uavcosim.fmi.instance3.Instance3` (FMI 3.0, chosen by the model description the
``init`` operation carries); the reply is one pickled tuple. A macro step is one request (``set``
inputs, ``step``, then the outputs registered with ``prefetch``), so it costs one round trip.
Each registered entry point has its own C buffer of its FMI type (``c_double`` for Real/Float64,
``c_int`` for FMI 2.0 Integer/Boolean, the FMI 3.0 type's own C type otherwise), so values cross
the socket as the bytes the FMU reads and writes. Log messages are sent the moment the FMU logs
them (``("log", text)`` packets), so the last words of an FMU that then crashes reach the parent.
Before each operation the worker writes its index into the shared marker page: if the FMU
crashes or hangs, the parent reads there which FMI call it was in.

FMU states (checkpoints) travel as bytes: ``state_get`` serialises the FMU's state here
(Get + Serialize FMU state) and sends it in ``("part", bytes)`` packets of the size the parent
asks (:data:`STATE_CHUNK`) before the reply; ``state_put`` collects such chunks from the parent
and ``state_set`` deserialises and sets them.

The worker ignores SIGINT/SIGTERM/SIGHUP (the parent decides when the run ends and frees the
instance) and dies with its parent (PR_SET_PDEATHSIG on Linux), even while hanging in an FMU.
"""
from __future__ import annotations

import collections
import ctypes
import mmap
import pickle
import signal
import socket
import struct
import sys

from ..errors import RunError
from .instance import Instance
from .instance3 import Instance3
from .model_description import is_fmi3

MARKER = struct.Struct("<i")  # index of the operation in progress (-1: idle); prefetch j: 1000 + j
PREFETCH_BASE = 1000
MAX_PACKET = 1 << 20
STATE_CHUNK = MAX_PACKET - (1 << 16)  # bytes of FMU state per packet (room left for pickle's framing)


class _StreamedLog(collections.deque):
    """The instance's log, each message also sent to the parent at once."""

    def __init__(self, send, maxlen):
        super().__init__(maxlen=maxlen)
        self._send = send

    def append(self, text):
        super().append(text)
        self._send(("log", text))


class _Streamed:
    """Mixin: the instance's log is streamed to the parent (set before the instantiation can log)."""

    send = None

    @property
    def log(self):
        return self._log

    @log.setter
    def log(self, value):
        self._log = _StreamedLog(self.send, value.maxlen)


class _WorkerInstance(_Streamed, Instance):
    """An FMI 2.0 Instance whose log is streamed to the parent."""


class _WorkerInstance3(_Streamed, Instance3):
    """An FMI 3.0 Instance3 whose log is streamed to the parent."""


class Worker:
    def __init__(self, sock: socket.socket, marker: mmap.mmap):
        self.sock, self.marker = sock, marker
        self.inst: Instance | None = None
        self.table: dict[int, tuple] = {}  # key -> (function, vr array, count, buffer, size in bytes)
        self.prefetch: list[int] = []
        self.incoming: list[bytes] = []  # chunks of an FMU state sent by the parent (state_put)

    def send(self, obj) -> None:
        self.sock.send(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))

    def serve(self) -> None:
        buf = bytearray(MAX_PACKET)
        while True:
            n = self.sock.recv_into(buf)
            if n == 0:  # the parent has gone
                return
            ops = pickle.loads(memoryview(buf)[:n])
            reply, done = self.run(ops)
            MARKER.pack_into(self.marker, 0, -1)
            self.send(("reply", *reply))
            if done:
                return

    def run(self, ops: list) -> tuple[tuple, bool]:
        """((results, error), done): error is None or (index, kind, detail)."""
        results: list = []
        for i, op in enumerate(ops):
            MARKER.pack_into(self.marker, 0, i)
            try:
                res = getattr(self, "op_" + op[0])(*op[1:])
            except RunError as exc:  # its kind travels too: a Terminated or ComponentDiverged stays one
                return (results, (i, "runerror", (type(exc).__name__, str(exc), getattr(exc, "component", None),
                                                   getattr(exc, "t", None)))), False
            except Exception as exc:
                return (results, (i, "exc", f"{type(exc).__name__}: {exc}")), False
            if op[0] == "free":
                return (results + [res], None), True
            if op[0] == "set" and res > 1:
                return (results, (i, "status", res)), False
            results.append(res)
        return (results, None), False

    # -- operations

    def op_init(self, cm, logging_on: bool):
        _Streamed.send = self.send
        self.inst = (_WorkerInstance3 if is_fmi3(cm.md) else _WorkerInstance)(cm, logging_on)
        return None

    def op_reg(self, key: int, fn_name: str, vrs: list[int], ctype):
        """Register an entry point of the hot loop: ``fn_name`` on ``vrs`` with a buffer of ``ctype``."""
        inst = self.inst
        n = len(vrs)
        if isinstance(inst, Instance3):  # FMI 3.0: the typed calls with their nValues and array elements
            fn = inst.scalars(fn_name)
        else:
            fn = {"fmi2SetReal": inst.bare_set_real, "fmi2GetReal": inst.bare_get_real}.get(fn_name) or inst.bare(fn_name)
        buf = (ctype * max(n, 1))()
        self.table[key] = (fn, (ctypes.c_uint * max(n, 1))(*vrs), ctypes.c_size_t(n), buf, ctypes.sizeof(ctype) * n)

    def op_set(self, key: int, data: bytes) -> int:
        fn, vr, n, buf, size = self.table[key]
        ctypes.memmove(buf, data, size)
        return fn(self.inst.c_obj, vr, n, buf)

    def op_get(self, key: int) -> tuple[int, bytes]:
        fn, vr, n, buf, size = self.table[key]
        code = fn(self.inst.c_obj, vr, n, buf)
        return code, ctypes.string_at(buf, size)

    def op_prefetch(self, key: int):
        if key not in self.prefetch:
            self.prefetch.append(key)

    def op_step(self, t: float, h: float) -> tuple[int, list]:
        inst = self.inst
        code = inst.bare_do_step(inst.c_obj, ctypes.c_double(t), ctypes.c_double(h), ctypes.c_int(1))
        got = []
        if code <= 1:
            for j, key in enumerate(self.prefetch):
                MARKER.pack_into(self.marker, 0, PREFETCH_BASE + j)
                got.append((key, *self.op_get(key)))
        return code, got

    def op_call(self, method: str, args: tuple, kwargs: dict, phase: str, t: float):
        inst = self._at(phase, t)
        return inst.call(method, lambda: getattr(inst.fmu, method)(*args, **kwargs))

    def _at(self, phase: str, t: float) -> Instance:
        inst = self.inst
        inst.phase, inst.t = phase, t
        return inst

    def op_setv(self, v, value, phase: str, t: float):
        """A start value or a single typed set (``Instance.set_value``: arrays, strings, binaries)."""
        self._at(phase, t).set_value(v, value)

    def op_getv(self, v, phase: str, t: float):
        return self._at(phase, t).get_value(v)

    def op_state_get(self, phase: str, t: float, chunk: int) -> int:
        """The FMU's serialised state, sent in ``part`` packets of ``chunk`` bytes; returns its size."""
        data = self._at(phase, t).serialized_state()
        for i in range(0, len(data), chunk):
            self.send(("part", data[i:i + chunk]))
        return len(data)

    def op_state_put(self, chunk: bytes):
        self.incoming.append(chunk)

    def op_state_set(self, phase: str, t: float):
        data, self.incoming = b"".join(self.incoming), []
        self._at(phase, t).restore_serialized_state(data)

    def op_free(self, terminate: bool):
        if self.inst is not None:
            self.inst.terminate_and_free(terminate)
        return None


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover
            pass


def main(argv: list[str]) -> int:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_IGN)
    _die_with_parent()
    sock = socket.socket(fileno=int(argv[0]))
    marker = mmap.mmap(int(argv[1]), mmap.PAGESIZE)
    worker = Worker(sock, marker)
    worker.send(("ready",))
    worker.serve()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
