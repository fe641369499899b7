"""Read a scenario TOML file and the files it ``extends`` into one merged document, with provenance.

The document is plain TOML data; provenance maps each key path (``("faults", 0, "k")``) to the
file that wrote it, so that every later message names the right file. Relative ``fmu`` paths
are resolved against the file that wrote them, before merging.
"""
from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..model import is_bare_name
from ..shipped import missing_hint


def _mark(prov: dict, value: Any, src: Path, prefix: tuple, srcprov: dict | None) -> None:
    if srcprov is not None:
        for pk, pv in srcprov.items():
            if pk[: len(prefix)] == prefix:
                prov[pk] = pv
        if prefix not in prov:
            prov[prefix] = src
        return
    prov[prefix] = src
    if isinstance(value, dict):
        for k, v in value.items():
            _mark(prov, v, src, prefix + (k,), None)


def _deep_merge(base: dict, over: dict, prov: dict, src: Path, srcprov: dict | None = None, prefix: tuple = ()) -> dict:
    """Merge ``over`` onto ``base`` (tables recursively, anything else replaced); track where keys came from."""
    out = dict(base)
    for k, v in over.items():
        key = prefix + (k,)
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v, prov, src, srcprov, key)
        else:
            for pk in [pk for pk in prov if pk[: len(key)] == key]:
                del prov[pk]
            out[k] = copy.deepcopy(v)
            _mark(prov, v, src, key, srcprov)
    return out


def _offending_line(path: Path, message: str) -> str:
    """The line tomllib's message points at, quoted: its messages (e.g. a key given twice,
    "Cannot overwrite a value") do not name the key."""
    m = re.search(r"at line (\d+)", message)
    if not m:
        return ""
    lines = path.read_bytes().decode("utf-8", "replace").splitlines()
    n = int(m.group(1))
    return f": line {n} is {lines[n - 1].strip()!r}" if 0 < n <= len(lines) else ""


def _absolutize_paths(doc: dict, src: Path) -> None:
    """Resolve relative ``fmu`` paths against the file that wrote them (before merging)."""
    comps = doc.get("components")
    if not isinstance(comps, dict):
        return
    for c in comps.values():
        if isinstance(c, dict) and isinstance(c.get("fmu"), str) and not is_bare_name(c["fmu"]):
            p = Path(c["fmu"])
            if not p.is_absolute():
                c["fmu"] = str((src.parent / p).resolve())


def read_toml(path: Path, _chain: tuple = ()) -> tuple[dict, dict, list[Path]]:
    """Read ``path`` and, recursively, the files it ``extends``; return (merged dict, provenance, files)."""
    path = Path(path).resolve()
    if path in _chain:
        cycle = " -> ".join(str(p) for p in _chain + (path,))
        raise InputError(f"{_chain[-1]}: extends: circular extends ({cycle})")
    if not path.is_file():
        if _chain:
            raise InputError(f"{_chain[-1]}: extends: base scenario file '{path}' does not exist")
        raise InputError(f"{path}: scenario file does not exist{missing_hint(path)}")
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}{_offending_line(path, str(exc))}") from None
    except UnicodeDecodeError as exc:  # TOML is UTF-8 by definition
        raise InputError(f"{path}: not a UTF-8 text file (byte {exc.object[exc.start:exc.start + 1]!r} at offset {exc.start}); "
                         "TOML files must be UTF-8") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read scenario: {exc}") from None
    _absolutize_paths(doc, path)
    ext = doc.pop("extends", None)
    if ext is None:
        bases = []
    elif isinstance(ext, str):
        bases = [ext]
    elif isinstance(ext, list) and all(isinstance(e, str) for e in ext):
        bases = ext
    else:
        raise InputError(f"{path}: extends: expected a file name or a list of file names, got {ext!r}")
    merged: dict = {}
    prov: dict = {}
    files: list[Path] = []
    for b in bases:
        bpath = Path(b)
        if not bpath.is_absolute():
            bpath = path.parent / bpath
        bdoc, bprov, bfiles = read_toml(bpath, _chain + (path,))
        merged = _deep_merge(merged, bdoc, prov, bfiles[0], bprov)
        files += bfiles
    merged = _deep_merge(merged, doc, prov, path)
    return merged, prov, [path] + files

