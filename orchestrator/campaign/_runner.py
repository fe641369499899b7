"""The campaign engine's one door into the rest of uavcosim: load a point, validate it, run it.

Everything the campaign needs from the scenario loader and the run machinery goes through the
four functions here, so that switching to ``uavcosim.api`` (``load_scenario(path, overrides=...)``
and ``run_scenario(scenario, out_dir)``) changes this file only.

Today's ``uavcosim.scenario`` can override ``comp.var`` (``--set``) and three simulation keys, but
not fault parameters. So a point's overrides are applied here to the merged scenario document
(before parsing), and the scenario's own parser and FMU-interface checks then validate the result:
``comp.var`` lands where ``--set`` puts it (``start`` if the variable is there, else
``parameters``), ``simulation.<key>`` in ``[simulation]``, ``faults.<name>.<param>`` and
``faults.<name>.events[<i>].<param>`` in that fault's table. ``_apply_to_document`` is the part
that ``uavcosim.api.load_scenario(path, overrides=...)`` replaces.
"""
from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..scenario import (
    Problem,
    Scenario,
    load_merged,
    parse_dict,
    raise_if_errors,
    suggest,
)

_FAULT_KEY = re.compile(r"^faults\.(?P<name>.+?)(?:\.events\[(?P<i>\d+)\])?\.(?P<param>[A-Za-z_][A-Za-z0-9_]*)$")


def _fault_name(f: dict) -> str:
    return f.get("name") or f"{f.get('type')}@{f.get('target')}"  # the loader's default name


def _apply_to_document(doc: dict, key: str, value: Any) -> tuple:
    """Put one override into the merged document; return the document key path it set."""
    if key.startswith("simulation."):
        sim = doc.setdefault("simulation", {})
        name = key[len("simulation."):]
        sim[name] = value
        return ("simulation", name)
    if key.startswith("faults."):
        m = _FAULT_KEY.match(key)
        if m is None:
            raise InputError(f"'{key}': expected faults.<name>.<param> or faults.<name>.events[<i>].<param>")
        faults = doc.get("faults") if isinstance(doc.get("faults"), list) else []
        names = [_fault_name(f) for f in faults if isinstance(f, dict)]
        idx = next((j for j, f in enumerate(faults) if isinstance(f, dict) and _fault_name(f) == m["name"]), None)
        if idx is None:
            raise InputError(f"'{key}': the scenario has no fault named '{m['name']}'{suggest(m['name'], names)}; "
                             f"faults: {', '.join(names) or '(none)'}")
        fault = faults[idx]
        if m["i"] is None:
            fault[m["param"]] = value
            return ("faults", idx, m["param"])
        events = fault.get("events")
        i = int(m["i"])
        if not isinstance(events, list) or i >= len(events):
            n = len(events) if isinstance(events, list) else 0
            raise InputError(f"'{key}': fault '{m['name']}' has {n} event(s); expected an index below {n}")
        if not isinstance(events[i], dict):
            raise InputError(f"'{key}': fault '{m['name']}' events[{i}] is not a table")
        events[i][m["param"]] = value
        return ("faults", idx, "events", i, m["param"])
    comp, dot, var = key.partition(".")
    comps = doc.get("components") if isinstance(doc.get("components"), dict) else {}
    if not dot or not comp or not var:
        raise InputError(f"'{key}': expected comp.var, simulation.<key>, faults.<name>.<param> or faults.<name>.events[<i>].<param>")
    if comp not in comps:
        raise InputError(f"'{key}': unknown component '{comp}'{suggest(comp, comps)}; components: {', '.join(comps)}")
    table = "start" if var in (comps[comp].get("start") or {}) else "parameters"  # as --set does
    comps[comp].setdefault(table, {})[var] = value
    return ("components", comp, table, var)


def load_point(scenario: Path | str, overrides: dict[str, Any], *, label: str = "campaign point") -> Scenario:
    """The scenario at ``scenario`` with ``overrides`` applied, structurally validated.

    Raises InputError naming the scenario file, the key and what was expected; ``label`` says
    where the overriding values came from (e.g. the campaign file)."""
    doc, prov, files = load_merged(Path(scenario))
    doc = copy.deepcopy(doc)
    problems = []
    for key, value in overrides.items():
        try:
            path = _apply_to_document(doc, key, value)
        except InputError as exc:
            problems.append(Problem("error", f"{label}: {exc}"))
            continue
        for k in [k for k in prov if k[: len(path)] == path]:
            del prov[k]
        prov[path] = Path(f"{label} ({key} = {value!r})")
    sc, parsed = parse_dict(doc, Path(scenario).resolve(), prov, files)
    problems += [Problem(p.severity, p.message if label in p.message else f"{label}: {p.message}") for p in parsed]
    raise_if_errors(problems, f"{scenario}: invalid scenario")
    assert sc is not None
    return sc


def check_against_fmus(sc: Scenario, fmu_dir=None) -> None:
    """The scenario's checks that need the FMUs' model descriptions (no instantiation)."""
    from ..system import check_system

    _, problems = check_system(sc, fmu_dir)
    raise_if_errors(problems, f"{sc.path}: the point does not fit its FMUs")


def build_components(sc: Scenario, fmu_dir=None) -> dict[str, Path]:
    """Build (or find up to date) the bare-named components; return component -> FMU file."""
    from ..cmd_run import ensure_components

    ensure_components(sc, fmu_dir)
    return {name: c.resolve_fmu(fmu_dir).resolve() for name, c in sc.components.items()}


def run_point(scenario: Path | str, overrides: dict[str, Any], fmus: dict[str, str], out_dir: Path | str) -> dict[str, Any]:
    """Run one point with each component's FMU at the given local file; return metrics.json's dict.

    No build, no plots, no progress output: the campaign has built and shipped the FMUs."""
    from ..cmd_run import run_scenario

    sc = load_point(scenario, overrides)
    for name, path in fmus.items():
        sc.components[name].fmu_path = Path(path)
    _, data = run_scenario(sc, out_dir, build=False, plots=False)
    return data
