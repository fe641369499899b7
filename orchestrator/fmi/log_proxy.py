"""A per-instance formatting proxy for the FMI 2.0 logger (``log_proxy.c``).

FMI 2.0's ``fmi2CallbackLogger`` is variadic (``printf``-like). ctypes cannot receive variadic
arguments, so without a proxy a C FMU's ``"step %g failed", t`` would arrive as its format text.
fmpy's own proxy (``fmpy.logging.addLoggerProxy``) keeps ONE process-wide target: every FMU's
messages would reach the last instance's logger, and the process crashes once that instance is
freed. Ours carries the target in each instance's ``componentEnvironment`` instead.

The proxy is compiled once per user with the system C compiler (``$CC``, ``cc`` or ``gcc``) into
``$XDG_CACHE_HOME/uavcosim`` (default ``~/.cache/uavcosim``), named by the hash of its source.
Without a compiler, :func:`install` falls back to a plain ctypes logger: messages keep their
format text, and nothing else changes.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("log_proxy.c")
TextLogger = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


class _LogEnv(ctypes.Structure):
    _fields_ = [("target", TextLogger)]


_library: list = []  # [CDLL or None], filled on first use


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "uavcosim"


def _compile() -> ctypes.CDLL | None:
    source = SOURCE.read_bytes()
    target = _cache_dir() / f"log_proxy-{hashlib.sha256(source).hexdigest()[:16]}.so"
    if not target.is_file():
        cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
        if not cc:
            return None
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".so")
        os.close(fd)
        try:
            subprocess.run([cc, "-shared", "-fPIC", "-O2", "-o", tmp, str(SOURCE)], check=True, capture_output=True)
            os.replace(tmp, target)  # atomic: concurrent first uses never load a half-written file
        except (OSError, subprocess.CalledProcessError):
            Path(tmp).unlink(missing_ok=True)
            return None
    try:
        return ctypes.CDLL(str(target))
    except OSError:
        return None


def library() -> ctypes.CDLL | None:
    """The compiled proxy, or None where it cannot be built or loaded."""
    if not _library:
        _library.append(_compile())
    return _library[0]


def install(callbacks, on_text) -> list:
    """Route ``callbacks``' logger (an ``fmi2CallbackFunctions``) to ``on_text(instance, status,
    category, text)`` with the message formatted. Returns the ctypes objects that must stay alive
    as long as the instance does."""
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE

    def text_logger(env, instance, status, category, text):
        on_text(instance, status, category, text)

    lib = library()
    if lib is None:  # no compiler: the format text, unformatted
        plain = fmi2CallbackLoggerTYPE(lambda env, instance, status, category, message: on_text(instance, status, category, message))
        callbacks.logger = plain
        return [plain]
    target = TextLogger(text_logger)
    env = _LogEnv(target)
    callbacks.logger = ctypes.cast(lib.uavcosim_log_proxy, fmi2CallbackLoggerTYPE)
    callbacks.componentEnvironment = ctypes.cast(ctypes.pointer(env), ctypes.c_void_p)
    return [target, env]
