"""The system of a scenario: FMUs read through fmpy, variable maps and interface checks.

Two halves:

* :func:`check_system` reads every component's ``modelDescription.xml`` (no instantiation) and
  checks the scenario against the interfaces: variable names (with close-match suggestions),
  causality, types, units, steps, fault targets, recorded/metric variables. It returns a
  :class:`System` (resolved value references, feedthrough flags, rates) and a list of problems.
* model descriptions are read by :mod:`uavcosim.fmi` (one reader, one policy); units are
  compared by :mod:`uavcosim.fmi.units` (one policy for connections and roles).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError
from .fmi.binary import binary_problem, initialisation_problem
from .fmi.model_description import capability_findings, is_fmi3, output_feedthrough, read_model_description, unit_of
from .fmi.units import compare_units
from .fmi.variable_types import FLOAT_TYPES, INTEGER_RANGES, NUMERIC_TYPES, connection_finding, declared_range
from .fmi.variable_types import kind as type_kind
from .model import ComponentSpec, Scenario, VarRef, is_multiple
from .problems import Problem, errors_of, file_of, raise_if_errors, suggest

TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")  # FMI 2.0; FMI 3.0 types: fmi/variable_types.py
SETTABLE_CAUSALITIES = ("parameter", "input")


@dataclass
class Var:
    """One FMU variable as the scenario sees it."""

    name: str  # FMU name
    role: str  # the name used in the scenario (role name if mapped, else the FMU name)
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None
    unit: str | None  # declared by the FMU or by the scenario's `units`
    start: str | None
    description: str | None = None
    # declared bounds, as written (exact for 64-bit integers): integer connections are range-checked
    # against them, parameter and start values too (_outside_bounds)
    min: str | None = None
    max: str | None = None


@dataclass
class ComponentModel:
    """A component's interface, from its model description, with the scenario's role names."""

    spec: ComponentSpec
    path: Path
    md: Any  # fmpy ModelDescription
    vars: dict[str, Var]  # FMU name -> Var
    roles: dict[str, str]  # role -> FMU name
    feedthrough: bool
    feedthrough_source: str
    step: float  # the component's communication step
    ratio: int  # step / macro step
    arrays: dict[str, str] = field(default_factory=dict)  # FMI 3.0 array variables: name -> 'Float64[3]'
    # FMI 3.0 array elements 'a[i]' (1-D arrays of fixed size): their stand-in value reference ->
    # (the array's value reference, 0-based index, element count); see fmi/instance3.py
    elements: dict[int, tuple[int, int, int]] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.spec.name

    def lookup(self, name: str) -> Var | None:
        fmu_name = self.roles.get(name, name)
        return self.vars.get(fmu_name)

    def names(self) -> list[str]:
        """Every name the scenario may use for this component's variables."""
        return list(self.roles) + [n for n in self.vars if n not in self.roles.values()]

    def by_causality(self, causality: str) -> list[Var]:
        return [v for v in self.vars.values() if v.causality == causality]


@dataclass
class System:
    scenario: Scenario
    components: dict[str, ComponentModel]
    problems: list[Problem] = field(default_factory=list)

    def var(self, ref: str | VarRef) -> tuple[ComponentModel, Var]:
        r = VarRef.parse(ref) if isinstance(ref, str) else ref
        comp = self.components[r.component]
        v = comp.lookup(r.variable)
        if v is None:
            raise InputError(f"{self.scenario.path}: unknown variable '{r}'")
        return comp, v

    def column(self, ref: str | VarRef) -> str:
        """The canonical ``component.role`` name for a variable (the results.csv column)."""
        comp, v = self.var(ref)
        return f"{comp.name}.{v.role}"


def component_model(spec: ComponentSpec, path: Path, md, macro_step: float, where, problems: list[Problem]) -> ComponentModel:
    vars_: dict[str, Var] = {}
    rev: dict[str, str] = {}
    for role, fmu_name in spec.variables.items():
        rev[fmu_name] = role
    arrays: dict[str, str] = {}
    elements: dict[int, tuple[int, int, int]] = {}
    for v in md.modelVariables:
        if getattr(v, "dimensions", None):  # FMI 3.0 arrays: elements addressable as 'a[i]', or refused (array_problem)
            arrays[v.name] = f"{v.type}[{', '.join(str(d.start or '?') for d in v.dimensions)}]"
            continue
        vars_[v.name] = Var(
            name=v.name, role=rev.get(v.name, v.name), vr=v.valueReference, type=v.type, causality=v.causality,
            variability=v.variability, initial=v.initial, unit=unit_of(v), start=v.start, description=v.description,
            min=getattr(v, "min", None), max=getattr(v, "max", None),
        )
    _add_array_elements(md, vars_, rev, elements)
    roles = dict(spec.variables)
    for role, fmu_name in spec.variables.items():
        if fmu_name not in vars_:
            why = array_problem(fmu_name, arrays) or f"has no variable '{fmu_name}'{suggest(fmu_name, vars_)}"
            problems.append(Problem("error", f"{where('variables', role)}: FMU {path.name} {why}"))
            del roles[role]
        elif role in vars_ and role != fmu_name:
            problems.append(Problem("error", f"{where('variables', role)}: role name '{role}' is also the name of another FMU variable; choose a different role name"))
    cm = ComponentModel(spec=spec, path=path, md=md, vars=vars_, roles=roles, feedthrough=True, feedthrough_source="", step=macro_step, ratio=1,
                        arrays=arrays, elements=elements)
    # units from the scenario
    for name, unit in spec.units.items():
        v = cm.lookup(name)
        if v is None:
            problems.append(Problem("error", f"{where('units', name)}: {path.name} has no variable '{name}'{suggest(name, cm.names())}"))
        elif v.unit and compare_units(v.unit, unit, md):
            problems.append(Problem("error", f"{where('units', name)}: the FMU declares unit '{v.unit}' for '{name}', the scenario says '{unit}'"))
        else:
            v.unit = unit
    # feedthrough
    if spec.feedthrough is not None:
        cm.feedthrough, cm.feedthrough_source = spec.feedthrough, "set in the scenario"
    else:
        cm.feedthrough, cm.feedthrough_source = output_feedthrough(md)
    # step
    cs = md.coSimulation
    declared = None
    if md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None:
        try:
            declared = float(md.defaultExperiment.stepSize)
        except ValueError:
            declared = None
    step = macro_step
    if spec.step is not None:
        step = spec.step
    elif spec.use_default_step:
        if declared is None:
            problems.append(Problem("error", f"{where('use_default_step')}: {path.name} has no DefaultExperiment stepSize"))
        else:
            step = declared
    n = round(step / macro_step)
    if n < 1 or abs(step - n * macro_step) > 1e-9 * max(step, macro_step):
        key = "step" if spec.step is not None else "use_default_step"
        problems.append(Problem("error", f"{where(key)}: component step {step:g} s is not an integer multiple of the macro step {macro_step:g} s; it cannot be scheduled on the macro grid"))
        n = 1
    cm.step, cm.ratio = n * macro_step, n
    if not cs.canHandleVariableCommunicationStepSize and declared is not None and abs(declared - cm.step) > 1e-12 * max(declared, cm.step):
        problems.append(Problem(
            "error",
            f"{where('fmu')}: {path.name} declares canHandleVariableCommunicationStepSize=\"false\" and step size {declared:g} s, "
            f"but it would be called with {cm.step:g} s; set the macro step or the component's 'step' to {declared:g} s",
        ))
    fixed = getattr(cs, "fixedInternalStepSize", None)  # FMI 3.0
    if fixed and not cs.canHandleVariableCommunicationStepSize and not is_multiple(cm.step, float(fixed)):
        problems.append(Problem("error", f"{where('fmu')}: {path.name} declares fixedInternalStepSize {float(fixed):g} s and "
                                f"canHandleVariableCommunicationStepSize=\"false\"; its step {cm.step:g} s is not a multiple of that"))
    for finding in capability_findings(md):
        problems.append(Problem("warning", f"{where('fmu')}: {path.name} {finding}"))
    return cm


def _add_array_elements(md, vars_: dict[str, Var], rev: dict[str, str], elements: dict) -> None:
    """Each element of a 1-D fixed-size FMI 3.0 array as a scalar Var ``a[1]`` .. ``a[n]`` (FMI's
    structured naming, 1-based) with a stand-in value reference from 2**32-1 downwards that no
    variable of the FMU uses; the FMI 3.0 instance maps it back to (array, index)."""
    used = {v.valueReference for v in md.modelVariables}
    free = 2**32 - 1
    for v in md.modelVariables:
        n = fixed_size(v)
        if n is None:
            continue
        starts = str(v.start).split() if v.start is not None else []
        for i in range(n):
            name = f"{v.name}[{i + 1}]"
            if name in vars_:  # a scalar of that name exists: it wins, the element is not addressable
                continue
            while free in used:
                free -= 1
            used.add(free)
            elements[free] = (v.valueReference, i, n)
            start = starts[i] if len(starts) == n else (starts[0] if len(starts) == 1 else None)
            vars_[name] = Var(name=name, role=rev.get(name, name), vr=free, type=v.type, causality=v.causality,
                              variability=v.variability, initial=v.initial, unit=unit_of(v), start=start,
                              description=v.description, min=getattr(v, "min", None), max=getattr(v, "max", None))


def fixed_size(v) -> int | None:
    """The element count of a 1-D FMI 3.0 array of fixed size, else None (scalars, n-D, sized by a parameter)."""
    dims = getattr(v, "dimensions", None) or []
    if len(dims) != 1 or dims[0].start is None or dims[0].valueReference is not None:
        return None
    try:
        return int(dims[0].start)
    except ValueError:
        return None


def array_problem(name: str, arrays: dict[str, str]) -> str | None:
    """The message for a reference to an FMI 3.0 array variable, or to an element that is not addressable, else None."""
    base = name.split("[", 1)[0]
    if base not in arrays:
        return None
    shape = arrays[base]
    if "," not in shape and "?" not in shape:
        n = shape.split("[")[1].rstrip("]")
        return (f"variable '{base}' is an array ({shape}); address its elements, '{base}[1]' .. '{base}[{n}]' "
                f"(1-based), not the array{'' if name == base else f' (no element {name!r})'}")
    return (f"variable '{base}' is an array ({shape}); uavcosim addresses the elements of one-dimensional arrays "
            "of fixed size only, so neither it nor its elements can be used")


def _bound(text) -> float | None:
    try:
        return None if text is None else float(text)
    except (TypeError, ValueError):  # not a number: nothing we can check against
        return None


def _outside_bounds(v: Var, value: Any) -> str | None:
    """Why a numeric value is outside the FMU's declared [min, max], or None."""
    if (v.type != "Enumeration" and type_kind(v.type) not in ("float", "integer")) or isinstance(value, bool):
        return None
    lo, hi = _bound(v.min), _bound(v.max)
    if lo is not None and value < lo:
        return f"below the minimum {lo!r} the FMU declares"
    if hi is not None and value > hi:
        return f"above the maximum {hi!r} the FMU declares"
    return None


def _value_ok(v: Var, value: Any) -> bool:
    if v.type in FLOAT_TYPES:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if v.type in INTEGER_RANGES:
        whole = isinstance(value, int) and not isinstance(value, bool) or (isinstance(value, float) and value.is_integer())
        lo, hi = INTEGER_RANGES[v.type]
        return whole and lo <= int(value) <= hi
    if v.type == "Binary":  # FMI 3.0 Binary: hexadecimal text, as in modelDescription.xml
        try:
            bytes.fromhex(value)
            return isinstance(value, str)
        except (TypeError, ValueError):
            return False
    if v.type == "Boolean":
        return isinstance(value, bool) or value in (0, 1)
    if v.type == "String":
        return isinstance(value, str)
    return False


def check_system(sc: Scenario, fmu_dir: Path | str | None = None, *,
                 initialisation_probe: bool = True) -> tuple[System | None, list[Problem]]:
    """Check the scenario against the FMUs' interfaces (nothing instantiated in this process) and,
    with ``initialisation_probe``, initialise each of our components once in a throw-away process
    (:func:`_check_initialisation`). Returns (system or None, problems)."""
    problems: list[Problem] = []
    comps = _read_components(sc, fmu_dir, problems)
    system = System(sc, comps, problems)
    check = _Checker(sc, comps, problems)
    check.start_values()
    check.connections()
    check.faults()
    check.times()
    check.references()
    check.telemetry()
    if initialisation_probe and not errors_of(problems):
        _check_initialisation(sc, comps, problems)
    if errors_of(problems):
        return None, problems
    return system, problems


OUR_BUILD_TOOL = "via uavcosim_fmus.build"  # in the generationTool of the FMUs `uavcosim build` writes


def _check_initialisation(sc: Scenario, comps: dict[str, ComponentModel], problems: list[Problem]) -> None:
    """Initialise each of our FMI 2.0 components once in a throw-away process with the scenario's
    start values (fmi/binary.py): what the component itself refuses at initialisation (a pitch at
    the Euler singularity, a parameter out of its range) is an error before anything runs.

    Only ours: their initialisation checks parameters and start values only (docs/interfaces.md),
    whereas a third party's may depend on its connected inputs, which only the run sets. The
    components are probed side by side (each probe is a process of its own)."""
    from concurrent.futures import ThreadPoolExecutor

    def probe(name: str) -> tuple[str, str | None]:
        cm, spec = comps[name], sc.components[name]
        start = []
        for var, value in spec.start_values().items():
            v = cm.lookup(var)
            start.append((v.type, v.vr, value))
        return name, initialisation_problem(cm.path, cm.md.coSimulation.modelIdentifier, cm.md.guid, tuple(start),
                                            sc.start_time)

    ours = [n for n, cm in comps.items() if not is_fmi3(cm.md) and OUR_BUILD_TOOL in (cm.md.generationTool or "")]
    with ThreadPoolExecutor(max(1, len(ours))) as pool:
        for name, why in pool.map(probe, ours):
            if why is not None:
                problems.append(Problem("error", f"{sc.where('components', name)}: {comps[name].path.name} refuses the "
                                        f"scenario's start values at initialisation: {why}"))


def _read_components(sc: Scenario, fmu_dir, problems: list[Problem]) -> dict[str, ComponentModel]:
    comps: dict[str, ComponentModel] = {}
    for name, spec in sc.components.items():
        path = spec.resolve_fmu(fmu_dir)
        where = lambda *k, _n=name: sc.where("components", _n, *k)  # noqa: E731
        try:
            md = read_model_description(path)
        except InputError as exc:
            msg = str(exc)
            if spec.builtin is not None and not path.is_file():
                msg = f"{where('fmu')}: built component '{spec.builtin}' not found at {path} (run `uavcosim build` first, or pass --fmu-dir / set UAVCOSIM_FMU_DIR)"
            else:
                msg = f"{where('fmu')}: {msg}"
            problems.append(Problem("error", msg))
            continue
        why = binary_problem(path, md.coSimulation.modelIdentifier, is_fmi3(md), md.guid)
        if why is not None:
            problems.append(Problem("error", f"{where('fmu')}: {path}: {why}"))
            continue
        cm = comps[name] = component_model(spec, path, md, sc.step, where, problems)
        if cm.ratio > 1 and sc.n_steps % cm.ratio:
            key = "step" if spec.step is not None else "use_default_step"
            problems.append(Problem("error", f"{where(key)}: the run ({sc.stop_time - sc.start_time:g} s) is not a whole number of "
                                    f"this component's {cm.step:g} s steps; its last step would end after stop_time"))
    by_path: dict[Path, list[str]] = {}
    for name, cm in comps.items():
        by_path.setdefault(cm.path.resolve(), []).append(name)
    for path, names in by_path.items():
        here = [n for n in names if sc.isolation_of(n) == "none"]  # an isolated instance has a process of its own
        if len(here) > 1 and comps[names[0]].md.coSimulation.canBeInstantiatedOnlyOncePerProcess:
            problems.append(Problem("error", f"{sc.where('components', here[1], 'fmu')}: {path.name} declares canBeInstantiatedOnlyOncePerProcess=\"true\"; "
                                    f"it cannot be used for both {', '.join(repr(n) for n in here)} in one process "
                                    f"(give all but one of them isolation = \"process\")"))
    return comps


class _Checker:
    """The checks of a scenario against its components' interfaces, one method per concern."""

    def __init__(self, sc: Scenario, comps: dict[str, ComponentModel], problems: list[Problem]):
        self.sc, self.comps, self.problems = sc, comps, problems

    def error(self, key: tuple, msg: str, severity: str = "error") -> None:
        self.problems.append(Problem(severity, f"{self.sc.where(*key)}: {msg}"))

    def resolve(self, ref: VarRef, key: tuple, what: str = "variable") -> Var | None:
        cm = self.comps.get(ref.component)
        if cm is None:
            return None  # the FMU could not be read: reported already
        v = cm.lookup(ref.variable)
        if v is None:
            why = array_problem(cm.roles.get(ref.variable, ref.variable), cm.arrays)
            self.error(key, f"{cm.path.name} ('{cm.name}') {why or f'has no {what} {ref.variable!r}'}"
                       f"{'' if why else suggest(ref.variable, cm.names())}")
        return v

    def start_values(self) -> None:
        """Parameters and start values: settable, of the right type."""
        sc, comps, problems, resolve = self.sc, self.comps, self.problems, self.resolve
        for name, spec in sc.components.items():
            cm = comps.get(name)
            if cm is None:
                continue
            for tab in ("parameters", "start"):
                for var, value in getattr(spec, tab).items():
                    key = ("components", name, tab, var)
                    v = resolve(VarRef(name, var), key)
                    if v is None:
                        continue
                    if v.causality not in SETTABLE_CAUSALITIES and v.initial not in ("exact", "approx"):
                        problems.append(Problem("error", f"{sc.where(*key)}: '{var}' has causality '{v.causality}'"
                                                f"{'' if v.initial is None else ', initial ' + repr(v.initial)}; only parameters, inputs and variables with initial 'exact' or 'approx' can be set before initialisation"))
                    elif v.variability == "constant":
                        problems.append(Problem("error", f"{sc.where(*key)}: '{var}' is a constant; it cannot be set"))
                    elif not _value_ok(v, value):
                        hint = f" in [{INTEGER_RANGES[v.type][0]}, {INTEGER_RANGES[v.type][1]}]" if v.type in INTEGER_RANGES else (
                            " (hexadecimal text, e.g. \"0a0b\")" if v.type == "Binary" else "")
                        problems.append(Problem("error", f"{sc.where(*key)}: '{var}' is of type {v.type}{hint}, got {value!r}"))
                    elif (why := _outside_bounds(v, value)) is not None:
                        problems.append(Problem("error", f"{sc.where(*key)}: '{var}' = {value!r} is {why} ({cm.path.name})"))

    def connections(self) -> None:
        """Output to input, same type, compatible units, one source per input."""
        sc, comps, problems, resolve = self.sc, self.comps, self.problems, self.resolve
        driven: set[tuple[str, str]] = set()
        for c in sc.connections:
            key = ("connections", c.index)
            vs = resolve(c.src, key, "output")
            vd = resolve(c.dst, key, "input")
            if vs is not None and vs.causality != "output":
                problems.append(Problem("error", f"{sc.where(*key)}: '{c.src}' is not an output (causality '{vs.causality}'); a connection must go from an output to an input"))
            if vd is not None and vd.causality != "input":
                problems.append(Problem("error", f"{sc.where(*key)}: '{c.dst}' is not an input (causality '{vd.causality}'); a connection must go from an output to an input"))
            if vs is not None and vd is not None:
                if vs.type != vd.type:
                    self._type_finding(key, c, vs, vd)
                if vs.unit and vd.unit and compare_units(vs.unit, vd.unit):
                    problems.append(Problem("error", f"{sc.where(*key)}: unit mismatch: '{c.src}' is in '{vs.unit}', '{c.dst}' is in '{vd.unit}' ({compare_units(vs.unit, vd.unit)})"))
                if vs.type == vd.type == "String":
                    problems.append(Problem("error", f"{sc.where(*key)}: '{c.src}' -> '{c.dst}' is a String connection; the master connects Real, Integer, Enumeration and Boolean variables only"))
                if (c.dst.component, vd.name) in driven:
                    problems.append(Problem("error", f"{sc.where(*key)}: input '{c.dst}' (FMU variable '{vd.name}') is already driven by another connection; an input can have only one source"))
                driven.add((c.dst.component, vd.name))
        for name, cm in comps.items():
            given = {}  # the scenario's start values and parameters, by FMU variable name
            for var, value in sc.components[name].start_values().items():
                found = cm.lookup(var)
                if found is not None:
                    given[found.name] = value
            for v in cm.by_causality("input"):
                if (name, v.name) not in driven:
                    if v.name in given:
                        keeps = f"the start value the scenario sets ({given[v.name]!r})"
                    else:
                        keeps = f"the FMU's start value ({v.start if v.start is not None else 'none declared: the FMU default'})"
                    problems.append(Problem("warning", f"{sc.where('components', name)}: input '{v.role}' is not connected; it keeps {keeps}"))

    def _type_finding(self, key: tuple, c, vs: Var, vd: Var) -> None:
        """Different types at the two ends (FMI 2.0 and FMI 3.0, or two FMI 3.0 types): allowed
        by kind and value range (fmi/variable_types.py); a Float32 rounding is stated."""
        ranges = [declared_range(v.type, v.min, v.max) if v.type in INTEGER_RANGES else None for v in (vs, vd)]
        found = connection_finding(vs.type, vd.type, ranges[0], INTEGER_RANGES.get(vd.type))
        if found is None:
            return
        severity, text = found
        prefix = "type mismatch: " if severity == "error" else ""
        self.problems.append(Problem(severity, f"{self.sc.where(*key)}: {prefix}'{c.src}' is {vs.type}, '{c.dst}' is {vd.type}: {text}"))

    def faults(self) -> None:
        """Each fault on the input end of a connection, on a Real signal."""
        sc, comps, problems, resolve = self.sc, self.comps, self.problems, self.resolve
        for f in sc.faults:
            key = ("faults", f.index, "target")
            vd = resolve(f.dst, key, "input")
            if vd is None:
                continue
            conn = next((c for c in sc.connections if c.dst.component == f.dst.component and comps[f.dst.component].lookup(c.dst.variable) is vd), None)
            if conn is None:
                problems.append(Problem("error", f"{sc.where(*key)}: '{f.dst}' is not the input end of any connection; a fault sits on a connection"))
                continue
            if f.src is not None:
                vs = resolve(f.src, key, "output")
                cs = comps.get(conn.src.component)
                if vs is not None and (conn.src.component != f.src.component or cs is None or cs.lookup(conn.src.variable) is not vs):
                    problems.append(Problem("error", f"{sc.where(*key)}: there is no connection '{f.target}'; '{f.dst}' is driven by '{conn.src}'"))
            if type_kind(vd.type) != "float":
                problems.append(Problem("error", f"{sc.where(*key)}: faults act on Real signals; '{f.dst}' is {vd.type}"))
            cons = comps[f.dst.component]
            if f.type == "delay" and cons.ratio > 1:
                for steps in [f.params.get("steps")] + [e.params.get("steps") for e in f.events]:
                    if steps is not None and int(steps) % cons.ratio:
                        problems.append(Problem("error", f"{sc.where('faults', f.index, 'steps')}: the consumer '{cons.name}' samples every {cons.ratio} macro steps; a delay of {int(steps)} steps is not a multiple of that"))
                for delay in [f.params.get("delay")] + [e.params.get("delay") for e in f.events]:
                    if delay and not is_multiple(delay, cons.step):  # Delay never rounds: refuse here
                        problems.append(Problem("error", f"{sc.where('faults', f.index, 'delay')}: the consumer '{cons.name}' samples every {cons.step:g} s; a delay of {delay:g} s is not a multiple of that"))

    def times(self) -> None:
        """Times against the run [t0, tf]. A time that makes a fault never act (a start or an
        event after the stop time, an end before the start) or a metric or plot window without a
        sample of the run is an error when the same file sets that bound of the run: the file
        contradicts itself (a "fault" run that is a nominal one, a null metric). When the bound
        comes from elsewhere (a scenario that extends it, ``--stop-time``/``--set``, a campaign)
        the run is a shortened one on purpose: a warning, which the run also records in
        metrics.json (``warnings``). So is every time the run only clips (a fault from before the
        start or until after the stop, an event after the last macro step's start, a window
        reaching beyond the run)."""
        sc, problems = self.sc, self.problems
        t0, tf = sc.start_time, sc.stop_time
        run = f"the run [{t0:g}, {tf:g}] s"
        stop_file, start_file = (file_of(sc.provenance, ("simulation", k), sc.path) for k in ("stop_time", "start_time"))

        def never(key: tuple, bound_file: Path, what: str) -> None:
            own = file_of(sc.provenance, key, sc.path) == bound_file
            where = sc.where(*key)
            if own:
                problems.append(Problem("error", f"{where}: {what} in {run}"))
            else:
                problems.append(Problem("warning", f"{where}: {what} in {run} ({bound_file.name if bound_file.suffix else bound_file} "
                                                   "sets that bound: a shortened run)"))

        # a fault acts at the first communication point t_k >= t at which its consumer takes its
        # inputs: none after the last macro step's t_{N-1} (t_N = stop_time starts no step)
        tol = 1e-9 * sc.step
        last = t0 + (sc.n_steps - 1) * sc.step
        for f in sc.faults:
            for key, t in [(("start",), f.start)] + [(("events", j, "t"), e.time) for j, e in enumerate(f.events)]:
                key = ("faults", f.index) + key
                if t is None:
                    continue
                if t > tf + tol:
                    never(key, stop_file, f"t = {t:g} s is after the stop time: the fault would never act")
                elif t > last + tol:
                    problems.append(Problem("warning", f"{sc.where(*key)}: t = {t:g} s takes effect at no step: the last "
                                                       f"macro step of {run} starts at t = {last:.6g} s"))
                elif t < t0 - tol:
                    problems.append(Problem("warning", f"{sc.where(*key)}: t = {t:g} s is before {run}: it takes effect at its start"))
            if f.end is not None and f.end < t0 - tol:
                never(("faults", f.index, "end"), start_file, f"t = {f.end:g} s is before the start time: the fault would never act")
            elif f.end is not None and f.end > tf + tol:
                problems.append(Problem("warning", f"{sc.where('faults', f.index, 'end')}: t = {f.end:g} s is after {run}: "
                                                   "the fault acts until its end"))
        windows = [(("metrics", kind, j), w) for kind, group in (("fitness", sc.metrics.fitness), ("tracking", sc.metrics.tracking))
                   for j, g in enumerate(group) for w in ([g.window] if kind == "fitness" else (g.windows or []))]
        windows += [(("plots", j, "window"), p.window) for j, p in enumerate(sc.plots)]
        for key, w in windows:
            if w is None:
                continue
            if w[0] > tf + 1e-12:
                never(key, stop_file, f"window [{w[0]:g}, {w[1]:g}] s has no sample (after the stop time)")
            elif w[1] < t0 - 1e-12:
                never(key, start_file, f"window [{w[0]:g}, {w[1]:g}] s has no sample (before the start time)")
            elif w[0] < t0 - 1e-12 or w[1] > tf + 1e-12:
                problems.append(Problem("warning", f"{sc.where(*key)}: window [{w[0]:g}, {w[1]:g}] s is not inside {run}: "
                                                   f"only its part [{max(w[0], t0):g}, {min(w[1], tf):g}] s has samples"))
        for j, g in enumerate(sc.metrics.step_response):
            for label, t in g.start.items():
                key = ("metrics", "step_response", j, "start", label)
                if t > tf + 1e-12:
                    never(key, stop_file, f"t = {t:g} s is after the stop time: the step response has no sample")
                elif t < t0 - 1e-12:
                    problems.append(Problem("warning", f"{sc.where(*key)}: t = {t:g} s is before {run}: its times are measured from it"))

    def references(self) -> None:
        """Recorded, metric and plotted variables exist."""
        sc, resolve = self.sc, self.resolve
        rec = sc.record
        for tab, items in (("variables", rec.variables or []), ("add", rec.add)):
            for j, x in enumerate(items):
                resolve(VarRef.parse(x), ("record", tab, j))
        for j, x in enumerate(sc.metrics.final):
            resolve(VarRef.parse(x), ("metrics", "final", j))
        for kind, group in (("fitness", sc.metrics.fitness), ("tracking", sc.metrics.tracking),
                            ("step_response", sc.metrics.step_response)):
            for j, g in enumerate(group):
                for label, (a, b) in g.pairs.items():
                    for x in (a, b):
                        resolve(VarRef.parse(x), ("metrics", kind, j, "pairs", label))
        for j, p in enumerate(sc.plots):
            for n, panel in enumerate(p.panels):
                for m, x in enumerate(panel):
                    resolve(VarRef.parse(x), ("plots", j, "panels", n, m))
            for x in p.true_values:
                resolve(VarRef.parse(x), ("plots", j, "true_values", x))


    def telemetry(self) -> None:
        """With telemetry on (a [mavlink] url or --mavlink): the pose and estimate signals are numeric
        outputs (they are sent from the signal vector, where outputs live); estimates left out are said."""
        spec = self.sc.mavlink
        if spec.url is None:
            return
        from .mavlink import estimates_of

        given = "estimates" if spec.estimates is not None else None
        refs = [(("mavlink", "pose", f), ref) for f, ref in spec.pose.items()]
        estimates, warnings = estimates_of(System(self.sc, self.comps), spec)
        refs += [(("mavlink", "estimates", n) if given else ("mavlink",), ref) for n, ref in estimates.items()]
        for key, ref in refs:
            r = VarRef.parse(ref)
            if r.component not in self.comps:
                if r.component in self.sc.components:
                    continue  # its FMU could not be read: reported already
                hint = ("; give [mavlink] pose = \"COMPONENT\" (the one whose outputs x .. r are the pose) or a table "
                        "field = \"comp.var\"") if key[1:2] == ("pose",) else ""
                self.error(key, f"no component '{r.component}' for '{ref}'{suggest(r.component, self.comps)}{hint}")
                continue
            v = self.resolve(r, key, "output")
            if v is not None and (v.causality != "output" or v.type not in NUMERIC_TYPES):
                self.error(key, f"'{ref}' is a {v.causality} {v.type}; telemetry sends numeric outputs")
        for w in warnings:
            self.problems.append(Problem("warning", f"{self.sc.path}: {w}"))


def load_system(sc: Scenario, fmu_dir: Path | str | None = None, *, initialisation_probe: bool = True) -> System:
    system, problems = check_system(sc, fmu_dir, initialisation_probe=initialisation_probe)
    raise_if_errors(problems, f"{sc.path}: the scenario does not fit its FMUs")
    assert system is not None
    return system
