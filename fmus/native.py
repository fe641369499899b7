"""Compile the FMUs' C loader (fmus/loader/uavcosim_loader.c) with the system C compiler.

The loader is what a host loads as ``binaries/linux64/<modelIdentifier>.so``; it finds a CPython
and forwards to pythonfmu's library (see the C file's header). Built once per build run; the
libpython of the interpreter running the build is compiled in as the "recorded" fallback, and
its installation (``sys.base_prefix``) as that library's home: the loader initialises an
interpreter it loaded with its own standard library, not the one of the ``python3`` on PATH.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

LOADER_SOURCE = Path(__file__).resolve().parent / "loader" / "uavcosim_loader.c"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-shared", "-fPIC", "-O2", "-Wall", "-Wextra")
LIBS = ("-ldl", "-lpthread")
WRAPPER_NAME = "pythonfmu-export.so"  # pythonfmu's library inside the FMU (the name the loader opens)


class NativeBuildError(Exception):
    """The loader could not be compiled; the message says what is missing."""


def fmi_include_dir() -> Path:
    """The FMI 2.0 headers shipped with fmpy (fmpy/c-code)."""
    import fmpy

    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [h for h in FMI_HEADERS if not (inc / h).is_file()]
    if missing:
        raise NativeBuildError(f"the FMI 2.0 headers {', '.join(missing)} are not in {inc} (fmpy's c-code folder)")
    return inc


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise NativeBuildError("no C compiler found: the FMUs' loader is compiled at build time "
                               "(install gcc, or set CC)")
    return cc


def recorded_libpython() -> str:
    """The shared libpython of the interpreter running the build, or '' if it has none."""
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if not libdir or not soname or not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    path = Path(libdir) / soname
    return str(path) if path.is_file() else ""


def recorded_home() -> str:
    """The home (prefix) of the build interpreter's standard library, or '' without a shared libpython.

    ``sys.base_prefix``, not ``sys.prefix``: a venv has no standard library of its own."""
    if not recorded_libpython():
        return ""
    stdlib = Path(sys.base_prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "os.py"
    return sys.base_prefix if stdlib.is_file() else ""


def _c_string(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def command(out: Path) -> list[str]:
    return [compiler(), *CFLAGS, f"-I{fmi_include_dir()}",
            f'-DUAVCOSIM_RECORDED_LIBPYTHON="{_c_string(recorded_libpython())}"',
            f'-DUAVCOSIM_RECORDED_PYTHONHOME="{_c_string(recorded_home())}"',
            str(LOADER_SOURCE), "-o", str(out), *LIBS]


def build_loader(out: Path) -> Path:
    """Compile the loader to ``out``; raise NativeBuildError with the compiler's output on failure."""
    if not sys.platform.startswith("linux"):
        raise NativeBuildError(f"the loader is built for linux64 only (this is {sys.platform})")
    cmd = command(out)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not out.is_file():
        raise NativeBuildError(f"compiling {LOADER_SOURCE.name} failed (exit {proc.returncode}):\n"
                               f"{' '.join(cmd)}\n{proc.stderr.strip()}")
    return out


def sources_readme(identifier: str) -> str:
    """sources/BUILD.txt of an FMU: how to rebuild its loader for another platform."""
    return f"""The binary binaries/linux64/{identifier}.so of this FMU is compiled from {LOADER_SOURCE.name}
(the FMI 2.0 headers beside it are the standard's). It finds a CPython >= 3.11 and forwards every
fmi2 call to pythonfmu's library binaries/linux64/{WRAPPER_NAME}; the model's code is Python,
under resources/. Rebuild (Linux, any C99 compiler):

    cc {' '.join(CFLAGS)} -I. {LOADER_SOURCE.name} -o {identifier}.so {' '.join(LIBS)}

optionally with -DUAVCOSIM_RECORDED_LIBPYTHON='"/path/to/libpython3.11.so.1.0"' as a fallback
interpreter and -DUAVCOSIM_RECORDED_PYTHONHOME='"/path/to/its/prefix"' as its home (without it
the home is found beside the library: <prefix>/lib/python3.X/os.py). Other POSIX systems need
the same source with their shared-library suffix; Windows uses pythonfmu's own binaries/win64/{identifier}.dll (see the project's docs/external-tools.md).
"""
