"""A throw-away FMI 2.0 host: ``python probe_host.py SPEC_JSON``, run by :mod:`uavcosim.fmi.binary`.

It loads the FMU's library and, if asked, instantiates it once (so a pythonfmu FMU imports its
bundled Python code, as it will in the run) and initialises it with the given start values (so
the FMU's own checks of its parameters run). Everything the FMU logs is collected, with every
category on (fmi2Instantiate's loggingOn; no category list is set, see fmu_log.py).

Prints one JSON line: ``{"failed": null | "fmi2...", "status": int, "log": [[status, text], ...]}``
and exits with ``os._exit`` (never frees the instance: the process ends here, and pythonfmu
releases a failed instance twice). A library that cannot be loaded raises, like ``ctypes.CDLL``,
and exits 1 with the reason on stderr. Imports nothing but the standard library, so it runs as a
plain script (not through the package), with the interpreter and environment of the run.
"""
import ctypes
import json
import os
import sys

spec = json.loads(sys.argv[1])
lib = ctypes.CDLL(spec["library"])
if not spec.get("instantiate"):
    os._exit(0)

log = []
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


def _logger(_env, _name, status, _category, message):  # variadic in C: the text arrives as its format
    log.append([status, (message or b"").decode("utf-8", "replace").replace("%%", "%")])


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", ALLOC), ("freeMemory", FREE),
                ("stepFinished", ctypes.c_void_p), ("componentEnvironment", ctypes.c_void_p)]


libc = ctypes.CDLL(None)
libc.calloc.restype = ctypes.c_void_p
libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
callbacks = Callbacks(LOGGER(_logger), ALLOC(libc.calloc), FREE(libc.free), None, None)


def done(failed=None, status=0):
    print(json.dumps({"failed": failed, "status": status, "log": log}), flush=True)
    os._exit(3 if failed else 0)


lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"probe", 1, spec["guid"].encode(), spec["resources"].encode(), ctypes.byref(callbacks), 0, 1)
if not c:
    done("fmi2Instantiate")
c = ctypes.c_void_p(c)
if spec.get("start") is None:
    done()


def call(name, *args):
    status = getattr(lib, name)(c, *args)
    if status > 1:  # fmi2Discard, fmi2Error, fmi2Fatal
        done(name, status)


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
done()
