"""The system of a scenario: FMUs read through fmpy, variable maps and interface checks.

Two halves:

* :func:`check_system` reads every component's ``modelDescription.xml`` (no instantiation) and
  checks the scenario against the interfaces: variable names (with close-match suggestions),
  causality, types, units, steps, fault targets, recorded/metric variables. It returns a
  :class:`System` (resolved value references, feedthrough flags, rates) and a list of problems.
* :class:`Instance` wraps one instantiated ``fmpy.fmi2.FMU2Slave`` with a logger that keeps the
  FMU's last messages, raw ctypes entry points for the hot loop, and status checks that raise
  :class:`~uavcosim.errors.RunError` naming the component, the time and the FMU's log.
"""
from __future__ import annotations

import collections
import ctypes
import math
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError, RunError
from .scenario import ComponentSpec, Problem, Scenario, VarRef, errors_of, raise_if_errors, suggest

TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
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


# --------------------------------------------------------------------------------------------
# reading model descriptions


def read_md(path: Path):
    """fmpy's model description of an FMU file, or InputError saying what is wrong with it."""
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: FMU file does not exist")
    if not zipfile.is_zipfile(path):
        raise InputError(f"{path}: not an FMU (an FMU is a ZIP archive with a modelDescription.xml)")
    try:
        with zipfile.ZipFile(path) as z:
            if "modelDescription.xml" not in z.namelist():
                raise InputError(f"{path}: not an FMU: the archive has no modelDescription.xml")
        md = read_model_description(str(path), validate=False)
    except InputError:
        raise
    except Exception as exc:  # fmpy raises plain Exceptions with a message
        raise InputError(f"{path}: cannot read modelDescription.xml: {exc}") from None
    if not str(md.fmiVersion).startswith("2."):
        raise InputError(f"{path}: FMI version {md.fmiVersion}; only FMI 2.0 Co-Simulation FMUs are supported")
    if md.coSimulation is None:
        raise InputError(f"{path}: the FMU does not support Co-Simulation (only Model Exchange); a Co-Simulation FMU is needed")
    return md


def _unit_of(v) -> str | None:
    if v.unit:
        return v.unit
    if v.declaredType is not None and getattr(v.declaredType, "unit", None):
        return v.declaredType.unit
    return None


def output_feedthrough(md) -> tuple[bool, str]:
    """(feedthrough, why) from ModelStructure/Outputs: False only if every output declares dependencies=""."""
    outs = list(md.outputs or [])
    if not outs:
        return True, "no ModelStructure/Outputs (FMI default: outputs depend on all inputs)"
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    for u in outs:
        if u.dependencies is None:
            return True, f"output '{u.variable.name}' declares no dependencies (FMI default: depends on all inputs)"
        deps = [d for d in u.dependencies if d.name in inputs]
        if deps:
            return True, f"output '{u.variable.name}' depends on input '{deps[0].name}'"
    return False, 'every output declares dependencies="" on inputs'


def component_model(spec: ComponentSpec, path: Path, md, macro_step: float, where, problems: list[Problem]) -> ComponentModel:
    vars_: dict[str, Var] = {}
    rev: dict[str, str] = {}
    for role, fmu_name in spec.variables.items():
        rev[fmu_name] = role
    for v in md.modelVariables:
        vars_[v.name] = Var(
            name=v.name, role=rev.get(v.name, v.name), vr=v.valueReference, type=v.type, causality=v.causality,
            variability=v.variability, initial=v.initial, unit=_unit_of(v), start=v.start, description=v.description,
        )
    roles = dict(spec.variables)
    for role, fmu_name in spec.variables.items():
        if fmu_name not in vars_:
            problems.append(Problem("error", f"{where('variables', role)}: FMU {path.name} has no variable '{fmu_name}'{suggest(fmu_name, vars_)}"))
            del roles[role]
        elif role in vars_ and role != fmu_name:
            problems.append(Problem("error", f"{where('variables', role)}: role name '{role}' is also the name of another FMU variable; choose a different role name"))
    cm = ComponentModel(spec=spec, path=path, md=md, vars=vars_, roles=roles, feedthrough=True, feedthrough_source="", step=macro_step, ratio=1)
    # units from the scenario
    for name, unit in spec.units.items():
        v = cm.lookup(name)
        if v is None:
            problems.append(Problem("error", f"{where('units', name)}: {path.name} has no variable '{name}'{suggest(name, cm.names())}"))
        elif v.unit and v.unit != unit:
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
    return cm


def _value_ok(v: Var, value: Any) -> bool:
    if v.type == "Real":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if v.type in ("Integer", "Enumeration"):
        return isinstance(value, int) and not isinstance(value, bool) or (isinstance(value, float) and value.is_integer())
    if v.type == "Boolean":
        return isinstance(value, bool) or value in (0, 1)
    if v.type == "String":
        return isinstance(value, str)
    return False


def check_system(sc: Scenario, fmu_dir: Path | str | None = None) -> tuple[System | None, list[Problem]]:
    """Check the scenario against the FMUs' interfaces (no instantiation). Returns (system or None, problems)."""
    problems: list[Problem] = []
    comps: dict[str, ComponentModel] = {}
    for name, spec in sc.components.items():
        path = spec.resolve_fmu(fmu_dir)
        where = lambda *k, _n=name: sc.where("components", _n, *k)  # noqa: E731
        try:
            md = read_md(path)
        except InputError as exc:
            msg = str(exc)
            if spec.builtin is not None and not path.is_file():
                msg = f"{where('fmu')}: built component '{spec.builtin}' not found at {path} (run `uavcosim build` first, or pass --fmu-dir / set UAVCOSIM_FMU_DIR)"
            else:
                msg = f"{where('fmu')}: {msg}"
            problems.append(Problem("error", msg))
            continue
        cm = comps[name] = component_model(spec, path, md, sc.step, where, problems)
        if cm.ratio > 1 and sc.n_steps % cm.ratio:
            key = "step" if spec.step is not None else "use_default_step"
            problems.append(Problem("error", f"{where(key)}: the run ({sc.stop_time - sc.start_time:g} s) is not a whole number of "
                                    f"this component's {cm.step:g} s steps; its last step would end after stop_time"))
    system = System(sc, comps, problems)
    by_path: dict[Path, list[str]] = {}
    for name, cm in comps.items():
        by_path.setdefault(cm.path.resolve(), []).append(name)
    for path, names in by_path.items():
        if len(names) > 1 and comps[names[0]].md.coSimulation.canBeInstantiatedOnlyOncePerProcess:
            problems.append(Problem("error", f"{sc.where('components', names[1], 'fmu')}: {path.name} declares canBeInstantiatedOnlyOncePerProcess=\"true\"; "
                                    f"it cannot be used for both {', '.join(repr(n) for n in names)}"))

    def resolve(ref: VarRef, key: tuple, what: str = "variable") -> Var | None:
        cm = comps.get(ref.component)
        if cm is None:
            return None  # the FMU could not be read: reported already
        v = cm.lookup(ref.variable)
        if v is None:
            problems.append(Problem("error", f"{sc.where(*key)}: {cm.path.name} ('{cm.name}') has no {what} '{ref.variable}'{suggest(ref.variable, cm.names())}"))
        return v

    # start values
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
                    problems.append(Problem("error", f"{sc.where(*key)}: '{var}' is of type {v.type}, got {value!r}"))

    # connections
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
                problems.append(Problem("error", f"{sc.where(*key)}: type mismatch: '{c.src}' is {vs.type}, '{c.dst}' is {vd.type}"))
            if vs.unit and vd.unit and vs.unit != vd.unit:
                problems.append(Problem("error", f"{sc.where(*key)}: unit mismatch: '{c.src}' is in '{vs.unit}', '{c.dst}' is in '{vd.unit}'"))
            if vs.type == vd.type == "String":
                problems.append(Problem("error", f"{sc.where(*key)}: '{c.src}' -> '{c.dst}' is a String connection; the master connects Real, Integer, Enumeration and Boolean variables only"))
            if (c.dst.component, vd.name) in driven:
                problems.append(Problem("error", f"{sc.where(*key)}: input '{c.dst}' (FMU variable '{vd.name}') is already driven by another connection; an input can have only one source"))
            driven.add((c.dst.component, vd.name))
    for name, cm in comps.items():
        for v in cm.by_causality("input"):
            if (name, v.name) not in driven:
                problems.append(Problem("warning", f"{sc.where('components', name)}: input '{v.role}' is not connected; it keeps its start value ({v.start if v.start is not None else 'FMU default'})"))

    # faults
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
        if vd.type != "Real":
            problems.append(Problem("error", f"{sc.where(*key)}: faults act on Real signals; '{f.dst}' is {vd.type}"))
        cons = comps[f.dst.component]
        if f.type == "delay" and cons.ratio > 1:
            for steps in [f.params.get("steps")] + [e.params.get("steps") for e in f.events]:
                if steps is not None and int(steps) % cons.ratio:
                    problems.append(Problem("error", f"{sc.where('faults', f.index, 'steps')}: the consumer '{cons.name}' samples every {cons.ratio} macro steps; a delay of {int(steps)} steps is not a multiple of that"))

    # times outside the run: legal, but probably not what was meant
    t0, tf = sc.start_time, sc.stop_time
    for f in sc.faults:
        times = [("start", f.start), ("end", f.end)] + [(f"events[{j}].t", e.time) for j, e in enumerate(f.events)]
        for key, t in times:
            if t is not None and not (t0 <= t <= tf):
                problems.append(Problem("warning", f"{sc.where('faults', f.index, *key.split('.'))}: t = {t:g} s is outside the run [{t0:g}, {tf:g}] s"))
    for kind, group in (("fitness", sc.metrics.fitness), ("tracking", sc.metrics.tracking)):
        for j, g in enumerate(group):
            wins = [g.window] if kind == "fitness" else (g.windows or [])
            for w in wins:
                if w is not None and (w[0] < t0 - 1e-12 or w[1] > tf + 1e-12):
                    problems.append(Problem("warning", f"{sc.where('metrics', kind, j)}: window [{w[0]:g}, {w[1]:g}] s is not inside the run [{t0:g}, {tf:g}] s"))

    # record, metrics, plots
    rec = sc.record
    for tab, items in (("variables", rec.variables or []), ("add", rec.add)):
        for j, x in enumerate(items):
            resolve(VarRef.parse(x), ("record", tab, j))
    for j, x in enumerate(sc.metrics.final):
        resolve(VarRef.parse(x), ("metrics", "final", j))
    for kind, group in (("fitness", sc.metrics.fitness), ("tracking", sc.metrics.tracking)):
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

    system.problems = problems
    if errors_of(problems):
        return None, problems
    return system, problems


def load_system(sc: Scenario, fmu_dir: Path | str | None = None) -> System:
    system, problems = check_system(sc, fmu_dir)
    raise_if_errors(problems, f"{sc.path}: the scenario does not fit its FMUs")
    assert system is not None
    return system


# --------------------------------------------------------------------------------------------
# instances

# FMUs are extracted once per process and the folders kept until the process exits: FMUs that run
# Python inside this interpreter (pythonfmu) leave modules in sys.modules that point into their
# folder, and a later instance (of the same or another FMU bundling the same package) may import
# more from there. Deleting the folder after a run would break the next run in the same process.
_EXTRACTED: dict[tuple, Path] = {}
_EXTRACT_ROOT: list[Path] = []


def extracted(path: Path) -> Path:
    """The folder where ``path`` is extracted (once per process, per file version)."""
    from fmpy import extract

    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    d = _EXTRACTED.get(key)
    if d is not None and d.is_dir():
        return d
    if not _EXTRACT_ROOT:
        import atexit
        import tempfile

        root = Path(tempfile.mkdtemp(prefix="uavcosim_fmus_"))
        _EXTRACT_ROOT.append(root)
        atexit.register(shutil.rmtree, root, True)
    d = _EXTRACT_ROOT[0] / f"{len(_EXTRACTED)}_{path.stem}"
    extract(str(path), unzipdir=str(d))
    _EXTRACTED[key] = d
    return d


def _bare(fn):
    """A ctypes function at the address of ``fn`` returning c_int, without argument conversion."""
    f = ctypes.CFUNCTYPE(ctypes.c_int)(ctypes.cast(fn, ctypes.c_void_p).value)
    f.argtypes = None
    return f


class Instance:
    """One instantiated FMU2Slave with a logger that keeps the FMU's last messages."""

    LOG_KEEP = 20

    # categories asked for with fmi2SetDebugLogging when the FMU declares them (problems, not chatter)
    PROBLEM_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")

    def __init__(self, cm: ComponentModel, logging_on: bool = True):
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy import calloc, free

        self.cm = cm
        self.name = cm.name
        self.log: collections.deque = collections.deque(maxlen=self.LOG_KEEP)
        self.warnings = 0  # warning messages logged
        self.warn_calls = 0  # FMI calls that returned fmi2Warning (counted by the master's loop)
        self.unzip_dir = None
        self.fmu = None
        try:
            self.unzip_dir = extracted(cm.path)
            self.fmu = FMU2Slave(
                guid=cm.md.guid,
                unzipDirectory=str(self.unzip_dir),
                modelIdentifier=cm.md.coSimulation.modelIdentifier,
                instanceName=cm.name,
            )
        except Exception as exc:
            self.cleanup()
            raise RunError(f"component '{cm.name}' ({cm.path}): cannot load the FMU's shared library: {exc}") from None

        def logger(env, instance_name, status, category, message):
            label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status] if 0 <= status <= 5 else str(status)
            text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
            self.log.append(f"[{label}] {text}")
            if status == 1:
                self.warnings += 1

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy

            del addLoggerProxy  # not used: fmpy's proxy keeps ONE global logger, so all FMUs' messages would reach the last instance
        except Exception:  # pragma: no cover - proxy only formats variadic messages
            pass
        self._callbacks = callbacks
        self._logger = logger
        self.t = math.nan
        self.phase = "instantiate"
        self.call("instantiate", lambda: self.fmu.instantiate(callbacks=callbacks, loggingOn=logging_on))
        declared = [c.name for c in (cm.md.logCategories or [])]
        wanted = [c for c in self.PROBLEM_CATEGORIES if c in declared]
        if logging_on and wanted:
            self.call("fmi2SetDebugLogging", lambda: self.fmu.setDebugLogging(True, wanted))
        # raw entry points (status returned, not raised) for the hot loop
        f = self.fmu._functions
        self.c = self.fmu.component
        self.raw_set_real = f["fmi2SetReal"]
        self.raw_get_real = f["fmi2GetReal"]
        self.raw_do_step = f["fmi2DoStep"]
        # the same entry points without argtypes, for the hot loop: callers pass ready ctypes
        # objects (c_void_p component, c_size_t counts, c_double times), which saves the per-call
        # argument conversion (about 0.5 us per call)
        self.bare_set_real = _bare(self.raw_set_real)
        self.bare_get_real = _bare(self.raw_get_real)
        self.bare_do_step = _bare(self.raw_do_step)
        self.c_obj = ctypes.c_void_p(self.c)

    def bare(self, name: str):
        """An FMI function of this FMU without argument conversion (see ``bare_set_real``)."""
        return _bare(self.fmu._functions[name])

    # -- error reporting

    def log_text(self) -> str:
        if not self.log:
            return "the FMU logged nothing"
        return "FMU log (last messages):\n    " + "\n    ".join(self.log)

    def fail(self, what: str, status: int | None = None, t: float | None = None) -> RunError:
        t = self.t if t is None else t
        label = {2: "discard", 3: "error", 4: "fatal"}.get(status, str(status)) if status is not None else ""
        when = f"at t = {t:.9g} s" if not math.isnan(t) else f"during {self.phase}"
        st = f" with status {status} ({label})" if status is not None else ""
        return RunError(f"component '{self.name}' ({self.cm.path.name}): {what} failed{st} {when}; {self.log_text()}")

    def call(self, what: str, fn):
        from fmpy.fmi1 import FMICallException

        try:
            return fn()
        except FMICallException as exc:
            raise self.fail(exc.function, exc.status) from None
        except RunError:
            raise
        except Exception as exc:
            raise self.fail(f"{what} ({exc})") from None

    def check(self, status: int, what: str, t: float) -> None:
        if status > 1:
            raise self.fail(what, status, t)

    # -- setting start values (typed)

    def set_value(self, v: Var, value: Any) -> None:
        fmu = self.fmu
        if v.type == "Real":
            self.call(f"fmi2SetReal({v.name})", lambda: fmu.setReal([v.vr], [float(value)]))
        elif v.type in ("Integer", "Enumeration"):
            self.call(f"fmi2SetInteger({v.name})", lambda: fmu.setInteger([v.vr], [int(value)]))
        elif v.type == "Boolean":
            self.call(f"fmi2SetBoolean({v.name})", lambda: fmu.setBoolean([v.vr], [bool(value)]))
        else:
            self.call(f"fmi2SetString({v.name})", lambda: fmu.setString([v.vr], [str(value)]))

    def get_value(self, v: Var) -> Any:
        fmu = self.fmu
        if v.type == "Real":
            return self.call(f"fmi2GetReal({v.name})", lambda: fmu.getReal([v.vr]))[0]
        if v.type in ("Integer", "Enumeration"):
            return self.call(f"fmi2GetInteger({v.name})", lambda: fmu.getInteger([v.vr]))[0]
        if v.type == "Boolean":
            return self.call(f"fmi2GetBoolean({v.name})", lambda: fmu.getBoolean([v.vr]))[0]
        return self.call(f"fmi2GetString({v.name})", lambda: fmu.getString([v.vr]))[0]

    def terminate_and_free(self, terminate: bool = True) -> None:
        if self.fmu is None:
            return
        try:
            if terminate:
                self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        self.fmu = None
        self.cleanup()

    def cleanup(self) -> None:
        self.unzip_dir = None  # the folder stays until the process exits (see `extracted`)
