"""A throw-away FMI 2.0 host: ``python probe_host.py < SPECS_JSON``, run by :mod:`uavcosim.fmi.binary`.

Reads a JSON list of probe specs on stdin and works through them in order, all in this one
process. For each it loads the FMU's library and, if asked, instantiates it once (so a pythonfmu
FMU imports its bundled Python code, as it will in the run) and initialises it with the given
start values (so the FMU's own checks of its parameters run). Everything the FMU logs is
collected, with every category on (fmi2Instantiate's loggingOn; no category list is set, see
fmu_log.py).

Prints one JSON line per spec, as soon as it is answered:
``{"index": i, "load_error": null | "OSError: ...", "failed": null | "fmi2...", "status": int,
"log": [[status, text], ...]}``. A library that crashes the process leaves its spec and the
following ones unanswered: the parent probes those again one per process. Never frees an
instance (the process ends with ``os._exit``, and pythonfmu releases a failed instance twice).
Imports nothing but the standard library, so it runs as a plain script (not through the
package), with the interpreter and environment of the run.
"""
import ctypes
import json
import os
import sys

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
log = []  # the current spec's messages


def _logger(_env, _name, status, _category, message):  # variadic in C: the text arrives as its format
    log.append([status, (message or b"").decode("utf-8", "replace").replace("%%", "%")])


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOC), ("freeMemory", FREE),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


class Refused(Exception):
    def __init__(self, failed, status=0):
        self.failed, self.status = failed, status


libc = ctypes.CDLL(None)
libc.calloc.restype = ctypes.c_void_p
libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
callbacks = Callbacks(LOGGER(_logger), ALLOC(libc.calloc), FREE(libc.free), None, None)


def probe(spec):
    """Load, instantiate and initialise as ``spec`` asks; raises Refused naming the call that failed."""
    lib = ctypes.CDLL(spec["library"])
    if not spec.get("instantiate"):
        return
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
    c = lib.fmi2Instantiate(b"probe", 1, spec["guid"].encode(), spec["resources"].encode(), ctypes.byref(callbacks), 0, 1)
    if not c:
        raise Refused("fmi2Instantiate")
    c = ctypes.c_void_p(c)
    if spec.get("start") is None:
        return

    def call(name, *args):
        status = getattr(lib, name)(c, *args)
        if status > 1:  # fmi2Discard, fmi2Error, fmi2Fatal
            raise Refused(name, status)

    call("fmi2SetupExperiment", 0, ctypes.c_double(0.0), ctypes.c_double(spec["start_time"]), 0, ctypes.c_double(0.0))
    for kind, vr, value in spec["start"]:  # before initialisation mode, as the run sets them
        ref = (ctypes.c_uint * 1)(vr)
        if kind == "Real":
            call("fmi2SetReal", ref, ctypes.c_size_t(1), (ctypes.c_double * 1)(value))
        elif kind == "Boolean":
            call("fmi2SetBoolean", ref, ctypes.c_size_t(1), (ctypes.c_int * 1)(int(value)))
        elif kind == "String":
            call("fmi2SetString", ref, ctypes.c_size_t(1), (ctypes.c_char_p * 1)(str(value).encode()))
        else:  # Integer, Enumeration
            call("fmi2SetInteger", ref, ctypes.c_size_t(1), (ctypes.c_int * 1)(int(value)))
    call("fmi2EnterInitializationMode")
    call("fmi2ExitInitializationMode")


for index, spec in enumerate(json.loads(sys.stdin.read())):
    log = []
    answer = {"index": index, "load_error": None, "failed": None, "status": 0}
    try:
        probe(spec)
    except OSError as exc:  # ctypes.CDLL: the dynamic loader's reason
        answer["load_error"] = f"{type(exc).__name__}: {exc}"
    except Refused as exc:
        answer.update(failed=exc.failed, status=exc.status)
    answer["log"] = log
    print(json.dumps(answer), flush=True)
os._exit(0)
