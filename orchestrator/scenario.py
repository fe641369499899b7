"""Scenario files (TOML): the format as dataclasses, parsing and structural validation.

Nothing here touches an FMU: checks that need a model description (variable names, causality,
units, steps) live in :mod:`uavcosim.system`. The format is documented in
``docs/scenario-format.md``.

Every problem names the file, the key and what was expected. :func:`parse_scenario` returns the
problems as a list (so ``validate`` can print them all); :func:`load_scenario` raises
:class:`~uavcosim.errors.InputError` with all of them.
"""
from __future__ import annotations

import copy
import difflib
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError

DEFAULT_STEP = 0.005
DEFAULT_FMU_DIR = Path("build") / "fmus"
DEFAULT_DIVERGENCE_BOUND = 1e9
COUPLINGS = ("gauss-seidel", "jacobi")

# fault type -> {parameter: default}
FAULT_TYPES: dict[str, dict[str, Any]] = {
    "gain": {"k": 1.0},
    "bias": {"b": 0.0},
    "stuck": {"value": None},
    "drift": {"rate": 0.0},
    "noise": {"sigma": 0.0},
    "delay": {"steps": None, "delay": None},
    "dropout": {"probability": 1.0},
}
FAULT_COMMON_KEYS = ("name", "target", "type", "start", "end", "events", "seed")


# --------------------------------------------------------------------------------------------
# problems


@dataclass(frozen=True)
class Problem:
    """One finding of a validator: ``severity`` is ``"error"`` or ``"warning"``."""

    severity: str
    message: str

    def __str__(self) -> str:
        return f"{self.severity}: {self.message}"


def errors_of(problems: list[Problem]) -> list[Problem]:
    return [p for p in problems if p.severity == "error"]


def raise_if_errors(problems: list[Problem], what: str = "invalid scenario") -> None:
    errs = errors_of(problems)
    if errs:
        if len(errs) == 1:
            raise InputError(errs[0].message)
        raise InputError(f"{what} ({len(errs)} problems):\n" + "\n".join(f"  - {p.message}" for p in errs))


def suggest(name: str, candidates) -> str:
    """`` (did you mean 'x'?)`` or ``""``."""
    cands = list(candidates)
    close = difflib.get_close_matches(name, cands, n=3, cutoff=0.6)
    if not close:
        return ""
    if len(close) == 1:
        return f" (did you mean '{close[0]}'?)"
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"


# --------------------------------------------------------------------------------------------
# the format


@dataclass
class VarRef:
    """``component.variable`` as written in the scenario (variable may be a role name)."""

    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"

    @classmethod
    def parse(cls, text: str) -> "VarRef | None":
        text = text.strip()
        if "." not in text:
            return None
        comp, var = text.split(".", 1)
        comp, var = comp.strip(), var.strip()
        if not comp or not var or re.search(r"\s", comp):
            return None
        return cls(comp, var)


@dataclass
class ComponentSpec:
    name: str
    fmu: str  # as written
    fmu_path: Path | None  # resolved path, or None for a bare built-component name
    builtin: str | None  # bare name (resolved against fmu_dir), or None
    parameters: dict[str, Any] = field(default_factory=dict)
    start: dict[str, Any] = field(default_factory=dict)
    variables: dict[str, str] = field(default_factory=dict)  # role -> FMU name
    units: dict[str, str] = field(default_factory=dict)
    step: float | None = None
    use_default_step: bool = False
    feedthrough: bool | None = None
    source: Path | None = None  # file that defined `fmu`

    def start_values(self) -> dict[str, Any]:
        values = dict(self.parameters)
        values.update(self.start)
        return values

    def resolve_fmu(self, fmu_dir: Path | str | None = None) -> Path:
        if self.fmu_path is not None:
            return self.fmu_path
        return Path(resolve_fmu_dir(fmu_dir)) / f"{self.builtin}.fmu"


@dataclass
class Connection:
    src: VarRef
    dst: VarRef
    index: int
    text: str

    def __str__(self) -> str:
        return f"{self.src} -> {self.dst}"


@dataclass
class FaultEventSpec:
    time: float
    active: bool
    params: dict[str, Any]


@dataclass
class FaultSpec:
    name: str
    target: str  # as written
    dst: VarRef  # the consumer input
    src: VarRef | None  # producer output if the target was a connection string
    type: str
    params: dict[str, Any]
    start: float | None
    end: float | None
    events: list[FaultEventSpec]
    seed: int
    index: int


@dataclass
class RecordSpec:
    variables: list[str] | None = None  # None: all outputs
    add: list[str] = field(default_factory=list)
    interval: float | None = None  # None: every macro step


@dataclass
class FitnessSpec:
    name: str
    window: tuple[float, float] | None
    pairs: dict[str, tuple[str, str]]  # label -> (reference, actual)


@dataclass
class TrackingSpec:
    name: str
    pairs: dict[str, tuple[str, str]]
    windows: list[tuple[float, float]] | None


@dataclass
class MetricsSpec:
    fitness: list[FitnessSpec] = field(default_factory=list)
    tracking: list[TrackingSpec] = field(default_factory=list)
    final: list[str] = field(default_factory=list)

    def variables(self) -> list[str]:
        out: list[str] = []
        for f in self.fitness:
            for a, b in f.pairs.values():
                out += [a, b]
        for t in self.tracking:
            for a, b in t.pairs.values():
                out += [a, b]
        out += self.final
        return out


@dataclass
class PlotSpec:
    title: str
    file: str
    panels: list[list[str]]
    true_values: dict[str, float] = field(default_factory=dict)
    window: tuple[float, float] | None = None


@dataclass
class Scenario:
    path: Path
    name: str
    description: str
    start_time: float
    stop_time: float
    step: float
    coupling: str
    order: list[str] | None
    divergence_bound: float
    tolerance: float | None
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    faults: list[FaultSpec]
    record: RecordSpec
    metrics: MetricsSpec
    plots: list[PlotSpec]
    files: list[Path] = field(default_factory=list)  # this file and every base it extends
    provenance: dict[tuple, Path] = field(default_factory=dict, repr=False)

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step))

    def where(self, *key) -> str:
        """``file: key`` for messages about a key of the merged scenario."""
        return f"{_file_of(self.provenance, tuple(key), self.path)}: {_key_text(key)}"


def resolve_fmu_dir(fmu_dir: Path | str | None = None) -> Path:
    """``--fmu-dir`` if given, else env ``UAVCOSIM_FMU_DIR``, else ``build/fmus`` (relative to CWD)."""
    if fmu_dir:
        return Path(fmu_dir)
    env = os.environ.get("UAVCOSIM_FMU_DIR")
    if env:
        return Path(env)
    return DEFAULT_FMU_DIR


def is_bare_name(fmu: str) -> bool:
    return not (fmu.endswith(".fmu") or "/" in fmu or "\\" in fmu)


# --------------------------------------------------------------------------------------------
# loading with `extends`


def _key_text(key: tuple) -> str:
    out = ""
    for k in key:
        if isinstance(k, int):
            out += f"[{k}]"
        else:
            out += ("." if out else "") + str(k)
    return out or "(top level)"


def _file_of(prov: dict[tuple, Path], key: tuple, default: Path) -> Path:
    for n in range(len(key), -1, -1):
        p = prov.get(tuple(key[:n]))
        if p is not None:
            return p
    return default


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


def load_merged(path: Path, _chain: tuple = ()) -> tuple[dict, dict, list[Path]]:
    """Read ``path`` and, recursively, the files it ``extends``; return (merged dict, provenance, files)."""
    path = Path(path).resolve()
    if path in _chain:
        cycle = " -> ".join(str(p) for p in _chain + (path,))
        raise InputError(f"{_chain[-1]}: extends: circular extends ({cycle})")
    if not path.is_file():
        if _chain:
            raise InputError(f"{_chain[-1]}: extends: base scenario file '{path}' does not exist")
        raise InputError(f"{path}: scenario file does not exist")
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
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
        bdoc, bprov, bfiles = load_merged(bpath, _chain + (path,))
        merged = _deep_merge(merged, bdoc, prov, bfiles[0], bprov)
        files += bfiles
    merged = _deep_merge(merged, doc, prov, path)
    return merged, prov, [path] + files


# --------------------------------------------------------------------------------------------
# parsing


class _Ctx:
    def __init__(self, path: Path, prov: dict):
        self.path = path
        self.prov = prov
        self.problems: list[Problem] = []

    def where(self, key: tuple) -> str:
        return f"{_file_of(self.prov, key, self.path)}: {_key_text(key)}"

    def error(self, key: tuple, msg: str) -> None:
        self.problems.append(Problem("error", f"{self.where(key)}: {msg}"))

    def warn(self, key: tuple, msg: str) -> None:
        self.problems.append(Problem("warning", f"{self.where(key)}: {msg}"))

    def check_keys(self, table: dict, allowed, key: tuple) -> None:
        for k in table:
            if k not in allowed:
                hint = ""
                if key and k in TOP_KEYS + ("extends",):
                    hint = (f" ('{k}' is a top-level key: in TOML, keys after a [table] header belong to that table, "
                            f"so put '{k} = ...' before the first [table] header)")
                self.error(key + (k,), f"unknown key '{k}'{suggest(k, allowed)}; allowed: {', '.join(allowed)}{hint}")

    def number(self, table: dict, k: str, key: tuple, default=None, positive=False, required=False):
        if k not in table:
            if required:
                self.error(key + (k,), "missing; expected a number")
            return default
        v = table[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.error(key + (k,), f"expected a finite number, got {v!r}")
            return default
        if positive and v <= 0:
            self.error(key + (k,), f"expected a number > 0, got {v!r}")
            return default
        return float(v)

    def string(self, table: dict, k: str, key: tuple, default=None, required=False):
        if k not in table:
            if required:
                self.error(key + (k,), "missing; expected a string")
            return default
        v = table[k]
        if not isinstance(v, str):
            self.error(key + (k,), f"expected a string, got {v!r}")
            return default
        return v

    def boolean(self, table: dict, k: str, key: tuple, default=None):
        if k not in table:
            return default
        v = table[k]
        if not isinstance(v, bool):
            self.error(key + (k,), f"expected true or false, got {v!r}")
            return default
        return v

    def table(self, parent: dict, k: str, key: tuple) -> dict:
        v = parent.get(k, {})
        if not isinstance(v, dict):
            self.error(key + (k,), f"expected a table, got {type(v).__name__} {v!r}")
            return {}
        return v

    def varref(self, text: Any, key: tuple) -> VarRef | None:
        if not isinstance(text, str):
            self.error(key, f"expected a string 'component.variable', got {text!r}")
            return None
        ref = VarRef.parse(text)
        if ref is None:
            self.error(key, f"expected 'component.variable', got {text!r}")
        return ref

    def window(self, v: Any, key: tuple) -> tuple[float, float] | None:
        if (
            isinstance(v, list)
            and len(v) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
            and v[0] <= v[1]
        ):
            return (float(v[0]), float(v[1]))
        self.error(key, f"expected a time window [t_from, t_to] with t_from <= t_to, got {v!r}")
        return None


TOP_KEYS = ("name", "description", "connections", "simulation", "components", "faults", "record", "metrics", "plots")
SIM_KEYS = ("start_time", "stop_time", "step", "coupling", "order", "divergence_bound", "tolerance")
COMP_KEYS = ("fmu", "parameters", "start", "variables", "units", "step", "use_default_step", "feedthrough")
RECORD_KEYS = ("variables", "add", "interval")
METRIC_KEYS = ("fitness", "tracking", "final")
PLOT_KEYS = ("title", "file", "panels", "true_values", "window")


def _is_multiple(x: float, h: float) -> bool:
    n = round(x / h)
    return n >= 1 and abs(x - n * h) <= 1e-9 * max(abs(x), h)


def _start_value_ok(v: Any) -> bool:
    return isinstance(v, (bool, int, float, str)) and not (isinstance(v, float) and not math.isfinite(v))


def parse_dict(doc: dict, path: Path, prov: dict | None = None, files=None) -> tuple[Scenario | None, list[Problem]]:
    """Build a :class:`Scenario` from a merged document; return (scenario or None, problems)."""
    path = Path(path)
    ctx = _Ctx(path, prov or {})
    ctx.check_keys(doc, TOP_KEYS, ())

    # [simulation]
    sim = ctx.table(doc, "simulation", ())
    ctx.check_keys(sim, SIM_KEYS, ("simulation",))
    k = ("simulation",)
    t0 = ctx.number(sim, "start_time", k, 0.0)
    tf = ctx.number(sim, "stop_time", k, None, required=True)
    h = ctx.number(sim, "step", k, DEFAULT_STEP, positive=True)
    coupling = ctx.string(sim, "coupling", k, "gauss-seidel")
    if coupling not in COUPLINGS:
        ctx.error(k + ("coupling",), f"expected one of {', '.join(COUPLINGS)}, got {coupling!r}{suggest(str(coupling), COUPLINGS)}")
        coupling = "gauss-seidel"
    bound = ctx.number(sim, "divergence_bound", k, DEFAULT_DIVERGENCE_BOUND, positive=True)
    tol = ctx.number(sim, "tolerance", k, None, positive=True)
    order = sim.get("order")
    if order is not None and not (isinstance(order, list) and all(isinstance(o, str) for o in order)):
        ctx.error(k + ("order",), f"expected a list of component names, got {order!r}")
        order = None
    if tf is not None and t0 is not None and h is not None:
        if tf <= t0:
            ctx.error(k + ("stop_time",), f"expected stop_time > start_time ({t0}), got {tf}")
        elif not _is_multiple(tf - t0, h):
            ctx.error(k + ("stop_time",), f"stop_time - start_time = {tf - t0:g} s is not an integer multiple of the macro step {h:g} s")

    # [components]
    comps_raw = doc.get("components")
    components: dict[str, ComponentSpec] = {}
    if not isinstance(comps_raw, dict) or not comps_raw:
        ctx.error(("components",), "expected at least one [components.NAME] table with an 'fmu' key")
        comps_raw = {}
    for name, c in comps_raw.items():
        ck = ("components", name)
        if not isinstance(c, dict):
            ctx.error(ck, f"expected a table, got {c!r}")
            continue
        if "." in name or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", name):
            ctx.error(ck, "component names must be identifiers (letters, digits, '_' or '-', no '.')")
        ctx.check_keys(c, COMP_KEYS, ck)
        fmu = ctx.string(c, "fmu", ck, None, required=True)
        if fmu is None:
            continue
        src = _file_of(ctx.prov, ck + ("fmu",), path)
        if is_bare_name(fmu):
            fmu_path, builtin = None, fmu
        else:
            p = Path(fmu)
            fmu_path, builtin = (p if p.is_absolute() else (src.parent / p).resolve()), None
        spec = ComponentSpec(name=name, fmu=fmu, fmu_path=fmu_path, builtin=builtin, source=src)
        for tab in ("parameters", "start"):
            t = ctx.table(c, tab, ck)
            for var, val in t.items():
                if not _start_value_ok(val):
                    ctx.error(ck + (tab, var), f"expected a number, boolean or string, got {val!r}")
            setattr(spec, tab, dict(t))
        both = set(spec.parameters) & set(spec.start)
        for var in sorted(both):
            ctx.error(ck + ("start", var), "also given in 'parameters'; set each variable in one table only")
        for tab in ("variables", "units"):
            t = ctx.table(c, tab, ck)
            for var, val in t.items():
                if not isinstance(val, str) or not val:
                    ctx.error(ck + (tab, var), f"expected a non-empty string, got {val!r}")
            setattr(spec, tab, {kk: vv for kk, vv in t.items() if isinstance(vv, str)})
        for role in spec.variables:
            if "." in role or re.search(r"\s", role):
                ctx.error(ck + ("variables", role), "role names must not contain '.' or whitespace")
        spec.step = ctx.number(c, "step", ck, None, positive=True)
        spec.use_default_step = bool(ctx.boolean(c, "use_default_step", ck, False))
        if spec.step is not None and spec.use_default_step:
            ctx.error(ck + ("use_default_step",), "give either 'step' or 'use_default_step = true', not both")
        spec.feedthrough = ctx.boolean(c, "feedthrough", ck, None)
        if spec.step is not None and h is not None and not _is_multiple(spec.step, h):
            ctx.error(ck + ("step",), f"component step {spec.step:g} s is not an integer multiple of the macro step {h:g} s")
        components[name] = spec

    def check_comp(ref: VarRef | None, key: tuple) -> None:
        if ref is not None and components and ref.component not in components:
            ctx.error(key, f"unknown component '{ref.component}' in '{ref}'{suggest(ref.component, components)}; components: {', '.join(components)}")

    if order is not None and components:
        for i, o in enumerate(order):
            if o not in components:
                ctx.error(("simulation", "order", i), f"unknown component '{o}'{suggest(o, components)}")
        missing = [c for c in components if c not in order]
        dup = sorted({o for o in order if order.count(o) > 1})
        if missing:
            ctx.error(("simulation", "order"), f"must list every component once; missing: {', '.join(missing)}")
        if dup:
            ctx.error(("simulation", "order"), f"lists components more than once: {', '.join(dup)}")

    # connections
    conns_raw = doc.get("connections", [])
    connections: list[Connection] = []
    if not isinstance(conns_raw, list):
        ctx.error(("connections",), f"expected a list of strings 'from.var -> to.var', got {conns_raw!r}")
        conns_raw = []
    for i, text in enumerate(conns_raw):
        key = ("connections", i)
        if not isinstance(text, str) or text.count("->") != 1:
            ctx.error(key, f"expected 'from_component.output -> to_component.input', got {text!r}")
            continue
        a, b = text.split("->")
        src, dst = VarRef.parse(a), VarRef.parse(b)
        if src is None or dst is None:
            ctx.error(key, f"expected 'from_component.output -> to_component.input', got {text!r}")
            continue
        check_comp(src, key)
        check_comp(dst, key)
        connections.append(Connection(src, dst, i, text))
    seen: dict[str, int] = {}
    for c in connections:
        d = str(c.dst)
        if d in seen:
            ctx.error(("connections", c.index), f"input '{d}' is already driven by connections[{seen[d]}]; an input can have only one source")
        else:
            seen[d] = c.index

    # faults
    faults_raw = doc.get("faults", [])
    faults: list[FaultSpec] = []
    if not isinstance(faults_raw, list):
        ctx.error(("faults",), "expected an array of tables ([[faults]])")
        faults_raw = []
    for i, f in enumerate(faults_raw):
        fk = ("faults", i)
        if not isinstance(f, dict):
            ctx.error(fk, f"expected a table, got {f!r}")
            continue
        ftype = ctx.string(f, "type", fk, None, required=True)
        if ftype is not None and ftype not in FAULT_TYPES:
            ctx.error(fk + ("type",), f"unknown fault type {ftype!r}{suggest(ftype, FAULT_TYPES)}; expected one of {', '.join(FAULT_TYPES)}")
            ftype = None
        allowed = FAULT_COMMON_KEYS + tuple(FAULT_TYPES.get(ftype, {}))
        if ftype is not None:
            ctx.check_keys(f, allowed, fk)
        target = ctx.string(f, "target", fk, None, required=True)
        dst = src = None
        if target is not None:
            if "->" in target:
                a, _, b = target.partition("->")
                src, dst = VarRef.parse(a), VarRef.parse(b)
                if src is None or dst is None:
                    ctx.error(fk + ("target",), f"expected 'comp.input' or 'from.output -> to.input', got {target!r}")
            else:
                dst = ctx.varref(target, fk + ("target",))
            check_comp(src, fk + ("target",))
            check_comp(dst, fk + ("target",))
        params: dict[str, Any] = {}
        for pk, default in FAULT_TYPES.get(ftype, {}).items():
            if pk in f:
                v = f[pk]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    ctx.error(fk + (pk,), f"expected a number, got {v!r}")
                    continue
                params[pk] = v
            elif default is not None:
                params[pk] = default
        start = ctx.number(f, "start", fk, None)
        end = ctx.number(f, "end", fk, None)
        if start is not None and end is not None and end <= start:
            ctx.error(fk + ("end",), f"expected end > start ({start}), got {end}")
        events: list[FaultEventSpec] = []
        ev_raw = f.get("events", [])
        if not isinstance(ev_raw, list):
            ctx.error(fk + ("events",), "expected a list of tables like { t = 5.0, k = 0.5 }")
            ev_raw = []
        if ev_raw and (start is not None or end is not None):
            ctx.error(fk + ("events",), "give either a window (start/end) or a schedule (events), not both")
        for j, ev in enumerate(ev_raw):
            ek = fk + ("events", j)
            if not isinstance(ev, dict):
                ctx.error(ek, f"expected a table like {{ t = 5.0, k = 0.5 }}, got {ev!r}")
                continue
            ev_allowed = ("t", "active") + tuple(FAULT_TYPES.get(ftype, {}))
            ctx.check_keys(ev, ev_allowed, ek)
            t = ctx.number(ev, "t", ek, None, required=True)
            active = ctx.boolean(ev, "active", ek, True)
            ep = {}
            for pk in FAULT_TYPES.get(ftype, {}):
                if pk in ev:
                    v = ev[pk]
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                        ctx.error(ek + (pk,), f"expected a number, got {v!r}")
                    else:
                        ep[pk] = v
            if t is not None:
                events.append(FaultEventSpec(t, bool(active), ep))
        times = [e.time for e in events]
        if times != sorted(times):
            ctx.error(fk + ("events",), f"event times must be increasing, got {times}")
        seed = f.get("seed", i)
        if isinstance(seed, bool) or not isinstance(seed, int):
            ctx.error(fk + ("seed",), f"expected an integer, got {seed!r}")
            seed = i
        if ftype == "delay":
            has_steps = "steps" in f or any("steps" in e.params for e in events)
            has_delay = "delay" in f or any("delay" in e.params for e in events)
            if not has_steps and not has_delay:
                ctx.error(fk, "a 'delay' fault needs 'steps' (macro steps) or 'delay' (seconds)")
            if has_steps and has_delay:
                ctx.error(fk, "give either 'steps' or 'delay', not both")
            for pk, v in [("steps", params.get("steps"))] + [("steps", e.params.get("steps")) for e in events]:
                if v is not None and (not float(v).is_integer() or v < 0):
                    ctx.error(fk + (pk,), f"expected a whole number of steps >= 0, got {v!r}")
            for v in [params.get("delay")] + [e.params.get("delay") for e in events]:
                if v is not None and h is not None and v > 0 and not _is_multiple(v, h):
                    ctx.error(fk + ("delay",), f"delay {v:g} s is not an integer multiple of the macro step {h:g} s")
        if ftype in ("noise",) and params.get("sigma", 0) < 0:
            ctx.error(fk + ("sigma",), "expected sigma >= 0")
        if ftype == "dropout":
            for v in [params.get("probability")] + [e.params.get("probability") for e in events]:
                if v is not None and not 0 <= v <= 1:
                    ctx.error(fk + ("probability",), f"expected a probability in [0, 1], got {v!r}")
        name = ctx.string(f, "name", fk, None) or f"{ftype}@{target}"
        if ftype is not None and dst is not None:
            faults.append(FaultSpec(name, target, dst, src, ftype, params, start, end, events, seed, i))
    names = [f.name for f in faults]
    for f in faults:
        if names.count(f.name) > 1:
            ctx.error(("faults", f.index, "name"), f"fault name '{f.name}' is used more than once; give each fault a distinct 'name'")

    # [record]
    rec = ctx.table(doc, "record", ())
    ctx.check_keys(rec, RECORD_KEYS, ("record",))
    record = RecordSpec()
    v = rec.get("variables", "outputs")
    if v == "outputs":
        record.variables = None
    elif isinstance(v, list):
        record.variables = []
        for j, x in enumerate(v):
            r = ctx.varref(x, ("record", "variables", j))
            check_comp(r, ("record", "variables", j))
            if r is not None:
                record.variables.append(str(r))
    else:
        ctx.error(("record", "variables"), f"expected \"outputs\" or a list of 'component.variable', got {v!r}")
    add = rec.get("add", [])
    if not isinstance(add, list):
        ctx.error(("record", "add"), f"expected a list of 'component.variable', got {add!r}")
        add = []
    for j, x in enumerate(add):
        r = ctx.varref(x, ("record", "add", j))
        check_comp(r, ("record", "add", j))
        if r is not None:
            record.add.append(str(r))
    record.interval = ctx.number(rec, "interval", ("record",), None, positive=True)
    if record.interval is not None and h is not None and not _is_multiple(record.interval, h):
        ctx.error(("record", "interval"), f"recording interval {record.interval:g} s is not an integer multiple of the macro step {h:g} s")

    # [metrics]
    met = ctx.table(doc, "metrics", ())
    ctx.check_keys(met, METRIC_KEYS, ("metrics",))
    metrics = MetricsSpec()

    def pairs_of(t: dict, key: tuple) -> dict[str, tuple[str, str]]:
        raw = t.get("pairs")
        if not isinstance(raw, dict) or not raw:
            ctx.error(key + ("pairs",), "expected a table label = [\"ref.var\", \"actual.var\"], e.g. pairs = { p = [\"attitude.p_ref\", \"plant.p\"] }")
            return {}
        out = {}
        for label, pr in raw.items():
            pk = key + ("pairs", label)
            if not (isinstance(pr, list) and len(pr) == 2):
                ctx.error(pk, f"expected [\"reference.var\", \"actual.var\"], got {pr!r}")
                continue
            r0, r1 = ctx.varref(pr[0], pk), ctx.varref(pr[1], pk)
            check_comp(r0, pk)
            check_comp(r1, pk)
            if r0 and r1:
                out[label] = (str(r0), str(r1))
        return out

    def tables(name: str) -> list[dict]:
        v = met.get(name, [])
        if isinstance(v, dict):
            return [v]
        if isinstance(v, list) and all(isinstance(x, dict) for x in v):
            return v
        ctx.error(("metrics", name), f"expected [[metrics.{name}]] tables, got {v!r}")
        return []

    for j, ft in enumerate(tables("fitness")):
        key = ("metrics", "fitness", j)
        ctx.check_keys(ft, ("name", "window", "pairs"), key)
        win = ctx.window(ft["window"], key + ("window",)) if "window" in ft else None
        metrics.fitness.append(FitnessSpec(ctx.string(ft, "name", key, "fitness"), win, pairs_of(ft, key)))
    for j, tt in enumerate(tables("tracking")):
        key = ("metrics", "tracking", j)
        ctx.check_keys(tt, ("name", "windows", "pairs"), key)
        wins = None
        if "windows" in tt:
            if isinstance(tt["windows"], list) and tt["windows"]:
                wins = [w for w in (ctx.window(w, key + ("windows", n)) for n, w in enumerate(tt["windows"])) if w]
            else:
                ctx.error(key + ("windows",), "expected a list of windows [[t_from, t_to], ...]")
        metrics.tracking.append(TrackingSpec(ctx.string(tt, "name", key, f"tracking{j}" if j else "tracking"), pairs_of(tt, key), wins))
    for group in (metrics.fitness, metrics.tracking):
        names = [g.name for g in group]
        for n in sorted({x for x in names if names.count(x) > 1}):
            ctx.error(("metrics",), f"metric name '{n}' is used more than once")
    final = met.get("final", [])
    if not isinstance(final, list):
        ctx.error(("metrics", "final"), f"expected a list of 'component.variable', got {final!r}")
        final = []
    for j, x in enumerate(final):
        r = ctx.varref(x, ("metrics", "final", j))
        check_comp(r, ("metrics", "final", j))
        if r:
            metrics.final.append(str(r))

    # [[plots]]
    plots_raw = doc.get("plots", [])
    plots: list[PlotSpec] = []
    if not isinstance(plots_raw, list):
        ctx.error(("plots",), "expected an array of tables ([[plots]])")
        plots_raw = []
    for j, p in enumerate(plots_raw):
        pk = ("plots", j)
        if not isinstance(p, dict):
            ctx.error(pk, f"expected a table, got {p!r}")
            continue
        ctx.check_keys(p, PLOT_KEYS, pk)
        title = ctx.string(p, "title", pk, f"plot {j + 1}")
        slug = re.sub(r"[^A-Za-z0-9]+", "_", title).strip("_").lower() or f"plot{j + 1}"
        file = ctx.string(p, "file", pk, slug + ".png")
        panels_raw = p.get("panels")
        panels: list[list[str]] = []
        if not isinstance(panels_raw, list) or not panels_raw:
            ctx.error(pk + ("panels",), "expected a list of panels, each a list of 'component.variable'")
            panels_raw = []
        for n, panel in enumerate(panels_raw):
            if isinstance(panel, str):
                panel = [panel]
            if not isinstance(panel, list) or not panel:
                ctx.error(pk + ("panels", n), f"expected a list of 'component.variable', got {panel!r}")
                continue
            refs = []
            for m, x in enumerate(panel):
                r = ctx.varref(x, pk + ("panels", n, m))
                check_comp(r, pk + ("panels", n, m))
                if r:
                    refs.append(str(r))
            panels.append(refs)
        tv = ctx.table(p, "true_values", pk)
        true_values = {}
        for var, val in tv.items():
            r = ctx.varref(var, pk + ("true_values", var))
            check_comp(r, pk + ("true_values", var))
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                ctx.error(pk + ("true_values", var), f"expected a number, got {val!r}")
            elif r:
                true_values[str(r)] = float(val)
        win = ctx.window(p["window"], pk + ("window",)) if "window" in p else None
        plots.append(PlotSpec(title, file, panels, true_values, win))
    files_ = [p.file for p in plots]
    for fname in sorted({x for x in files_ if files_.count(x) > 1}):
        ctx.error(("plots",), f"two plots write the same file '{fname}'; give them distinct 'file' or 'title'")

    name = ctx.string(doc, "name", (), path.stem) or path.stem
    desc = ctx.string(doc, "description", (), "") or ""
    if errors_of(ctx.problems) or tf is None:
        return None, ctx.problems
    sc = Scenario(
        path=path, name=name, description=desc, start_time=t0, stop_time=tf, step=h, coupling=coupling,
        order=order, divergence_bound=bound, tolerance=tol, components=components, connections=connections,
        faults=faults, record=record, metrics=metrics, plots=plots, files=list(files or [path]),
        provenance=dict(ctx.prov),
    )
    return sc, ctx.problems


def parse_scenario(path: Path | str) -> tuple[Scenario | None, list[Problem]]:
    """Load (with ``extends``) and parse; return (scenario or None, problems). Unreadable files raise InputError."""
    doc, prov, files = load_merged(Path(path))
    return parse_dict(doc, Path(path).resolve(), prov, files)


def load_scenario(path: Path | str) -> Scenario:
    """Load, parse and structurally validate a scenario; raise InputError listing every error."""
    sc, problems = parse_scenario(path)
    raise_if_errors(problems, f"{path}: invalid scenario")
    assert sc is not None
    return sc


# --------------------------------------------------------------------------------------------
# command-line overrides


def parse_set(text: str) -> tuple[VarRef, Any]:
    """``comp.var=value`` (value as a TOML value; bare words are taken as strings)."""
    if "=" not in text:
        raise InputError(f"--set {text!r}: expected component.variable=value")
    lhs, rhs = text.split("=", 1)
    ref = VarRef.parse(lhs)
    if ref is None:
        raise InputError(f"--set {text!r}: expected component.variable=value")
    rhs = rhs.strip()
    try:
        value = tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs
    if not _start_value_ok(value):
        raise InputError(f"--set {text!r}: expected a number, true/false or a string")
    return ref, value


def apply_overrides(
    sc: Scenario,
    *,
    step: float | None = None,
    stop_time: float | None = None,
    coupling: str | None = None,
    sets: list[str] | None = None,
) -> Scenario:
    """Apply command-line overrides in place (``--step``, ``--stop-time``, ``--coupling``, ``--set``)."""
    if step is not None:
        if not step > 0:
            raise InputError(f"--step: expected a number > 0, got {step}")
        sc.step = float(step)
    if stop_time is not None:
        sc.stop_time = float(stop_time)
    if coupling is not None:
        if coupling not in COUPLINGS:
            raise InputError(f"--coupling: expected one of {', '.join(COUPLINGS)}, got {coupling!r}")
        sc.coupling = coupling
    if sc.stop_time <= sc.start_time:
        raise InputError(f"--stop-time: expected a time > start_time ({sc.start_time}), got {sc.stop_time}")
    if not _is_multiple(sc.stop_time - sc.start_time, sc.step):
        raise InputError(
            f"{sc.path}: simulation: stop_time - start_time = {sc.stop_time - sc.start_time:g} s is not an integer multiple of the macro step {sc.step:g} s"
        )
    for c in sc.components.values():
        if c.step is not None and not _is_multiple(c.step, sc.step):
            raise InputError(
                f"{sc.where('components', c.name, 'step')}: component step {c.step:g} s is not an integer multiple of the macro step {sc.step:g} s"
            )
    if sc.record.interval is not None and not _is_multiple(sc.record.interval, sc.step):
        raise InputError(f"{sc.where('record', 'interval')}: {sc.record.interval:g} s is not an integer multiple of the macro step {sc.step:g} s")
    for text in sets or []:
        ref, value = parse_set(text)
        comp = sc.components.get(ref.component)
        if comp is None:
            raise InputError(f"--set {text!r}: unknown component '{ref.component}'{suggest(ref.component, sc.components)}")
        tab = "start" if ref.variable in comp.start else "parameters"
        getattr(comp, tab)[ref.variable] = value
        sc.provenance[("components", ref.component, tab, ref.variable)] = Path(f"--set {text}")
    return sc
