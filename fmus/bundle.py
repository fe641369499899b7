"""What one FMU carries: the modules its class needs, under a package name unique to that build.

pythonfmu FMUs share one ``sys.modules`` per process. If every FMU bundled the same package, the
first one imported would serve all of them (and a later one whose extraction folder holds a
different build would silently run the first one's code). So each FMU gets its code under
``uavcosim_<Identifier>_<hash>``, the hash taken over everything bundled, and the pythonfmu runtime
it needs is bundled inside that package as ``<package>._pythonfmu``. Nothing in an FMU then has a
module name another FMU or build could own.

Only the import closure of the component's module is bundled (found by reading ``import``
statements, not by importing), plus ``params/*.toml`` when ``core/params.py`` is part of it.
Bundled files are rewritten in exactly one way: import lines naming ``uavcosim_fmus`` or
``pythonfmu`` name the unique package instead.

The name is a promise about content, so it is checked: the build records the sha256 of every file
of the package as written into the FMU (in the entry script, and as ``files`` in
``resources/uavcosim_build.json``), and the entry script runs :func:`check_sealed` on every
instantiation, before it imports anything of the package (:func:`sealed_problem`). A package whose files differ (an FMU unzipped, edited and zipped again keeps its
name) is refused with a message naming the FMU and the files: imported, it would share the name
with the original build, so whichever copy a process loaded first would run for both. Refusing
(rather than loading it under a name of its own) keeps the rule "one name, one content" without
rewriting the edited code at run time; the fix is a rebuild, which names the new content anew.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

PACKAGE = "uavcosim_fmus"
PACKAGE_DIR = Path(__file__).resolve().parent
RUNTIME = "_pythonfmu"  # subpackage holding pythonfmu's runtime modules inside each FMU
# pythonfmu's modules an FMU imports at run time (the builder and its CLI are not needed).
PYTHONFMU_RUNTIME = ("enums.py", "fmi2slave.py", "variables.py", "logmsg.py", "default_experiment.py", "_version.py")

_IMPORT_LINE = re.compile(r"^(\s*(?:from|import)\s+)(uavcosim_fmus|pythonfmu)\b", re.MULTILINE)


@dataclass(frozen=True)
class Bundle:
    """The files of one FMU's code: path inside the unique package -> source file."""

    files: dict[str, Path]
    entry_module: str  # dotted module path of the component class, relative to the package

    def digest(self, *extra: bytes) -> str:
        h = hashlib.sha256()
        for rel in sorted(self.files):
            h.update(f"\0{rel}\0".encode())
            h.update(self.files[rel].read_bytes())
        for e in extra:
            h.update(b"\0" + e)
        return h.hexdigest()


def unique_package(identifier: str, digest: str) -> str:
    return f"uavcosim_{identifier}_{digest[:12]}"


def rewrite_imports(text: str, package: str) -> str:
    """Import lines naming uavcosim_fmus or pythonfmu name ``package`` (or its runtime) instead."""
    return _IMPORT_LINE.sub(lambda m: m.group(1) + (package if m.group(2) == PACKAGE else f"{package}.{RUNTIME}"), text)


def _module_file(parts: tuple[str, ...]) -> Optional[Path]:
    """The file of module uavcosim_fmus.<parts...> (a package's __init__.py), or None."""
    base = PACKAGE_DIR.joinpath(*parts)
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _statements(tree: ast.AST):
    """Every statement of a module, at any depth (function, class, if, try, with, match bodies):
    an import is always a statement, so expressions need not be walked (ast.walk visits them all,
    about half of every run's build check)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        for value in node.__dict__.values():
            if isinstance(value, list):
                for item in value:
                    if isinstance(item, (ast.stmt, ast.excepthandler, ast.match_case)):
                        if isinstance(item, ast.stmt):
                            yield item
                        todo.append(item)


def _imported(tree: ast.AST, package: tuple[str, ...]) -> set[tuple[str, ...]]:
    """uavcosim_fmus modules (as parts below the package) a module imports; ``package`` is the
    importing module's package, for relative imports."""
    found = set()
    for node in _statements(tree):
        names: list[tuple[str, ...]] = []
        if isinstance(node, ast.Import):
            names = [tuple(a.name.split(".")) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                mod = base + tuple((node.module or "").split(".")) if node.module else base
                mod = (PACKAGE,) + mod
            else:
                mod = tuple((node.module or "").split("."))
            names = [mod] + [mod + (a.name,) for a in node.names]  # "from pkg import module"
        for name in names:
            if name[:1] == (PACKAGE,):
                found.add(name[1:])
    return found


@functools.lru_cache(maxsize=256)
def _imports_of(source: str, filename: str, package: tuple[str, ...]) -> frozenset[tuple[str, ...]]:
    """:func:`_imported` of a module's source, parsed once per content: the components share
    most modules, and every build check (each ``uavcosim run``, each campaign) walks them all."""
    return frozenset(_imported(ast.parse(source, filename), package))


def collect(entry: str, extra_module: Optional[Path] = None) -> Bundle:
    """The bundle of the class in module ``entry`` (``uavcosim_fmus.x.y``, or the name of
    ``extra_module``, a single top-level file that is bundled into the package)."""
    import pythonfmu

    files: dict[str, Path] = {"__init__.py": PACKAGE_DIR / "__init__.py"}
    todo: list[tuple[tuple[str, ...], Path]] = []
    if extra_module is not None:
        files[extra_module.name] = extra_module
        todo.append(((), extra_module))
        entry_module = extra_module.stem
    else:
        parts = tuple(entry.split("."))[1:]
        todo.append((parts[:-1], _module_file(parts)))
        entry_module = ".".join(parts)
        files["/".join(parts) + ".py"] = _module_file(parts)
    seen: set[Path] = set()
    while todo:
        package, path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for parts in _imports_of(path.read_text(), str(path), package):
            file = _module_file(parts)
            if file is None:
                continue  # "from pkg import name" where name is not a module
            rel = file.relative_to(PACKAGE_DIR).as_posix()
            for i in range(1, len(parts)):  # every enclosing package's __init__.py
                init = PACKAGE_DIR.joinpath(*parts[:i], "__init__.py")
                files.setdefault(init.relative_to(PACKAGE_DIR).as_posix(), init)
            files[rel] = file
            todo.append((parts if file.name == "__init__.py" else parts[:-1], file))
    if "core/params.py" in files:
        for toml in sorted((PACKAGE_DIR / "params").glob("*.toml")):
            files[f"params/{toml.name}"] = toml
    runtime = Path(pythonfmu.__file__).resolve().parent
    for name in PYTHONFMU_RUNTIME:
        files[f"{RUNTIME}/{name}"] = runtime / name
    return Bundle(files, entry_module)


def write(bundle: Bundle, package: str, dest: Path) -> Path:
    """Write the bundle as package ``package`` under directory ``dest``; return the package dir."""
    root = dest / package
    for rel, src in bundle.files.items():
        out = root / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.suffix == ".py":
            out.write_text(rewrite_imports(src.read_text(), package))
        else:
            out.write_bytes(src.read_bytes())
    (root / RUNTIME / "__init__.py").write_text(
        '"""pythonfmu\'s run-time modules, bundled under this FMU\'s own package name."""\n')
    return root


# ---------------------------------------------------------------------------- sealing by content
# These are self-contained (imports inside; they call only each other): build.py copies their
# source into every FMU's entry script, which runs them before the package is imported.
def file_hashes(root):
    """sha256 (hex) of every file under ``root``, keyed by its '/'-separated path below it;
    bytecode caches (``__pycache__``, written at run time) left out."""
    import hashlib
    import os

    found = {}
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in files:
            path = os.path.join(folder, name)
            with open(path, "rb") as f:
                found[os.path.relpath(path, root).replace(os.sep, "/")] = hashlib.sha256(f.read()).hexdigest()
    return found


def changed_files(built: dict, found: dict) -> list:
    """Paths whose hashes differ between two :func:`file_hashes` maps (either side may lack one)."""
    return sorted(n for n in set(built) | set(found) if built.get(n) != found.get(n))


def sealed_problem(identifier, package, built, entry_globals):
    """None if the FMU's bundled ``package`` holds exactly the files ``built`` (path -> sha256,
    recorded at build in the entry script), else the message refusing it (see the module docstring)."""
    import ctypes
    import os
    import sys

    # pythonfmu puts the instantiated FMU's resources folder first on sys.path before it runs the
    # entry script (``__file__`` stays the first FMU's when several share the script's name).
    here = sys.path[0] if sys.path and os.path.isfile(os.path.join(sys.path[0], package + "_entry.py")) \
        else os.path.dirname(os.path.abspath(entry_globals.get("__file__", "")))
    found = file_hashes(os.path.join(here, package))
    changed = changed_files(built, found)
    if not changed:
        return None
    # pythonfmu 0.7 releases a reference to these globals it never took (base.py,
    # keep_loader_globals_alive): take it here, since the package that would is not imported.
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(entry_globals))
    what = ", ".join(f"{n} ({'added' if n not in built else 'missing' if n not in found else 'changed'})"
                     for n in changed)
    return (f"{identifier}: the bundled code {package} in {here} is not what was built under that name "
            f"({what}). An FMU edited in place keeps its build's package name, so another copy of the "
            f"build loaded in the same process would run instead of (or with) the edit; it is refused. "
            f"Rebuild it from the changed sources (uavcosim build; a new build gets a name of its own).")


def refusing_class(message, entry_globals):
    """The class pythonfmu instantiates in place of a refused FMU: its constructor raises
    ImportError(message), which pythonfmu logs (fmi2Instantiate then returns NULL).

    pythonfmu picks the class deriving from one named ``Fmi2Slave`` with the deepest MRO among
    the names the entry script binds, and takes it from the module's globals; a raise in the
    script itself is reported only on its first import in a process, later ones lose the text."""
    import ctypes

    base = type("Fmi2Slave", (), {"__module__": "uavcosim_refused"})  # not the refused package's
    refused = type("RefusedFMU", (base,), {"__module__": "uavcosim_refused", "__init__": _raise_import_error(message)})
    entry_globals["RefusedFMU"] = refused
    # pythonfmu's error path releases its reference to the class once more than it took.
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(refused))
    return refused


def _raise_import_error(message):
    def __init__(self, **_kwargs):
        raise ImportError(message)
    return __init__
