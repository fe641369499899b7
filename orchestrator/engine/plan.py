"""The plan of a run, computed before any FMU is loaded: stepping and initialisation orders,
the connections that carry a macro step of delay, and the layout of the signal vector.

Pure functions of the checked :class:`~uavcosim.system.System`; ``uavcosim validate`` prints
the plan, the execution runs it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import RunError
from ..fmi.variable_types import NUMERIC_TYPES, kind
from ..system import System, Var


@dataclass(frozen=True)
class Edge:
    before: str
    after: str
    label: str  # the connection text
    index: int  # connection index (tie-break for cycle breaking)


def _reachable(start: str, target: str, edges: list[Edge]) -> bool:
    adj: dict[str, list[str]] = {}
    for e in edges:
        adj.setdefault(e.before, []).append(e.after)
    seen, stack = set(), [start]
    while stack:
        n = stack.pop()
        if n == target:
            return True
        if n in seen:
            continue
        seen.add(n)
        stack.extend(adj.get(n, []))
    return False


def toposort(names: list[str], hard: list[Edge], soft: list[Edge], late: set[str] | None = None) -> tuple[list[str], list[Edge]]:
    """Order ``names`` so that every edge's ``before`` precedes its ``after``.

    Ties are broken by the order of ``names``, except that nodes in ``late`` go after the others. A cycle is broken by dropping a soft edge first
    (the lowest connection index on a cycle), else a hard one; the dropped hard edges are returned.
    """
    remaining = list(names)
    edges = [(e, False) for e in soft] + [(e, True) for e in hard]
    edges = [(e, h) for e, h in edges if e.before != e.after]
    order: list[str] = []
    broken: list[Edge] = []
    while remaining:
        live = [(e, h) for e, h in edges if e.before in remaining and e.after in remaining]
        indeg = {n: 0 for n in remaining}
        for e, _ in live:
            indeg[e.after] += 1
        free = [n for n in remaining if indeg[n] == 0]
        if late and free:
            free = [n for n in free if n not in late] or free
        if free:
            n = free[0]
            order.append(n)
            remaining.remove(n)
            continue
        plain = [e for e, _ in live]
        on_cycle = [(e, h) for e, h in live if _reachable(e.after, e.before, plain)]
        on_cycle.sort(key=lambda eh: (eh[1], eh[0].index))  # soft first, then by connection index
        drop, was_hard = on_cycle[0]
        edges = [(e, h) for e, h in edges if e is not drop]
        if was_hard:
            broken.append(drop)
    return order, broken


def stepping_order(names: list[str], conns: list[tuple[str, str, bool, str, int]], explicit: list[str] | None = None,
                   feedthrough: dict[str, bool] | None = None):
    """Gauss-Seidel order. ``conns``: (producer, consumer, producer_feedthrough, label, index).

    Returns (order, delayed) with ``delayed`` the feedthrough connections whose consumer steps
    before the producer (one macro step of delay each)."""
    hard = [Edge(p, c, lab, i) for p, c, ft, lab, i in conns if ft and p != c]
    soft = [Edge(c, p, lab, i) for p, c, ft, lab, i in conns if not ft and p != c]
    if explicit:
        order = list(explicit)
        pos = {n: i for i, n in enumerate(order)}
        delayed = [e for e in hard if pos[e.before] > pos[e.after]]
    else:
        # non-feedthrough components step after the feedthrough ones when free to (nobody needs their new value)
        if feedthrough is not None:
            late = {n for n in names if feedthrough.get(n) is False}
        else:
            late = {p for p, c, ft, lab, i in conns if not ft} - {p for p, c, ft, lab, i in conns if ft}
        order, delayed = toposort(names, hard, soft, late)
    delayed += [Edge(p, c, lab, i) for p, c, ft, lab, i in conns if ft and p == c]
    return order, sorted(delayed, key=lambda e: e.index)


def init_order(names: list[str], conns: list[tuple[str, str, bool, str, int]]):
    """Initialisation order. ``conns``: (producer, consumer, consumer_feedthrough, label, index).

    A feedthrough consumer needs its producers first (hard); a non-feedthrough one only prefers
    it (soft). Returns (order, loops) with ``loops`` the hard edges that had to be broken."""
    hard = [Edge(p, c, lab, i) for p, c, ft, lab, i in conns if ft and p != c]
    soft = [Edge(p, c, lab, i) for p, c, ft, lab, i in conns if not ft and p != c]
    return toposort(names, hard, soft)


NUMERIC = NUMERIC_TYPES  # FMI 2.0 Real/Integer/Enumeration/Boolean and the FMI 3.0 numeric types


def group(type_: str) -> str:
    """Real (FMI 2.0 Real, FMI 3.0 Float64: the one fmi2SetReal/fmi3SetFloat64 buffer) | Integer
    (Integer and Enumeration travel as fmi2Integer) | Boolean | an FMI 3.0 type (its own buffer)."""
    if type_ == "Float64":
        return "Real"
    return "Integer" if type_ in ("Integer", "Enumeration") else type_


def time_at(t0: float, h: float, k: int) -> float:
    """The k-th communication point (computed, never accumulated)."""
    return t0 + k * h



# --------------------------------------------------------------------------------------------
# the plan


@dataclass
class Plan:
    """Orders and delays of a system; ``conns`` are (Connection, src model, src Var, dst model, dst Var)."""

    conns: list
    order: list[str]
    init_order: list[str]
    delayed: list[Edge]
    warnings: list[str] = field(default_factory=list)


def make_plan(system: System) -> Plan:
    """Orders from the declared dependencies (or the scenario's explicit order), with a warning
    for every connection that carries a macro step of delay under Gauss-Seidel."""
    sc = system.scenario
    names = list(sc.components)
    conns = []
    for c in sc.connections:
        cs, vs = system.var(c.src)
        cd, vd = system.var(c.dst)
        if vs.type not in NUMERIC or vd.type not in NUMERIC or kind(vs.type) != kind(vd.type):
            raise RunError(f"{sc.where('connections', c.index)}: '{c}' connects {vs.type} to {vd.type}; the master connects float, integer and Boolean variables of the same kind")
        conns.append((c, cs, vs, cd, vd))
    gs = [(cs.name, cd.name, cs.feedthrough, c.text.strip(), c.index) for c, cs, vs, cd, vd in conns]
    ini = [(cs.name, cd.name, cd.feedthrough, c.text.strip(), c.index) for c, cs, vs, cd, vd in conns]
    warnings: list[str] = []
    if sc.coupling == "jacobi":
        order = list(sc.order or names)
        # every connection from a feedthrough producer carries one macro step of delay
        delayed = [Edge(p, c, lab, i) for p, c, ft, lab, i in gs if ft]
    else:
        ft = {n: cm.feedthrough for n, cm in system.components.items()}
        order, delayed = stepping_order(names, gs, sc.order, ft)
        for e in delayed:
            if e.before == e.after:
                warnings.append(f"connection '{e.label}' loops a feedthrough component onto itself: it carries one macro step of delay")
            elif sc.order:
                warnings.append(f"the explicit order steps '{e.after}' before '{e.before}': connection '{e.label}' carries one macro step of delay")
            else:
                warnings.append(f"algebraic loop between feedthrough components: connection '{e.label}' now carries one macro step of delay")
    init, loops = init_order(names, ini)
    for e in loops:
        warnings.append(f"algebraic loop at initialisation: '{e.after}' is initialised before '{e.before}' (connection '{e.label}' uses its start value)")
    return Plan(conns, order, init, delayed, warnings)


# --------------------------------------------------------------------------------------------
# the layout of the signal vector


@dataclass
class Layout:
    """Where every value lives in the one float vector ``sig``.

    Per component: its numeric outputs (``out``), for non-feedthrough components a second copy
    (``next``, committed after the macro step), its connected inputs (``in``), and the recorded
    Real variables that are neither (``extra``). Within each, Real first, then Integer, Boolean:
    one contiguous fmi2SetReal/fmi2GetReal buffer per component.
    """

    slot: dict[tuple[str, str, str], int]  # (component, FMU variable, kind) -> index in sig
    size: int
    parts: dict[str, tuple]  # component -> (outs, lo, hi, nlo, nhi, ins, ilo)
    extra: dict[str, list[Var]]  # component -> recorded variables read after its step
    src_of: dict[tuple[str, str], tuple[str, Var]]  # (consumer, input) -> (producer, output)
    columns: list[str]  # results.csv columns: time, then the recorded variables
    rec_idx: list[int]  # slot of each column after time that lives in sig
    slow: list[tuple[str, str, Var]]  # (column, component, Var): read with a typed get per row


# Real first, then each other type contiguous: one buffer per type and component
_RANK = {"Real": 0, "Integer": 1, "Boolean": 2, "Float32": 3, "Int8": 4, "UInt8": 5, "Int16": 6, "UInt16": 7, "Int32": 8,
         "UInt32": 9, "Int64": 10, "UInt64": 11}


def make_layout(system: System, plan: Plan) -> Layout:
    sc = system.scenario
    slot: dict[tuple[str, str, str], int] = {}
    connected_in: dict[str, list[Var]] = {name: [] for name in sc.components}
    src_of: dict[tuple[str, str], tuple[str, Var]] = {}
    for _c, cs, vs, cd, vd in plan.conns:
        connected_in[cd.name].append(vd)
        src_of[(cd.name, vd.name)] = (cs.name, vs)
    for name in connected_in:  # Real inputs first (one contiguous fmi2SetReal buffer), then Integer, Boolean
        connected_in[name].sort(key=lambda v: _RANK[group(v.type)])
    n = 0
    parts = {}
    for name, cm in system.components.items():
        outs = sorted((v for v in cm.by_causality("output") if v.type in NUMERIC), key=lambda v: _RANK[group(v.type)])
        lo = n
        for v in outs:
            slot[(name, v.name, "out")] = n
            n += 1
        hi = nlo = n
        if not cm.feedthrough:
            for v in outs:
                slot[(name, v.name, "next")] = n
                n += 1
        nhi = ilo = n
        for v in connected_in[name]:
            slot[(name, v.name, "in")] = n
            n += 1
        parts[name] = (outs, lo, hi, nlo, nhi, connected_in[name], ilo)
    resolved = [(col, *system.var(col)) for col in record_list(system, plan)]
    extra: dict[str, list[Var]] = {name: [] for name in sc.components}
    for _col, cm, v in resolved:  # recorded Real variables not in sig yet get "extra" slots
        if group(v.type) == "Real" and not any((cm.name, v.name, kind) in slot for kind in ("out", "in")) and v not in extra[cm.name]:
            extra[cm.name].append(v)
    for name in sc.components:
        for v in extra[name]:
            slot[(name, v.name, "extra")] = n
            n += 1
    columns, rec_idx, slow = ["time"], [], []
    for col, cm, v in resolved:
        kinds = [kind for kind in ("out", "in", "extra") if (cm.name, v.name, kind) in slot]
        if kinds:
            rec_idx.append(slot[(cm.name, v.name, kinds[0])])
            columns.append(col)
        else:  # a non-Real variable that is neither a numeric output nor a connected input
            slow.append((col, cm.name, v))
    columns += [col for col, _, _ in slow]
    return Layout(slot, max(n, 1), parts, extra, src_of, columns, rec_idx, slow)


def record_list(system: System, plan: Plan) -> list[str]:
    """Canonical column names: record variables (default all Real outputs), extras, fault inputs, metric/plot variables."""
    sc = system.scenario
    names: list[str] = []
    if sc.record.variables is None:
        for name, cm in system.components.items():
            names += [f"{name}.{v.role}" for v in cm.by_causality("output") if v.type in NUMERIC]
    else:
        names += [system.column(x) for x in sc.record.variables]
    names += [system.column(x) for x in sc.record.add]
    for f in sc.faults:
        names.append(system.column(f.dst))
        for _c, cs, vs, cd, vd in plan.conns:
            if cd.name == f.dst.component and vd is system.var(f.dst)[1]:
                names.append(f"{cs.name}.{vs.role}")
    names += [system.column(x) for x in sc.metrics.variables()]
    for p in sc.plots:
        for panel in p.panels:
            names += [system.column(x) for x in panel]
        names += [system.column(x) for x in p.true_values]
    return list(dict.fromkeys(names))  # first occurrence of each, in order


BYTES_PER_VALUE = 19  # a shortest round-trip double and its comma, as measured on the paper's runs


@dataclass
class OutputEstimate:
    rows: int
    columns: int

    @property
    def bytes(self) -> int:
        return self.rows * self.columns * BYTES_PER_VALUE

    def __str__(self) -> str:
        return f"results.csv will be about {self.bytes / 1e6:,.0f} MB ({self.rows:,} rows x {self.columns} columns)"


def expected_output(system: System, plan: Plan) -> OutputEstimate:
    """The size of a complete run's results.csv, from the scenario and the layout alone."""
    sc = system.scenario
    every = 1 if sc.record.interval is None else int(round(sc.record.interval / sc.step))
    rows = (sc.n_steps - 1) // every + 2  # the recorded macro steps and the final row
    return OutputEstimate(rows, len(make_layout(system, plan).columns))
