"""Overrides (``--set``, ``--step``, ``--stop-time``, ``--coupling``, a campaign's sweep) applied to
the merged document, before the one validation: an overridden value is checked exactly as if
the file had said it.

Keys (the public override grammar, see docs/scenario-format.md):

* ``comp.var``: a parameter or start value (into ``start`` if the scenario sets it there, else
  ``parameters``);
* ``simulation.<key>``: any key of ``[simulation]``; ``mavlink.<key>`` the same for ``[mavlink]``;
* ``faults.<name>.<param>`` and ``faults.<name>.events[<i>].<param>``: a fault addressed by its
  ``name`` (default ``<type>@<target>``), e.g. ``faults.gain@plant.u1.k``.

The names ``simulation``, ``mavlink`` and ``faults`` always mean the sections, never a component.
"""
from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..model import start_value_ok
from ..problems import Problem, suggest
from .sections import MAVLINK_KEYS, SIM_KEYS, fault_name

_SECTIONS = {"simulation": SIM_KEYS, "mavlink": MAVLINK_KEYS}  # KEY of a section table: the sections' own keys

_EVENT_KEY = re.compile(r"^(?P<name>.+)\.events\[(?P<i>\d+)\]\.(?P<param>[^.\[\]]+)$")


def parse_assignment(text: str) -> tuple[str, Any]:
    """``key=value`` -> (key, value); the value is read as a TOML value, a bare word as a string.
    Raises ValueError with the reason."""
    key, sep, rhs = text.partition("=")
    key, rhs = key.strip(), rhs.strip()
    if not sep or "." not in key or not key.split(".", 1)[0] or not key.split(".", 1)[1]:
        raise ValueError("expected component.variable=value (or simulation.KEY=value, faults.NAME.PARAM=value)")
    try:
        value = tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs
    return key, value


def apply_overrides(doc: dict, prov: dict, overrides: Iterable[str] | Mapping[str, Any] = (), *,
                    step: float | None = None, stop_time: float | None = None, coupling: str | None = None) -> list[Problem]:
    """Write the overrides into ``doc`` (marking their provenance); return the problems of keys
    that name nothing. Values are not checked here: the validation that follows checks them."""
    problems: list[Problem] = []
    for option, key, value in (("--step", "step", step), ("--stop-time", "stop_time", stop_time), ("--coupling", "coupling", coupling)):
        if value is not None:
            _set(doc, prov, ("simulation", key), value, Path(option))
    if isinstance(overrides, Mapping):
        triples = [(k, v, f"override {k}") for k, v in overrides.items()]
    else:
        triples = list(_parsed(overrides, problems))
    for key, value, label in triples:
        msg = _apply_one(doc, prov, key, value, Path(label))
        if msg:
            problems.append(Problem("error", f"{label}: {msg}"))
    return problems


def _parsed(texts: Iterable[str], problems: list[Problem]):
    for text in texts:
        try:
            key, value = parse_assignment(text)
        except ValueError as exc:
            problems.append(Problem("error", f"--set {text!r}: {exc}"))
            continue
        yield key, value, f"--set {text}"


def _set(doc: dict, prov: dict, key: tuple, value: Any, source: Path) -> None:
    table = doc
    for k in key[:-1]:  # the callers made sure the path exists
        table = table[k]
    table[key[-1]] = value
    for pk in [pk for pk in prov if pk[: len(key)] == key]:
        del prov[pk]
    prov[key] = source


def _apply_one(doc: dict, prov: dict, key: str, value: Any, source: Path) -> str | None:
    """Write one override; return what is wrong with its key, or None."""
    head, _, rest = key.partition(".")
    if head in _SECTIONS:
        keys = _SECTIONS[head]
        if not isinstance(doc.setdefault(head, {}), dict):
            return f"the scenario's '{head}' is not a table"
        if rest not in keys:
            return f"unknown key '{head}.{rest}'{suggest(rest, keys)}; allowed: {', '.join(keys)}"
        _set(doc, prov, (head, rest), value, source)
        return None
    if head == "faults":
        return _apply_fault(doc, prov, rest, value, source)
    return _apply_component(doc, prov, head, rest, value, source)


def _apply_fault(doc: dict, prov: dict, rest: str, value: Any, source: Path) -> str | None:
    faults = doc.get("faults")
    faults = faults if isinstance(faults, list) else []
    names = [fault_name(f) if isinstance(f, dict) else None for f in faults]
    m = _EVENT_KEY.match(rest)
    name, param = (m["name"], m["param"]) if m else (rest.rsplit(".", 1) + [""])[:2]
    if not name or not param:
        return "expected faults.NAME.PARAM or faults.NAME.events[I].PARAM"
    if name not in names:
        known = [n for n in names if n]
        return f"no fault named '{name}'{suggest(name, known)}; faults: {', '.join(known) or '(none)'}"
    i = names.index(name)
    if m is None:
        _set(doc, prov, ("faults", i, param), value, source)
        return None
    events, j = faults[i].get("events"), int(m["i"])
    if not isinstance(events, list) or not j < len(events) or not isinstance(events[j], dict):
        n = len(events) if isinstance(events, list) else 0
        return f"fault '{name}' has no events[{j}] ({n} event(s)): expected an index below {n}"
    _set(doc, prov, ("faults", i, "events", j, param), value, source)
    return None


def _apply_component(doc: dict, prov: dict, comp: str, var: str, value: Any, source: Path) -> str | None:
    comps = doc.get("components")
    comps = comps if isinstance(comps, dict) else {}
    table = comps.get(comp)
    if not isinstance(table, dict):
        return f"unknown component '{comp}'{suggest(comp, list(comps) + ['simulation', 'faults'])}"
    if not start_value_ok(value):
        return f"expected a number, true/false or a string, got {value!r}"
    tab = "start" if isinstance(table.get("start"), dict) and var in table["start"] else "parameters"
    if not isinstance(table.setdefault(tab, {}), dict):
        return f"the scenario's components.{comp}.{tab} is not a table"
    _set(doc, prov, ("components", comp, tab, var), value, source)
    return None
