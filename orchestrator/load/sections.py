"""Validation of a merged scenario document, section by section: the only path to a Scenario.

:func:`parse_document` reads the document (already merged and overridden, see
:mod:`uavcosim.load`) into a :class:`~uavcosim.model.Scenario` and a list of problems. Each
section has its own function; checks that need a model description live in
:mod:`uavcosim.system`.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from ..model import (
    COUPLINGS,
    DEFAULT_DIVERGENCE_BOUND,
    DEFAULT_STEP,
    FAULT_COMMON_KEYS,
    FAULT_TYPES,
    ISOLATIONS,
    MAVLINK_NAME_LEN,
    MAX_STEPS,
    POSE_FIELDS,
    ComponentSpec,
    Connection,
    FaultEventSpec,
    FaultSpec,
    FitnessSpec,
    MavlinkSpec,
    MetricsSpec,
    PlotSpec,
    RecordSpec,
    Scenario,
    TrackingSpec,
    VarRef,
    default_fault_name,
    is_bare_name,
    is_multiple,
    parse_mavlink_url,
    start_value_ok,
)
from ..problems import Problem, errors_of, file_of, key_text, suggest

TOP_KEYS = ("name", "description", "connections", "simulation", "components", "faults", "record", "metrics", "plots",
            "mavlink")
SIM_KEYS = ("start_time", "stop_time", "step", "coupling", "order", "divergence_bound", "tolerance", "isolation",
            "step_timeout", "realtime")
MAVLINK_KEYS = ("url", "rate_hz", "pose", "estimates", "system_id")
COMP_KEYS = ("fmu", "parameters", "start", "variables", "units", "step", "use_default_step", "feedthrough", "isolation")
RECORD_KEYS = ("variables", "add", "interval")
METRIC_KEYS = ("fitness", "tracking", "final")
PLOT_KEYS = ("title", "file", "panels", "true_values", "window")


class Reader:
    """Reads a merged document: typed getters that record a Problem (file: key: message) and return
    a default instead of raising, so one pass reports every problem."""

    def __init__(self, path: Path, prov: dict):
        self.path = path
        self.prov = prov
        self.problems: list[Problem] = []
        self.components: dict = {}  # filled by the components section, for check_comp
        self.step: float | None = None  # the macro step, once read (None if invalid)

    def where(self, key: tuple) -> str:
        return f"{file_of(self.prov, key, self.path)}: {key_text(key)}"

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

    def check_comp(self, ref: VarRef | None, key: tuple) -> None:
        comps = self.components
        if ref is not None and comps and ref.component not in comps:
            self.error(key, f"unknown component '{ref.component}' in '{ref}'{suggest(ref.component, comps)}; components: {', '.join(comps)}")

    def number_value(self, v: Any, key: tuple) -> bool:
        """A fault parameter: a finite number (not a boolean)."""
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.error(key, f"expected a number, got {v!r}")
            return False
        return True

    def varrefs(self, items: Any, key: tuple) -> list[str]:
        """A list of 'component.variable' (record.add, metrics.final, ...)."""
        if not isinstance(items, list):
            self.error(key, f"expected a list of 'component.variable', got {items!r}")
            return []
        out = []
        for j, x in enumerate(items):
            r = self.varref(x, key + (j,))
            self.check_comp(r, key + (j,))
            if r is not None:
                out.append(str(r))
        return out


# --------------------------------------------------------------------------------------------
# sections


def _simulation(ctx: Reader, doc: dict) -> dict[str, Any]:
    sim = ctx.table(doc, "simulation", ())
    k = ("simulation",)
    ctx.check_keys(sim, SIM_KEYS, k)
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
        elif (tf - t0) / h > MAX_STEPS:
            ctx.error(k + ("stop_time",), f"stop_time = {tf:g} s is {(tf - t0) / h:.3g} macro steps of {h:g} s; "
                                          f"at most {MAX_STEPS:.0e} are allowed in one run")
        elif not is_multiple(tf - t0, h):
            ctx.error(k + ("stop_time",), f"stop_time - start_time = {tf - t0:g} s is not an integer multiple of the macro step {h:g} s")
    ctx.step = h
    isolation = _isolation(ctx, sim, k) or "none"
    step_timeout = ctx.number(sim, "step_timeout", k, None, positive=True)
    realtime = None if sim.get("realtime") is False else ctx.number(sim, "realtime", k, None, positive=True)
    return dict(start_time=t0, stop_time=tf, step=h, coupling=coupling, order=order, divergence_bound=bound, tolerance=tol,
                isolation=isolation, step_timeout=step_timeout, realtime=realtime)


def _mavlink(ctx: Reader, doc: dict) -> MavlinkSpec:
    """``[mavlink]``: where telemetry goes, how often, which variables are the pose and the estimates
    (their existence is checked against the FMUs by uavcosim.system, only when telemetry is on)."""
    mav = ctx.table(doc, "mavlink", ())
    k = ("mavlink",)
    ctx.check_keys(mav, MAVLINK_KEYS, k)
    spec = MavlinkSpec()
    url = ctx.string(mav, "url", k, None)
    if url is not None:
        try:
            spec.host, spec.port = parse_mavlink_url(url)
            spec.url = url
        except ValueError as exc:
            ctx.error(k + ("url",), str(exc))
    spec.rate_hz = ctx.number(mav, "rate_hz", k, spec.rate_hz, positive=True)
    sid = mav.get("system_id", spec.system_id)
    if isinstance(sid, bool) or not isinstance(sid, int) or not 1 <= sid <= 255:
        ctx.error(k + ("system_id",), f"expected an integer 1-255 (the vehicle's MAVLink system id), got {sid!r}")
    else:
        spec.system_id = sid
    spec.pose = _mavlink_pose(ctx, mav.get("pose"), k + ("pose",), spec.pose)
    est = mav.get("estimates")
    if est is not None:
        if not isinstance(est, dict):
            ctx.error(k + ("estimates",), f"expected a table NAME = \"component.variable\" (NAME at most {MAVLINK_NAME_LEN} characters), got {est!r}")
        else:
            spec.estimates = {}
            for name, ref in est.items():
                if not 1 <= len(name) <= MAVLINK_NAME_LEN or not name.isascii():
                    ctx.error(k + ("estimates", name), f"a NAMED_VALUE_FLOAT name is 1-{MAVLINK_NAME_LEN} ASCII characters, got {name!r} ({len(name)})")
                r = ctx.varref(ref, k + ("estimates", name))
                ctx.check_comp(r, k + ("estimates", name))
                if r is not None:
                    spec.estimates[name] = str(r)
    return spec


def _mavlink_pose(ctx: Reader, pose: Any, key: tuple, default: dict[str, str]) -> dict[str, str]:
    """``pose``: a component name (its outputs x .. r), or a table field -> "comp.var" (the fields
    it does not name keep the default)."""
    if pose is None:
        return default
    if isinstance(pose, str):
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", pose):
            ctx.error(key, f"expected a component name (whose outputs {', '.join(POSE_FIELDS)} are the pose), got {pose!r}")
            return default
        ctx.check_comp(VarRef(pose, "x"), key)
        return {f: f"{pose}.{f}" for f in POSE_FIELDS}
    if not isinstance(pose, dict):
        ctx.error(key, f"expected a component name or a table like {{ x = \"estimator.x\", ... }}, got {pose!r}")
        return default
    ctx.check_keys(pose, POSE_FIELDS, key)
    out = dict(default)
    for f, ref in pose.items():
        r = ctx.varref(ref, key + (f,))
        ctx.check_comp(r, key + (f,))
        if r is not None and f in POSE_FIELDS:
            out[f] = str(r)
    return out


def _isolation(ctx: Reader, table: dict, key: tuple) -> str | None:
    """``isolation``: one of ISOLATIONS, or None when not given (or invalid: reported)."""
    mode = ctx.string(table, "isolation", key, None)
    if mode is not None and mode not in ISOLATIONS:
        ctx.error(key + ("isolation",), f"expected one of {', '.join(repr(m) for m in ISOLATIONS)}, got {mode!r}"
                  f"{suggest(mode, ISOLATIONS)}")
        return None
    return mode


def _components(ctx: Reader, doc: dict) -> dict[str, ComponentSpec]:
    comps_raw = doc.get("components")
    components: dict[str, ComponentSpec] = {}
    if not isinstance(comps_raw, dict) or not comps_raw:
        ctx.error(("components",), "expected at least one [components.NAME] table with an 'fmu' key")
        comps_raw = {}
    for name, c in comps_raw.items():
        spec = _component(ctx, name, c)
        if spec is not None:
            components[name] = spec
    ctx.components = components
    return components


def _component(ctx: Reader, name: str, c: Any) -> ComponentSpec | None:
    ck = ("components", name)
    if not isinstance(c, dict):
        ctx.error(ck, f"expected a table, got {c!r}")
        return None
    if "." in name or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", name):
        ctx.error(ck, "component names must be identifiers (letters, digits, '_' or '-', no '.')")
    ctx.check_keys(c, COMP_KEYS, ck)
    fmu = ctx.string(c, "fmu", ck, None, required=True)
    if fmu is None:
        return None
    src = file_of(ctx.prov, ck + ("fmu",), ctx.path)
    if is_bare_name(fmu):
        fmu_path, builtin = None, fmu
    else:
        p = Path(fmu)
        fmu_path, builtin = (p if p.is_absolute() else (src.parent / p).resolve()), None
    spec = ComponentSpec(name=name, fmu=fmu, fmu_path=fmu_path, builtin=builtin, source=src)
    for tab in ("parameters", "start"):
        t = ctx.table(c, tab, ck)
        for var, val in t.items():
            if not start_value_ok(val):
                ctx.error(ck + (tab, var), f"expected a number, boolean or string, got {val!r}")
        setattr(spec, tab, dict(t))
    for var in sorted(set(spec.parameters) & set(spec.start)):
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
    spec.isolation = _isolation(ctx, c, ck)
    h = ctx.step
    if spec.step is not None and h is not None and not is_multiple(spec.step, h):
        ctx.error(ck + ("step",), f"component step {spec.step:g} s is not an integer multiple of the macro step {h:g} s")
    return spec


def _order(ctx: Reader, order: list[str] | None) -> None:
    components = ctx.components
    if order is None or not components:
        return
    for i, o in enumerate(order):
        if o not in components:
            ctx.error(("simulation", "order", i), f"unknown component '{o}'{suggest(o, components)}")
    missing = [c for c in components if c not in order]
    dup = sorted({o for o in order if order.count(o) > 1})
    if missing:
        ctx.error(("simulation", "order"), f"must list every component once; missing: {', '.join(missing)}")
    if dup:
        ctx.error(("simulation", "order"), f"lists components more than once: {', '.join(dup)}")


def _connections(ctx: Reader, doc: dict) -> list[Connection]:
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
        ctx.check_comp(src, key)
        ctx.check_comp(dst, key)
        connections.append(Connection(src, dst, i, text))
    seen: dict[str, int] = {}
    for c in connections:
        d = str(c.dst)
        if d in seen:
            ctx.error(("connections", c.index), f"input '{d}' is already driven by connections[{seen[d]}]; an input can have only one source")
        else:
            seen[d] = c.index
    return connections


def fault_name(f: dict) -> str | None:
    """The name a fault table is addressed by: its ``name``, else ``<type>@<target>``."""
    name = f.get("name")
    if isinstance(name, str) and name:
        return name
    if isinstance(f.get("type"), str) and isinstance(f.get("target"), str):
        return default_fault_name(f["type"], f["target"])
    return None


def _array_of_tables(ctx: Reader, doc: dict, key: str, parse) -> list:
    """``[[key]]`` entries parsed one by one with ``parse(ctx, index, entry)``; those it refuses
    (None, their problems reported) are left out."""
    raw = doc.get(key, [])
    if not isinstance(raw, list):
        ctx.error((key,), f"expected an array of tables ([[{key}]])")
        raw = []
    return [x for x in (parse(ctx, i, entry) for i, entry in enumerate(raw)) if x is not None]


def _faults(ctx: Reader, doc: dict) -> list[FaultSpec]:
    faults = _array_of_tables(ctx, doc, "faults", _fault)
    names = [f.name for f in faults]
    for f in faults:
        if names.count(f.name) > 1:
            given = isinstance(doc["faults"][f.index], dict) and "name" in doc["faults"][f.index]
            if given:
                ctx.error(("faults", f.index, "name"), f"fault name '{f.name}' is used more than once; give each fault a distinct 'name'")
            else:  # the default name: nobody wrote it, so say where it comes from
                ctx.error(("faults", f.index), f"another '{f.type}' fault acts on '{f.target}' too; both get the default name "
                                               f"'{f.name}' (type@target), which overrides address faults by: give each a distinct 'name'")
    return faults


def _fault_target(ctx: Reader, f: dict, fk: tuple) -> tuple[str | None, VarRef | None, VarRef | None]:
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
        ctx.check_comp(src, fk + ("target",))
        ctx.check_comp(dst, fk + ("target",))
    return target, src, dst


def _fault_params(ctx: Reader, f: dict, ftype: str | None, fk: tuple, defaults: bool) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for pk, default in FAULT_TYPES.get(ftype, {}).items():
        if pk in f:
            if ctx.number_value(f[pk], fk + (pk,)):
                params[pk] = f[pk]
        elif defaults and default is not None:
            params[pk] = default
    return params


def _fault_events(ctx: Reader, f: dict, ftype: str | None, fk: tuple, windowed: bool) -> list[FaultEventSpec]:
    events: list[FaultEventSpec] = []
    ev_raw = f.get("events", [])
    if not isinstance(ev_raw, list):
        ctx.error(fk + ("events",), "expected a list of tables like { t = 5.0, k = 0.5 }")
        ev_raw = []
    if ev_raw and windowed:
        ctx.error(fk + ("events",), "give either a window (start/end) or a schedule (events), not both")
    for j, ev in enumerate(ev_raw):
        ek = fk + ("events", j)
        if not isinstance(ev, dict):
            ctx.error(ek, f"expected a table like {{ t = 5.0, k = 0.5 }}, got {ev!r}")
            continue
        ctx.check_keys(ev, ("t", "active") + tuple(FAULT_TYPES.get(ftype, {})), ek)
        t = ctx.number(ev, "t", ek, None, required=True)
        active = ctx.boolean(ev, "active", ek, True)
        ep = _fault_params(ctx, ev, ftype, ek, defaults=False)
        if t is not None:
            events.append(FaultEventSpec(t, bool(active), ep))
    times = [e.time for e in events]
    if times != sorted(times):
        ctx.error(fk + ("events",), f"event times must be increasing, got {times}")
    return events


def _fault(ctx: Reader, i: int, f: Any) -> FaultSpec | None:
    fk = ("faults", i)
    if not isinstance(f, dict):
        ctx.error(fk, f"expected a table, got {f!r}")
        return None
    ftype = ctx.string(f, "type", fk, None, required=True)
    if ftype is not None and ftype not in FAULT_TYPES:
        ctx.error(fk + ("type",), f"unknown fault type {ftype!r}{suggest(ftype, FAULT_TYPES)}; expected one of {', '.join(FAULT_TYPES)}")
        ftype = None
    if ftype is not None:
        ctx.check_keys(f, FAULT_COMMON_KEYS + tuple(FAULT_TYPES[ftype]), fk)
    target, src, dst = _fault_target(ctx, f, fk)
    params = _fault_params(ctx, f, ftype, fk, defaults=True)
    start = ctx.number(f, "start", fk, None)
    end = ctx.number(f, "end", fk, None)
    if start is not None and end is not None and end <= start:
        ctx.error(fk + ("end",), f"expected end > start ({start}), got {end}")
    events = _fault_events(ctx, f, ftype, fk, start is not None or end is not None)
    seed = f.get("seed", i)
    if isinstance(seed, bool) or not isinstance(seed, int):
        ctx.error(fk + ("seed",), f"expected an integer, got {seed!r}")
        seed = i
    _fault_type_rules(ctx, f, ftype, fk, params, events)
    name = ctx.string(f, "name", fk, None) or default_fault_name(ftype, target)
    if ftype is None or dst is None:
        return None
    return FaultSpec(name, target, dst, src, ftype, params, start, end, events, seed, i)


def _fault_type_rules(ctx: Reader, f: dict, ftype: str | None, fk: tuple, params: dict, events: list[FaultEventSpec]) -> None:
    """Rules of one fault type on its parameters (window value and every event's)."""
    def values(pk: str) -> list:
        return [params.get(pk)] + [e.params.get(pk) for e in events]

    if ftype == "delay":
        has_steps = "steps" in f or any("steps" in e.params for e in events)
        has_delay = "delay" in f or any("delay" in e.params for e in events)
        if not has_steps and not has_delay:
            ctx.error(fk, "a 'delay' fault needs 'steps' (macro steps) or 'delay' (seconds)")
        if has_steps and has_delay:
            ctx.error(fk, "give either 'steps' or 'delay', not both")
        for v in values("steps"):
            if v is not None and (not float(v).is_integer() or v < 0):
                ctx.error(fk + ("steps",), f"expected a whole number of steps >= 0, got {v!r}")
        h = ctx.step
        for v in values("delay"):
            if v is not None and v < 0:
                ctx.error(fk + ("delay",), f"expected a delay >= 0 s, got {v!r}")
            elif v is not None and h is not None and v > 0 and not is_multiple(v, h):
                ctx.error(fk + ("delay",), f"delay {v:g} s is not an integer multiple of the macro step {h:g} s")
    if ftype == "noise" and params.get("sigma", 0) < 0:
        ctx.error(fk + ("sigma",), "expected sigma >= 0")
    if ftype == "dropout":
        for v in values("probability"):
            if v is not None and not 0 <= v <= 1:
                ctx.error(fk + ("probability",), f"expected a probability in [0, 1], got {v!r}")


def _record(ctx: Reader, doc: dict) -> RecordSpec:
    rec = ctx.table(doc, "record", ())
    ctx.check_keys(rec, RECORD_KEYS, ("record",))
    record = RecordSpec()
    v = rec.get("variables", "outputs")
    if v == "outputs":
        record.variables = None
    elif isinstance(v, list):
        record.variables = ctx.varrefs(v, ("record", "variables"))
    else:
        ctx.error(("record", "variables"), f"expected \"outputs\" or a list of 'component.variable', got {v!r}")
    record.add = ctx.varrefs(rec.get("add", []), ("record", "add"))
    record.interval = ctx.number(rec, "interval", ("record",), None, positive=True)
    h = ctx.step
    if record.interval is not None and h is not None and not is_multiple(record.interval, h):
        ctx.error(("record", "interval"), f"recording interval {record.interval:g} s is not an integer multiple of the macro step {h:g} s")
    return record


def _pairs(ctx: Reader, t: dict, key: tuple) -> dict[str, tuple[str, str]]:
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
        ctx.check_comp(r0, pk)
        ctx.check_comp(r1, pk)
        if r0 and r1:
            out[label] = (str(r0), str(r1))
    return out


def _metric_tables(ctx: Reader, met: dict, name: str) -> list[dict]:
    v = met.get(name, [])
    if isinstance(v, dict):
        return [v]
    if isinstance(v, list) and all(isinstance(x, dict) for x in v):
        return v
    ctx.error(("metrics", name), f"expected [[metrics.{name}]] tables, got {v!r}")
    return []


def _metrics(ctx: Reader, doc: dict) -> MetricsSpec:
    met = ctx.table(doc, "metrics", ())
    ctx.check_keys(met, METRIC_KEYS, ("metrics",))
    metrics = MetricsSpec()
    for j, ft in enumerate(_metric_tables(ctx, met, "fitness")):
        key = ("metrics", "fitness", j)
        ctx.check_keys(ft, ("name", "window", "pairs"), key)
        win = ctx.window(ft["window"], key + ("window",)) if "window" in ft else None
        metrics.fitness.append(FitnessSpec(ctx.string(ft, "name", key, "fitness"), win, _pairs(ctx, ft, key)))
    for j, tt in enumerate(_metric_tables(ctx, met, "tracking")):
        key = ("metrics", "tracking", j)
        ctx.check_keys(tt, ("name", "windows", "pairs"), key)
        wins = None
        if "windows" in tt:
            if isinstance(tt["windows"], list) and tt["windows"]:
                wins = [w for w in (ctx.window(w, key + ("windows", n)) for n, w in enumerate(tt["windows"])) if w]
            else:
                ctx.error(key + ("windows",), "expected a list of windows [[t_from, t_to], ...]")
        name = ctx.string(tt, "name", key, f"tracking{j}" if j else "tracking")
        metrics.tracking.append(TrackingSpec(name, _pairs(ctx, tt, key), wins))
    for group in (metrics.fitness, metrics.tracking):
        names = [g.name for g in group]
        for n in sorted({x for x in names if names.count(x) > 1}):
            ctx.error(("metrics",), f"metric name '{n}' is used more than once")
    metrics.final = ctx.varrefs(met.get("final", []), ("metrics", "final"))
    return metrics


def _plots(ctx: Reader, doc: dict) -> list[PlotSpec]:
    plots = _array_of_tables(ctx, doc, "plots", _plot)
    files_ = [p.file for p in plots]
    for fname in sorted({x for x in files_ if files_.count(x) > 1}):
        ctx.error(("plots",), f"two plots write the same file '{fname}'; give them distinct 'file' or 'title'")
    return plots


def _plot(ctx: Reader, j: int, p: Any) -> PlotSpec | None:
    pk = ("plots", j)
    if not isinstance(p, dict):
        ctx.error(pk, f"expected a table, got {p!r}")
        return None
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
        panels.append(ctx.varrefs(panel, pk + ("panels", n)))
    true_values = {}
    for var, val in ctx.table(p, "true_values", pk).items():
        r = ctx.varref(var, pk + ("true_values", var))
        ctx.check_comp(r, pk + ("true_values", var))
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            ctx.error(pk + ("true_values", var), f"expected a number, got {val!r}")
        elif r:
            true_values[str(r)] = float(val)
    win = ctx.window(p["window"], pk + ("window",)) if "window" in p else None
    return PlotSpec(title, file, panels, true_values, win)


def parse_document(doc: dict, path: Path, prov: dict | None = None, files=None) -> tuple[Scenario | None, list[Problem]]:
    """Validate a merged document and build its :class:`Scenario`; return (scenario or None, problems)."""
    path = Path(path)
    ctx = Reader(path, prov or {})
    ctx.check_keys(doc, TOP_KEYS, ())
    sim = _simulation(ctx, doc)
    components = _components(ctx, doc)
    _order(ctx, sim["order"])
    connections = _connections(ctx, doc)
    faults = _faults(ctx, doc)
    record, metrics, plots = _record(ctx, doc), _metrics(ctx, doc), _plots(ctx, doc)
    mavlink = _mavlink(ctx, doc)
    name = ctx.string(doc, "name", (), path.stem) or path.stem
    desc = ctx.string(doc, "description", (), "") or ""
    if errors_of(ctx.problems) or sim["stop_time"] is None:
        return None, ctx.problems
    sc = Scenario(path=path, name=name, description=desc, **sim, components=components, connections=connections,
                  faults=faults, record=record, metrics=metrics, plots=plots, mavlink=mavlink, files=list(files or [path]),
                  provenance=dict(ctx.prov))
    return sc, ctx.problems
