"""One ``Problem`` type for every validator (scenario, system, role check), and its helpers.

A validator returns a list of problems rather than raising on the first, so ``validate`` and
``check`` can print them all; :func:`raise_if_errors` turns the errors into one
:class:`~uavcosim.errors.InputError` that carries the list. Messages name the file (through the
provenance of merged keys), the key and what was expected.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from .errors import InputError

Severity = Literal["error", "warning"]


@dataclass(frozen=True)
class Problem:
    """One finding. ``severity`` is ``"error"`` or ``"warning"``.

    The role check fills the optional fields: ``kind`` a stable code (``missing``, ``unit``, ...),
    ``variable`` the role variable concerned, ``fmu_variable`` the FMU's, ``suggestion`` an FMU
    variable name that might be meant."""

    severity: Severity
    message: str
    kind: str = ""
    variable: str | None = None
    fmu_variable: str | None = None
    suggestion: str | None = None

    def __str__(self) -> str:
        tag = f"[{self.kind}] " if self.kind else ""
        return f"{self.severity}: {tag}{self.message}"


def errors_of(problems: list[Problem]) -> list[Problem]:
    return [p for p in problems if p.severity == "error"]


def raise_if_errors(problems: list[Problem], what: str = "invalid scenario") -> None:
    """InputError (with ``.problems``) if any problem is an error."""
    errs = errors_of(problems)
    if not errs:
        return
    if len(errs) == 1:
        raise InputError(errs[0].message, problems=problems)
    text = f"{what} ({len(errs)} problems):\n" + "\n".join(f"  - {p.message}" for p in errs)
    raise InputError(text, problems=problems)


def suggest(name: str, candidates) -> str:
    """`` (did you mean 'x'?)`` or ``""``."""
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    if not close:
        return ""
    if len(close) == 1:
        return f" (did you mean '{close[0]}'?)"
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"


# --------------------------------------------------------------------------------------------
# provenance: which file a key of a merged document came from

def key_text(key: tuple) -> str:
    """``("faults", 0, "k")`` -> ``faults[0].k``."""
    out = ""
    for k in key:
        if isinstance(k, int):
            out += f"[{k}]"
        else:
            out += ("." if out else "") + str(k)
    return out or "(top level)"


def file_of(prov: dict[tuple, Path], key: tuple, default: Path) -> Path:
    """The file that wrote ``key`` (or its closest enclosing table), else ``default``."""
    for n in range(len(key), -1, -1):
        p = prov.get(tuple(key[:n]))
        if p is not None:
            return p
    return default
