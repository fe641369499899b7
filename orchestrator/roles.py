"""Interface contracts ("roles") and checking an FMU against one before anything runs.

A role (``plant``, ``trajectory``, ``position_controller``, ``attitude_controller``) is data in
``roles/<role>.toml``: the variables a component in that position of the loop must offer, with
causality and unit. Any FMU, ours or a third party's (e.g. a Simulink export), may play a role
if its variables can be mapped onto the role's names.

:func:`check_fmu_against_role` compares a model description (as read by
``fmpy.read_model_description``) with a role and returns a list of :class:`Problem`. It does
not load or instantiate the FMU. :func:`check_fmu` also looks inside the FMU archive for a
binary for this platform. Nothing here imports ``uavcosim_fmus``.
"""
from __future__ import annotations

import difflib
import os
import re
import tomllib
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal

from .errors import InputError
from .fmi.model_description import capability_findings, read_model_description, standard_findings, unit_of
from .fmi.units import compare_units
from .model import is_multiple
from .problems import Problem, Severity

ROLES_DIR = Path(__file__).resolve().parent / "roles"


# ---------------------------------------------------------------------------------------------
# roles


@dataclass(frozen=True)
class RoleVariable:
    name: str
    causality: Literal["input", "output"]
    unit: str
    description: str = ""
    optional: bool = False


@dataclass(frozen=True)
class Role:
    name: str
    description: str
    inputs: tuple[RoleVariable, ...]
    outputs: tuple[RoleVariable, ...]

    @property
    def variables(self) -> tuple[RoleVariable, ...]:
        return self.inputs + self.outputs

    def variable(self, name: str) -> RoleVariable | None:
        return next((v for v in self.variables if v.name == name), None)


def available_roles() -> list[str]:
    return sorted(p.stem for p in ROLES_DIR.glob("*.toml"))


def _parse_role(name: str, data: dict, source: str) -> Role:
    def variables(key: str, causality: str) -> tuple[RoleVariable, ...]:
        table = data.get(key, {})
        if not isinstance(table, dict):
            raise InputError(f"{source}: [{key}] must be a table of variables")
        out = []
        for var, spec in table.items():
            if not isinstance(spec, dict) or not isinstance(spec.get("unit"), str):
                raise InputError(f"{source}: {key}.{var} must be a table with a string 'unit'")
            out.append(RoleVariable(var, causality, spec["unit"], spec.get("description", ""),
                                    bool(spec.get("optional", False))))
        return tuple(out)

    role = Role(data.get("role", name), data.get("description", ""), variables("inputs", "input"),
                variables("outputs", "output"))
    names = [v.name for v in role.variables]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InputError(f"{source}: variables declared both as input and output: {', '.join(sorted(dup))}")
    return role


@cache
def load_role(name: str) -> Role:
    """The role ``name`` from ``roles/<name>.toml``; :class:`InputError` if there is none."""
    path = ROLES_DIR / f"{name}.toml"
    if not re.fullmatch(r"[A-Za-z0-9_]+", name) or not path.is_file():
        raise InputError(f"unknown role {name!r}; known roles: {', '.join(available_roles())}")
    with path.open("rb") as f:
        return _parse_role(name, tomllib.load(f), str(path))


def _norm(name: str) -> str:
    return re.sub(r"[^0-9a-z]", "", name.lower())


def suggest_names(role_name: str, candidates: Iterable[str]) -> list[str]:
    """FMU names that look like ``role_name``: equal ignoring case; else the last dotted part
    equal ignoring case (``cmd.thrust`` for ``thrust``); else a close spelling. Indexed names
    (``meas.att[1]``) are only offered on a close spelling, never by position."""
    candidates = list(candidates)
    low = role_name.lower()
    tiers = [
        [c for c in candidates if c.lower() == low],
        [c for c in candidates if "[" not in c and "." in c and c.rsplit(".", 1)[1].lower() == low],
    ]
    for tier in tiers:
        if tier:
            return sorted(tier)
    by_norm: dict[str, list[str]] = {}
    for c in candidates:
        by_norm.setdefault(_norm(c), []).append(c)
    close = difflib.get_close_matches(_norm(role_name), list(by_norm), n=3, cutoff=0.8)
    return sorted(c for n in close for c in by_norm[n])


def check_fmu_against_role(
    model_description,
    role: str | Role,
    mapping: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    macro_step: float = 0.005,
) -> list[Problem]:
    """Compare ``model_description`` (fmpy ``ModelDescription``) with ``role``.

    ``mapping``: role variable name -> FMU variable name (names not mapped are looked up as is).
    ``units``: units for FMU variables that declare none, keyed by FMU or role name (as the
    scenario's ``units`` table). ``macro_step``: the master's communication step in s.
    """
    role = load_role(role) if isinstance(role, str) else role
    mapping = dict(mapping or {})
    units = dict(units or {})
    md = model_description
    problems: list[Problem] = []

    def add(sev: Severity, kind: str, msg: str, **kw):
        problems.append(Problem(sev, msg, kind, **kw))

    fmu_vars = {v.name: v for v in md.modelVariables}

    # -- the mapping itself
    for rname, fname in mapping.items():
        if role.variable(rname) is None:
            add("error", "mapping", f"--map {rname}={fname}: {rname!r} is not a variable of role {role.name!r}",
                variable=rname, fmu_variable=fname)
    targets: dict[str, list[str]] = {}
    for rv in role.variables:
        targets.setdefault(mapping.get(rv.name, rv.name), []).append(rv.name)

    claimed: set[str] = set()  # FMU variables that some role variable resolves to
    for rv in role.variables:
        fname = mapping.get(rv.name, rv.name)
        what = f"role {rv.causality} {rv.name!r} [{rv.unit}]"
        var = fmu_vars.get(fname)
        if var is None:
            if rv.name in mapping:
                add("error", "mapping", f"{what} is mapped to {fname!r}, which the FMU does not have",
                    variable=rv.name, fmu_variable=fname)
                continue
            if rv.optional:
                continue
            _missing(add, rv, what, fmu_vars, targets)
            continue
        claimed.add(fname)
        where = f"{what} (FMU variable {fname!r})" if fname != rv.name else what
        if var.type not in ("Real", "Float64"):
            add("error", "type", f"{where} has type {var.type}; expected Real", variable=rv.name, fmu_variable=fname)
        elif getattr(var, "dimensions", None):  # FMI 3.0 arrays are not addressable (docs/scenario-format.md)
            add("error", "type", f"{where} is an array ({var.type}[{','.join(str(d.start) for d in var.dimensions)}]); "
                "expected a scalar (a role check maps scalars only; a scenario can connect the elements, 'x[1]', ...)",
                variable=rv.name, fmu_variable=fname)
        if var.causality != rv.causality:
            add("error", "causality", f"{where} has causality {var.causality!r}; expected {rv.causality!r}",
                variable=rv.name, fmu_variable=fname)
        if len(targets.get(fname, [])) > 1 and rv.name == targets[fname][0]:
            sev: Severity = "error" if rv.causality == "input" else "warning"
            add(sev, "mapping", f"FMU variable {fname!r} is used for several role variables: "
                f"{', '.join(targets[fname])}", variable=rv.name, fmu_variable=fname)
        _check_unit(add, where, rv, fname, var, units, md)

    _check_extras(add, role, fmu_vars, claimed)
    problems.extend(_check_capabilities(md, macro_step))
    return problems


# What a signal is, read from its description and name: a reference (desired, commanded) or a
# measurement (state, estimate). A suggestion never crosses the two: 'psi' (measured yaw) is not
# 'ref.psi' (the desired yaw) however alike the names.
_REFERENCE_WORDS = {"ref", "reference", "desired", "command", "cmd", "setpoint", "demand", "target"}
_MEASURED_WORDS = {"meas", "measured", "measurement", "actual", "state", "feedback", "sensor", "estimated"}
_STOP_WORDS = {"the", "of", "a", "an", "in", "on", "to", "and", "for", "angle", "total", "value"}


def _words(*texts: str | None) -> set[str]:
    return {w for t in texts if t for w in re.split(r"[^0-9a-z]+", t.lower()) if w and w not in _STOP_WORDS}


def _kind(words: set[str]) -> str | None:
    ref, meas = bool(words & _REFERENCE_WORDS), bool(words & _MEASURED_WORDS)
    return "reference" if ref and not meas else "measured" if meas and not ref else None


def suggest_by_meaning(rv: RoleVariable, candidates: Mapping[str, Any]) -> list[str]:
    """FMU variables (name -> model variable, of the role variable's causality) that mean what
    ``rv`` means: never one whose declared unit differs, or that is a reference where a
    measurement is meant (or the reverse); among the rest, the names :func:`suggest_names` finds,
    else those whose description says what the role's does (every word of the role's description
    but the kind, e.g. 'measured yaw angle' -> 'measured yaw psi' for ``meas.att[3]``)."""
    role_kind = _kind(_words(rv.description, rv.name.replace("_", " ")))

    def fits(name: str) -> bool:
        v = candidates[name]
        unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None)
        if unit and rv.unit and unit != rv.unit:
            return False
        kind = _kind(_words(getattr(v, "description", None), name))
        return role_kind is None or kind is None or kind == role_kind

    ok = [n for n in candidates if fits(n)]
    by_name = suggest_names(rv.name, ok)
    if by_name:
        return by_name
    key = _words(rv.description) - _REFERENCE_WORDS - _MEASURED_WORDS
    if not key:
        return []
    best = [n for n in ok if key <= _words(getattr(candidates[n], "description", None), n)
            and _kind(_words(getattr(candidates[n], "description", None), n)) == role_kind]
    return sorted(best) if len(best) <= 3 else []


def _missing(add, rv, what: str, fmu_vars: dict, targets: dict) -> None:
    """A role variable the FMU lacks (unmapped): suggest FMU variables that mean the same (:func:`suggest_by_meaning`)."""
    free = {n: v for n, v in fmu_vars.items() if v.causality == rv.causality and n not in targets}
    sugg = suggest_by_meaning(rv, free)
    hint = (f"; did you mean {' or '.join(f'--map {rv.name}={s}' for s in sugg)}?" if sugg
            else f"; map it with --map {rv.name}=<FMU {rv.causality} name>")
    add("error", "missing", f"{what}: the FMU has no variable {rv.name!r}{hint}",
        variable=rv.name, suggestion=sugg[0] if len(sugg) == 1 else None)


def _check_unit(add, where: str, rv, fname: str, var, units: dict, md) -> None:
    """The FMU's unit (or the one given for it) against the role's, by the one unit policy."""
    declared = unit_of(var)
    given = units.get(fname, units.get(rv.name))
    if declared is None and given is None:
        add("warning", "no-unit",
            f"{where}: FMU declares no unit; if it is {rv.unit}, declare it in the scenario: "
            f"units = {{ {_toml_key(fname)} = \"{rv.unit}\" }} (or --unit {fname}={rv.unit})",
            variable=rv.name, fmu_variable=fname)
        return
    if declared is not None and given is not None and compare_units(declared, given, md):
        add("error", "unit", f"{where}: the unit given for it, {given!r}, contradicts the FMU's {declared!r}",
            variable=rv.name, fmu_variable=fname)
        return
    reason = compare_units(declared, rv.unit, md) if declared is not None else compare_units(given, rv.unit)
    if reason:
        source = "FMU declares" if declared is not None else "given"
        add("error", "unit", f"{where}: {source} {reason}", variable=rv.name, fmu_variable=fname)


def _check_extras(add, role, fmu_vars: dict, claimed: set[str]) -> None:
    """FMU interface variables the role does not know (warnings)."""
    for name, var in fmu_vars.items():
        if name in claimed or var.causality not in ("input", "output"):
            continue
        if var.causality == "input":
            msg = (f"FMU input {name!r} is not part of role {role.name!r}: it keeps its start value "
                   f"unless the scenario connects or sets it")
        else:
            msg = f"FMU output {name!r} is not part of role {role.name!r} (it can still be recorded)"
        add("warning", "extra", msg, fmu_variable=name)


def _toml_key(name: str) -> str:
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else f'"{name}"'


def _check_capabilities(md, macro_step: float) -> list[Problem]:
    problems: list[Problem] = []
    cs = md.coSimulation
    if cs is None:
        return [Problem("error", "the FMU has no Co-Simulation interface (Model Exchange only); "
                        "uavcosim runs FMI 2.0 and 3.0 Co-Simulation FMUs", "interface")]
    if not str(md.fmiVersion).startswith(("2.", "3.")):
        problems.append(Problem("error", f"fmiVersion {md.fmiVersion!r}: uavcosim runs FMI 2.0 and 3.0 FMUs", "interface"))
    problems += [Problem("warning", f"the FMU {f}", "capability") for f in capability_findings(md)]
    fixed = getattr(cs, "fixedInternalStepSize", None)
    if fixed and not cs.canHandleVariableCommunicationStepSize and not is_multiple(macro_step, float(fixed)):
        problems.append(Problem("error", f"fixedInternalStepSize {float(fixed):g} s and canHandleVariableCommunicationStepSize=false: "
                                f"the macro step {macro_step:g} s is not a multiple of it", "step"))

    step = getattr(md.defaultExperiment, "stepSize", None) if md.defaultExperiment is not None else None
    step = float(step) if step is not None else None
    if not cs.canHandleVariableCommunicationStepSize:
        if step is None:
            problems.append(Problem("warning", "canHandleVariableCommunicationStepSize=false but no "
                                    "DefaultExperiment stepSize: the fixed step it needs is unknown", "step"))
        else:
            n = step / macro_step
            k = round(n)
            if k >= 1 and abs(n - k) <= 1e-9 * max(1.0, n):
                if k > 1:
                    problems.append(Problem(
                        "warning", f"fixed step {step:g} s = {k} x macro step {macro_step:g} s: runs multi-rate "
                        f"(called every {k}th macro step); give the component step = {step:g} "
                        f"(or use_default_step = true) in the scenario", "step"))
            else:
                problems.append(Problem(
                    "error", f"fixed step {step:g} s (canHandleVariableCommunicationStepSize=false) is "
                    f"neither the macro step {macro_step:g} s nor an integer multiple of it", "step"))
    if cs.canBeInstantiatedOnlyOncePerProcess:
        problems.append(Problem("warning", "canBeInstantiatedOnlyOncePerProcess=true: two instances of this "
                                "FMU cannot run in one process; to use it twice in one scenario, give all but one "
                                "of them isolation = \"process\" (each isolated instance has a process of its own)",
                                "once-per-process"))
    if cs.needsExecutionTool:
        problems.append(Problem("warning", "needsExecutionTool=true: the FMU needs its authoring tool "
                                "installed (and possibly licensed) on this machine; uavcosim cannot check that",
                                "execution-tool"))
    return problems


# ---------------------------------------------------------------------------------------------
# the FMU file


def _listing(path: Path) -> list[str]:
    if path.is_dir():
        return [p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file()]
    with zipfile.ZipFile(path) as zf:
        return zf.namelist()


def check_fmu_files(path: str | os.PathLike, model_description) -> list[Problem]:
    """A binary for this platform (or C sources to build one) is in the FMU."""
    import fmpy

    path = Path(path)
    cs = model_description.coSimulation
    if cs is None:
        return []
    names = _listing(path)
    platform = fmpy.platform_tuple if str(model_description.fmiVersion).startswith("3.") else fmpy.platform  # x86_64-linux | linux64
    want = f"binaries/{platform}/{cs.modelIdentifier}{fmpy.sharedLibraryExtension}"
    if want in names:
        return []
    sources = [f for bc in getattr(model_description, "buildConfigurations", []) or []
               for sfs in bc.sourceFileSets for f in sfs.sourceFiles]
    if sources and all(f"sources/{f}" in names for f in sources):
        return [Problem("warning", f"no {platform} binary ({want}); the FMU ships C sources, "
                        f"compile them first (e.g. fmpy.util.compile_platform_binary)", "binary")]
    plats = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
    return [Problem("error", f"no binary for this platform: {want} is missing "
                    f"(binaries for: {', '.join(plats) or 'none'}; no C sources)", "binary")]


def check_fmu(
    path: str | os.PathLike,
    role: str | Role,
    mapping: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    macro_step: float = 0.005,
) -> list[Problem]:
    """:func:`check_fmu_against_role` plus :func:`check_fmu_files` for the FMU at ``path``, plus
    its departures from the FMI standard as warnings (kind ``standard``)."""
    md = read_model_description(path)
    standard = [Problem("warning", f"not FMI {md.fmiVersion} conforming: {f}", "standard") for f in standard_findings(path)]
    return check_fmu_against_role(md, role, mapping, units, macro_step) + check_fmu_files(path, md) + standard
