"""Loading a scenario: the one path from a file to a validated :class:`~uavcosim.model.Scenario`.

1. read the file into a merged document with provenance (a TOML file and what it ``extends``:
   :mod:`.toml`; an SSP package: :mod:`uavcosim.ssp.reader`);
2. apply the overrides (``--set``, ``--step``, ``--stop-time``, ``--coupling``, a mapping) to that
   document (:mod:`.overrides`);
3. validate once, section by section (:mod:`.sections`).

An overridden value is therefore checked exactly as if the file had said it.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..model import Scenario
from ..problems import Problem
from .overrides import apply_overrides, parse_assignment
from .sections import parse_document
from .toml import read_toml

__all__ = ["load", "read_document", "parse_document", "apply_overrides", "parse_assignment"]


def read_document(path: Path | str) -> tuple[dict, dict, list[Path], list[Problem]]:
    """(document, provenance, files, problems) of a ``.toml`` scenario or an ``.ssp`` package.
    Raises InputError for a file that cannot be read at all."""
    path = Path(path)
    if path.suffix == ".ssp":
        from ..ssp.reader import read_ssp

        doc, problems = read_ssp(path)
        if doc is not None and not any(p.severity == "error" for p in problems):
            from ..ssp.role_outputs import add_role_outputs

            problems += add_role_outputs(doc, str(path.resolve()))
        return doc, {}, [path.resolve()], problems
    doc, prov, files = read_toml(path)
    return doc, prov, files, []


def load(path: Path | str, *, overrides: Iterable[str] | Mapping[str, Any] = (), step: float | None = None,
         stop_time: float | None = None, coupling: str | None = None) -> tuple[Scenario | None, list[Problem]]:
    """Read, override, validate; return (scenario or None, every problem)."""
    doc, prov, files, problems = read_document(path)
    if doc is None:
        return None, problems
    problems += apply_overrides(doc, prov, overrides, step=step, stop_time=stop_time, coupling=coupling)
    sc, more = parse_document(doc, Path(path).resolve(), prov, files)
    problems += more
    if sc is not None:  # what was asked on top of the file, for metrics.json
        items = overrides.items() if isinstance(overrides, Mapping) else ((o, None) for o in overrides)
        sc.overrides = [f"{k}={v!r}" if v is not None else str(k) for k, v in items]
        sc.overrides += [f"{opt}={v!r}" for opt, v in (("--step", step), ("--stop-time", stop_time), ("--coupling", coupling)) if v is not None]
    return (sc if not any(p.severity == "error" for p in problems) else None), problems
