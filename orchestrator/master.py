"""The co-simulation master: fixed macro step on an integer index, Gauss-Seidel or Jacobi coupling.

Every component is an ``fmpy.fmi2.FMU2Slave``; the hot loop calls the FMI entry points directly
(``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``) with value-reference arrays and ctypes buffers
prepared once. All Real signals live in one numpy vector ``sig``; each component's output and
input buffers are ctypes views into it, so a connection is a numpy copy ``sig[dst] = sig[src]``
and a recorded row is ``sig[record_index]``.

Semantics (see docs/scenario-format.md, "Coupling and delays"):

* t_k = t0 + k*h from the integer k, never accumulated;
* non-feedthrough components (state outputs) write their outputs into a *next* buffer that is
  committed when the macro step is over: consumers always read their value at t_k;
* Gauss-Seidel: feedthrough producers step before their consumers (fresh value); Jacobi: all read
  the values at the start of the macro step, then all step;
* a component with step n*h is called every n-th macro step with ``doStep(t_k, n*h)``.

Row k of the results holds, at t_k: the inputs as set at step k, the outputs of non-feedthrough
components at t_k, and the outputs feedthrough components computed at step k (held over
[t_k, t_k+h)). The last row, at t_stop, holds the state outputs at t_stop and the other values
as last set.
"""
from __future__ import annotations

import ctypes
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import faults as _faults
from .errors import RunError
from .results import FAULT_EVENTS_CSV, RESULTS_CSV, open_writer, write_fault_events
from .system import Instance, System, Var


# --------------------------------------------------------------------------------------------
# ordering (pure functions)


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


NUMERIC = ("Real", "Integer", "Enumeration", "Boolean")


def _group(type_: str) -> str:
    """Real | Integer (Integer and Enumeration travel as fmi2Integer) | Boolean."""
    return "Integer" if type_ in ("Integer", "Enumeration") else type_


def time_at(t0: float, h: float, k: int) -> float:
    """The k-th communication point (computed, never accumulated)."""
    return t0 + k * h


# --------------------------------------------------------------------------------------------
# run description


@dataclass
class RunResult:
    status: str  # complete | failed | diverged
    message: str
    columns: list[str]
    data: np.ndarray
    wall_time: float
    steps_done: int
    n_steps: int
    t_end: float
    order: list[str]
    init_order: list[str]
    delayed: list[str]
    fault_events: list[dict[str, Any]]
    warnings: list[str] = field(default_factory=list)
    profile: dict[str, Any] | None = None
    loop_time: float = 0.0  # wall time of the stepping loop alone (no loading, initialisation, writing the tail)

    @property
    def simulated_time(self) -> float:
        return self.t_end - (self.data[0, 0] if len(self.data) else self.t_end)

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


class _Comp:
    """Runtime state of one component in the hot loop."""

    __slots__ = (
        "name", "inst", "cm", "ratio", "H", "ft", "c", "set_real", "get_real", "do_step",
        "in_vr", "in_buf", "n_in", "in_src", "in_dst", "faulted", "out_vr", "out_buf", "n_out",
        "out_lo", "out_hi", "next_lo", "next_hi", "extra_vr", "extra_buf", "n_extra", "slow",
        "fmu_time", "calls", "n_in_real", "io_in", "io_out", "in_vars", "b_set", "b_get", "b_step", "cv", "n_in_c", "n_out_c", "n_extra_c", "H_c",
    )


class _Recorder:
    """Recorded rows between flushes: a preallocated batch, checked for divergence every few rows
    and handed to the writer (and kept for the metrics) when full or at the end."""

    def __init__(self, columns: list[str], n_recorded: int, rows: int, bound: float, writer):
        self.columns = columns
        self.batch = np.empty((rows, len(columns)))
        self.rows = [self.batch[i, 1:1 + n_recorded] for i in range(rows)]  # preallocated row views
        self.tcol = self.batch[:, 0]
        self.size = rows
        self.bound = bound
        self.writer = writer
        self.blocks: list[np.ndarray] = []
        self.nb = 0  # rows filled
        self.checked = 0  # rows already checked for divergence
        self.bad_t: float | None = None

    def check(self) -> str | None:
        """Divergence check of the unchecked rows; on a hit, drop the rows after it."""
        nb, lo = self.nb, self.checked
        self.checked = nb
        if nb <= lo:
            return None
        blk = self.batch[lo:nb, 1:]
        ok = np.abs(blk) <= self.bound  # False for nan too
        if ok.all():
            return None
        i, j = np.argwhere(~ok)[0]
        self.nb = self.checked = lo + int(i) + 1
        self.bad_t = float(self.tcol[lo + i])
        return f"'{self.columns[j + 1]}' = {float(blk[i, j])!r} at t = {self.bad_t:.9g} s (bound {self.bound:g})"

    def flush(self) -> None:
        if self.nb:
            blk = self.batch[:self.nb].copy()
            self.blocks.append(blk)
            if self.writer is not None:
                self.writer.write_block(blk)
        self.nb = self.checked = 0

    def check_and_flush(self) -> str | None:
        bad = self.check()
        self.flush()
        return bad

    def data(self) -> np.ndarray:
        return np.vstack(self.blocks) if self.blocks else np.zeros((0, max(1, len(self.columns))))


class Master:
    """Runs a :class:`~uavcosim.system.System` (a scenario checked against its FMUs)."""

    FLUSH_ROWS = 500  # rows per write to results.csv
    CHECK_ROWS = 25  # rows per divergence check (a multiple divides FLUSH_ROWS)

    def __init__(
        self,
        system: System,
        out_dir: Path | str | None = None,
        *,
        profile: bool = False,
        progress: Callable[[int, int], None] | None = None,
        warn: Callable[[str], None] | None = None,
        logging_on: bool = True,
        background_writer: bool | None = None,
    ):
        self.system = system
        self.sc = system.scenario
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.profile = profile
        self.progress = progress
        self.warn_cb = warn
        self.logging_on = logging_on
        self.background_writer = background_writer  # None: a forked writer process where possible
        self.warnings: list[str] = []
        self._plan()

    # -- planning (no FMU needed)

    def _warn(self, msg: str) -> None:
        self.warnings.append(msg)
        if self.warn_cb is not None:
            self.warn_cb(msg)

    def _plan(self) -> None:
        sys_, sc = self.system, self.sc
        names = list(sc.components)
        self.conns = []  # (Connection, src ComponentModel, src Var, dst ComponentModel, dst Var)
        for c in sc.connections:
            cs, vs = sys_.var(c.src)
            cd, vd = sys_.var(c.dst)
            if vs.type not in NUMERIC or vd.type not in NUMERIC or _group(vs.type) != _group(vd.type):
                raise RunError(f"{sc.where('connections', c.index)}: '{c}' connects {vs.type} to {vd.type}; the master connects Real, Integer/Enumeration and Boolean variables of the same kind")
            self.conns.append((c, cs, vs, cd, vd))
        gs = [(cs.name, cd.name, cs.feedthrough, c.text.strip(), c.index) for c, cs, vs, cd, vd in self.conns]
        ini = [(cs.name, cd.name, cd.feedthrough, c.text.strip(), c.index) for c, cs, vs, cd, vd in self.conns]
        if sc.coupling == "jacobi":
            self.order = list(sc.order or names)
            # every connection from a feedthrough producer carries one macro step of delay
            self.delayed = [Edge(p, c, lab, i) for p, c, ft, lab, i in gs if ft]
        else:
            ft = {n: cm.feedthrough for n, cm in sys_.components.items()}
            self.order, self.delayed = stepping_order(names, gs, sc.order, ft)
            for e in self.delayed:
                if e.before == e.after:
                    self._warn(f"connection '{e.label}' loops a feedthrough component onto itself: it carries one macro step of delay")
                elif sc.order:
                    self._warn(f"the explicit order steps '{e.after}' before '{e.before}': connection '{e.label}' carries one macro step of delay")
                else:
                    self._warn(f"algebraic loop between feedthrough components: connection '{e.label}' now carries one macro step of delay")
        self.init_order, loops = init_order(names, ini)
        for e in loops:
            self._warn(f"algebraic loop at initialisation: '{e.after}' is initialised before '{e.before}' (connection '{e.label}' uses its start value)")

    # -- the run

    def run(self) -> RunResult:
        sc = self.sc
        t0, h, N = sc.start_time, sc.step, sc.n_steps
        tf = time_at(t0, h, N)
        insts: dict[str, Instance] = {}
        writer = None
        status, message = "complete", ""
        k_done = 0
        fault_objs: list[_faults.Fault] = []
        wall0 = _time.perf_counter()
        columns: list[str] = []
        prof = None
        loop_time = 0.0
        self._loop_t0 = None
        self._recorder: _Recorder | None = None
        reraise: BaseException | None = None
        try:
            if self.out_dir is not None:  # before any FMU is loaded: the writer may fork
                self.out_dir.mkdir(parents=True, exist_ok=True)
                writer = open_writer(self.out_dir / RESULTS_CSV, self.background_writer)
            for name in sc.components:
                insts[name] = Instance(self.system.components[name], self.logging_on)
            comps, sig, rec_idx, columns, slow_rec, fault_objs = self._build(insts)
            self.sig = sig
            if writer is not None:
                writer.start(columns)
            self._initialise(insts, comps, sig, t0, tf)

            rec_every = 1 if sc.record.interval is None else int(round(sc.record.interval / h))
            CH = self.CHECK_ROWS
            recorder = self._recorder = _Recorder(columns, len(rec_idx), self.FLUSH_ROWS, sc.divergence_bound, writer)
            rows, tcol, batch = recorder.rows, recorder.tcol, recorder.batch
            order = [comps[n] for n in self.order]
            commits = [(cp.ratio, cp.out_lo, cp.out_hi, cp.next_lo, cp.next_hi) for cp in comps.values() if not cp.ft]
            jacobi = sc.coupling == "jacobi"
            profile = self.profile
            progress = self.progress
            prog_every = max(1, N // 200)
            take = np.take
            t_c = self._t_c = ctypes.c_double(0.0)
            ONE = self._ONE = ctypes.c_int(1)  # noSetFMUStatePriorToCurrentPoint
            pc = _time.perf_counter
            loop_t0 = self._loop_t0 = pc()
            nb = 0
            bad = None
            for k in range(N):
                t = t0 + k * h
                if jacobi:
                    for cp in order:
                        if cp.n_in and k % cp.ratio == 0:
                            self._transfer(cp, sig, k, t)
                for cp in order:
                    if cp.ratio > 1 and k % cp.ratio:
                        continue
                    if profile:
                        self._step_profiled(cp, sig, k, t, not jacobi)
                        continue
                    if cp.n_in:
                        if not jacobi:
                            sig[cp.in_dst] = sig[cp.in_src]
                            for j, src, apply in cp.faulted:
                                sig[j] = apply(k, t, sig.item(src))
                        if cp.n_in_real:
                            code = cp.b_set(cp.cv, cp.in_vr, cp.n_in_c, cp.in_buf)
                            if code:  # 1 = fmi2Warning: counted, reported after the run
                                if code > 1:
                                    raise cp.inst.fail("fmi2SetReal (inputs)", code, t)
                                cp.inst.warn_calls += 1
                        if cp.io_in:
                            self._set_io(cp, sig, t)
                    t_c.value = t
                    code = cp.b_step(cp.cv, t_c, cp.H_c, ONE)
                    if code:  # 1 = fmi2Warning: counted, reported after the run
                        if code > 1:
                            raise cp.inst.fail(f"fmi2DoStep(t = {t:.9g}, h = {cp.H:g})", code, t)
                        cp.inst.warn_calls += 1
                    if cp.n_out:
                        code = cp.b_get(cp.cv, cp.out_vr, cp.n_out_c, cp.out_buf)
                        if code:  # 1 = fmi2Warning: counted, reported after the run
                            if code > 1:
                                raise cp.inst.fail("fmi2GetReal (outputs)", code, t + cp.H)
                            cp.inst.warn_calls += 1
                    if cp.io_out:
                        self._get_io(cp, sig, t + cp.H)
                    if cp.n_extra:
                        code = cp.b_get(cp.cv, cp.extra_vr, cp.n_extra_c, cp.extra_buf)
                        if code:  # 1 = fmi2Warning: counted, reported after the run
                            if code > 1:
                                raise cp.inst.fail("fmi2GetReal (recorded variables)", code, t + cp.H)
                            cp.inst.warn_calls += 1
                if k % rec_every == 0:
                    nb = recorder.nb
                    tcol[nb] = t
                    take(sig, rec_idx, out=rows[nb])
                    for j, (inst, v) in slow_rec:
                        batch[nb, j] = float(inst.get_value(v))
                    nb += 1
                    recorder.nb = nb
                    if nb - recorder.checked >= CH:
                        bad = recorder.check()
                        if bad:
                            break
                        if nb == recorder.size:
                            recorder.flush()
                for ratio, lo, hi, nlo, nhi in commits:
                    if ratio == 1 or (k + 1) % ratio == 0:
                        sig[lo:hi] = sig[nlo:nhi]
                k_done = k + 1
                if progress is not None and k % prog_every == 0:
                    progress(k, N)
            loop_time = pc() - loop_t0
            if bad is None:
                # final row at t_stop
                nb = recorder.nb
                tcol[nb] = tf
                take(sig, rec_idx, out=rows[nb])
                for j, (inst, v) in slow_rec:
                    batch[nb, j] = float(inst.get_value(v))
                recorder.nb = nb + 1
                bad = recorder.check_and_flush()
                if progress is not None:
                    progress(N, N)
            else:
                recorder.flush()
            if bad:
                status, message = "diverged", f"diverged: {bad}"
                k_done = int(round((recorder.bad_t - t0) / h))
            if profile:
                prof = self._profile_report(comps, loop_time, k_done)
        except (RunError, KeyboardInterrupt, Exception) as exc:
            # keep what was computed; an FMU error is a result ("failed"), anything else is re-raised
            if isinstance(exc, RunError):
                status, message = "failed", str(exc)
            else:
                status, message = "failed", f"interrupted: {type(exc).__name__}: {exc}"
                reraise = exc
            if self._loop_t0 is not None:
                loop_time = _time.perf_counter() - self._loop_t0
            if self._recorder is not None:
                bad = self._recorder.check_and_flush()
                if bad and reraise is None:  # the values had already left the bound before the FMU gave up
                    status, message = "diverged", f"diverged: {bad} (then: {exc})"
                    k_done = int(round((self._recorder.bad_t - t0) / h))
        finally:
            if writer is not None:
                writer.close()
            for inst in insts.values():
                if inst.warnings or inst.warn_calls:
                    last = next((m for m in reversed(inst.log) if m.startswith("[WARNING]")), "(no message)")
                    self._warn(f"component '{inst.name}': {inst.warn_calls} FMI call(s) returned fmi2Warning, "
                               f"{inst.warnings} warning message(s) logged; last: {last}")
                inst.terminate_and_free(terminate=status != "failed")
        events = sorted((e for f in fault_objs for e in f.log), key=lambda e: e["time"])
        if self.out_dir is not None:
            write_fault_events(self.out_dir / FAULT_EVENTS_CSV, events)
        if reraise is not None:
            raise reraise
        data = self._recorder.data() if self._recorder is not None else np.zeros((0, max(1, len(columns))))
        return RunResult(
            status=status, message=message, columns=columns, data=data, wall_time=_time.perf_counter() - wall0,
            steps_done=k_done, n_steps=N, t_end=time_at(t0, h, k_done), order=list(self.order),
            init_order=list(self.init_order), delayed=[e.label for e in self.delayed], fault_events=events,
            warnings=list(self.warnings), profile=prof, loop_time=loop_time,
        )

    # -- pieces

    def _transfer(self, cp: _Comp, sig: np.ndarray, k: int, t: float) -> None:
        sig[cp.in_dst] = sig[cp.in_src]
        for j, src, apply in cp.faulted:
            sig[j] = apply(k, t, sig.item(src))

    @staticmethod
    def _set_io(cp: _Comp, sig, t: float) -> None:
        """Integer/Boolean inputs: slots in sig -> c_int buffers -> fmi2SetInteger/fmi2SetBoolean."""
        for fn, vr, n, buf, arr, lo, hi in cp.io_in:
            arr[:] = sig[lo:hi]
            code = fn(cp.cv, vr, n, buf)
            if code > 1:
                raise cp.inst.fail("fmi2SetInteger/fmi2SetBoolean (inputs)", code, t)

    @staticmethod
    def _get_io(cp: _Comp, sig, t: float) -> None:
        """Integer/Boolean outputs: fmi2GetInteger/fmi2GetBoolean -> c_int buffers -> slots in sig."""
        for fn, vr, n, buf, arr, lo, hi in cp.io_out:
            code = fn(cp.cv, vr, n, buf)
            if code > 1:
                raise cp.inst.fail("fmi2GetInteger/fmi2GetBoolean (outputs)", code, t)
            sig[lo:hi] = arr

    def _step_profiled(self, cp: _Comp, sig, k, t, transfer: bool) -> None:
        pc = _time.perf_counter
        if cp.n_in:
            if transfer:
                self._transfer(cp, sig, k, t)
            a = pc()
            st = cp.b_set(cp.cv, cp.in_vr, cp.n_in_c, cp.in_buf) if cp.n_in_real else 0
            if cp.io_in:
                self._set_io(cp, sig, t)
            cp.fmu_time[0] += pc() - a
            if st > 1:
                raise cp.inst.fail("fmi2SetReal (inputs)", st, t)
        t_c = self._t_c
        a = pc()
        t_c.value = t
        st = cp.b_step(cp.cv, t_c, cp.H_c, self._ONE)
        cp.fmu_time[1] += pc() - a
        if st > 1:
            raise cp.inst.fail(f"fmi2DoStep(t = {t:.9g}, h = {cp.H:g})", st, t)
        if cp.n_out:
            a = pc()
            st = cp.b_get(cp.cv, cp.out_vr, cp.n_out_c, cp.out_buf)
            cp.fmu_time[2] += pc() - a
            if st > 1:
                raise cp.inst.fail("fmi2GetReal (outputs)", st, t + cp.H)
        if cp.io_out:
            a = pc()
            self._get_io(cp, sig, t + cp.H)
            cp.fmu_time[2] += pc() - a
        if cp.n_extra:
            a = pc()
            st = cp.b_get(cp.cv, cp.extra_vr, cp.n_extra_c, cp.extra_buf)
            cp.fmu_time[2] += pc() - a
            if st > 1:
                raise cp.inst.fail("fmi2GetReal (recorded variables)", st, t + cp.H)
        cp.calls += 1

    def _profile_report(self, comps: dict[str, _Comp], loop_time: float, steps: int) -> dict[str, Any]:
        per = {}
        fmu_total = 0.0
        for n, cp in comps.items():
            s, d, g = cp.fmu_time
            fmu_total += s + d + g
            per[n] = {"set_s": s, "do_step_s": d, "get_s": g, "calls": cp.calls,
                      "us_per_call": 1e6 * (s + d + g) / max(1, cp.calls)}
        overhead = loop_time - fmu_total
        return {
            "loop_s": loop_time, "fmu_s": fmu_total, "overhead_s": overhead, "steps": steps,
            "overhead_us_per_step": 1e6 * overhead / max(1, steps),
            "fmu_us_per_step": 1e6 * fmu_total / max(1, steps),
            "components": per,
            "note": "profiling adds two perf_counter calls per FMI call; overhead includes them",
        }

    def _build(self, insts: dict[str, Instance]):
        """Lay out the signal vector, buffers, value-reference arrays, faults and the record index."""
        sys_, sc = self.system, self.sc
        h = sc.step
        # slots: per component outputs (cur), next (non-ft), inputs (connected Real inputs)
        slot: dict[tuple[str, str, str], int] = {}  # (comp, fmu var, kind) -> index
        n = 0
        layout = {}
        connected_in: dict[str, list[Var]] = {name: [] for name in sc.components}
        src_of: dict[tuple[str, str], tuple[str, Var]] = {}
        rank = {"Real": 0, "Integer": 1, "Boolean": 2}
        for c, cs, vs, cd, vd in self.conns:
            connected_in[cd.name].append(vd)
            src_of[(cd.name, vd.name)] = (cs.name, vs)
        for name in connected_in:  # Real inputs first (one contiguous fmi2SetReal buffer), then Integer, Boolean
            connected_in[name].sort(key=lambda v: rank[_group(v.type)])
        for name, cm in sys_.components.items():
            outs = sorted((v for v in cm.by_causality("output") if v.type in NUMERIC), key=lambda v: rank[_group(v.type)])
            lo = n
            for v in outs:
                slot[(name, v.name, "out")] = n
                n += 1
            hi = n
            nlo = n
            if not cm.feedthrough:
                for v in outs:
                    slot[(name, v.name, "next")] = n
                    n += 1
            nhi = n
            ins = connected_in[name]
            ilo = n
            for v in ins:
                slot[(name, v.name, "in")] = n
                n += 1
            layout[name] = (outs, lo, hi, nlo, nhi, ins, ilo)
        # recorded variables: outputs and connected inputs are already in sig; others get
        # "extra" slots, contiguous per component, read after the component's step
        rec_names = self._record_list()
        extra: dict[str, list[Var]] = {name: [] for name in sc.components}
        resolved = []
        for col in rec_names:
            cm, v = sys_.var(col)
            resolved.append((col, cm, v))
            if v.type == "Real" and not any((cm.name, v.name, kind) in slot for kind in ("out", "in")):
                if v not in extra[cm.name]:
                    extra[cm.name].append(v)
        for name in sc.components:
            for v in extra[name]:
                slot[(name, v.name, "extra")] = n
                n += 1
        columns = ["time"]
        rec_idx: list[int] = []
        slow_cols: list[tuple[str, Instance, Var]] = []
        for col, cm, v in resolved:
            kinds = [kind for kind in ("out", "in", "extra") if (cm.name, v.name, kind) in slot]
            if not kinds:  # a non-Real variable that is neither a numeric output nor a connected input
                slow_cols.append((col, insts[cm.name], v))
                continue
            rec_idx.append(slot[(cm.name, v.name, kinds[0])])
            columns.append(col)
        slow_rec: list[tuple[int, tuple[Instance, Var]]] = []
        for col, inst, v in slow_cols:
            slow_rec.append((len(columns), (inst, v)))
            columns.append(col)
        sig = np.zeros(max(n, 1))
        base_addr = sig.ctypes.data

        def view(lo: int, count: int):
            return (ctypes.c_double * max(count, 1)).from_address(base_addr + 8 * lo)

        comps: dict[str, _Comp] = {}
        fault_objs: list[_faults.Fault] = []
        faults_by_input: dict[tuple[str, str], list] = {}
        for f in sc.faults:
            cd, vd = sys_.var(f.dst)
            faults_by_input.setdefault((cd.name, vd.name), []).append(f)
        for name, cm in sys_.components.items():
            outs, lo, hi, nlo, nhi, ins, ilo = layout[name]
            inst = insts[name]
            cp = _Comp()
            cp.name, cp.inst, cp.cm = name, inst, cm
            cp.ratio, cp.H, cp.ft = cm.ratio, cm.ratio * h, cm.feedthrough
            cp.c = inst.c
            cp.set_real, cp.get_real, cp.do_step = inst.raw_set_real, inst.raw_get_real, inst.raw_do_step
            cp.b_set, cp.b_get, cp.b_step, cp.cv = inst.bare_set_real, inst.bare_get_real, inst.bare_do_step, inst.c_obj
            cp.H_c = ctypes.c_double(cm.ratio * h)
            routs = [v for v in outs if v.type == "Real"]
            rins = [v for v in ins if v.type == "Real"]
            cp.n_out = len(routs)
            cp.out_vr = (ctypes.c_uint * max(1, len(routs)))(*[v.vr for v in routs])
            cp.out_lo, cp.out_hi, cp.next_lo, cp.next_hi = lo, hi, nlo, nhi
            olo = lo if cm.feedthrough else nlo
            cp.out_buf = view(olo, len(routs))
            cp.n_in = len(ins)
            cp.n_in_real = len(rins)
            cp.in_vr = (ctypes.c_uint * max(1, len(rins)))(*[v.vr for v in rins])
            cp.in_buf = view(ilo, len(rins))
            # Integer/Boolean variables: their own c_int buffers, copied to/from their slots in sig
            cp.io_out, cp.io_in = [], []
            for grp, getter, setter in (("Integer", "fmi2GetInteger", "fmi2SetInteger"), ("Boolean", "fmi2GetBoolean", "fmi2SetBoolean")):
                go = [i for i, v in enumerate(outs) if _group(v.type) == grp]
                if go:
                    buf = (ctypes.c_int * len(go))()
                    cp.io_out.append((inst.bare(getter), (ctypes.c_uint * len(go))(*[outs[i].vr for i in go]), ctypes.c_size_t(len(go)),
                                      buf, np.ctypeslib.as_array(buf), olo + go[0], olo + go[-1] + 1))
                gi = [i for i, v in enumerate(ins) if _group(v.type) == grp]
                if gi:
                    buf = (ctypes.c_int * len(gi))()
                    cp.io_in.append((inst.bare(setter), (ctypes.c_uint * len(gi))(*[ins[i].vr for i in gi]), ctypes.c_size_t(len(gi)),
                                     buf, np.ctypeslib.as_array(buf), ilo + gi[0], ilo + gi[-1] + 1))
            src, dst, faulted = [], [], []
            for v in ins:
                sname, sv = src_of[(name, v.name)]
                s = slot[(sname, sv.name, "out")]
                d = slot[(name, v.name, "in")]
                src.append(s)
                dst.append(d)
                fl = faults_by_input.get((name, v.name))
                if fl:
                    objs = [_faults.from_spec(f, sc.start_time, h, cm.ratio, target=f"{name}.{v.role}") for f in fl]
                    fault_objs += objs
                    faulted.append((d, s, objs[0].apply if len(objs) == 1 else _faults.FaultChain(objs).apply))
            cp.in_vars = list(ins)
            cp.in_src = np.array(src, dtype=np.intp)
            cp.in_dst = np.array(dst, dtype=np.intp)
            cp.faulted = faulted
            ex = extra[name]
            cp.n_extra = len(ex)
            cp.extra_vr = (ctypes.c_uint * max(1, len(ex)))(*[v.vr for v in ex])
            cp.extra_buf = view(slot[(name, ex[0].name, "extra")] if ex else 0, len(ex))
            cp.fmu_time = [0.0, 0.0, 0.0]
            cp.calls = 0
            cp.n_in_c, cp.n_out_c, cp.n_extra_c = ctypes.c_size_t(cp.n_in_real), ctypes.c_size_t(cp.n_out), ctypes.c_size_t(cp.n_extra)
            comps[name] = cp
        self._slot = slot
        self._producer = {i: comp for (comp, _v, kind), i in slot.items() if kind == "out"}
        return comps, sig, np.array(rec_idx, dtype=np.intp), columns, slow_rec, fault_objs

    def _record_list(self) -> list[str]:
        """Canonical column names: record variables (default all Real outputs), extras, fault inputs, metric/plot variables."""
        sys_, sc = self.system, self.sc
        names: list[str] = []
        if sc.record.variables is None:
            for name, cm in sys_.components.items():
                names += [f"{name}.{v.role}" for v in cm.by_causality("output") if v.type in NUMERIC]
        else:
            names += [sys_.column(x) for x in sc.record.variables]
        names += [sys_.column(x) for x in sc.record.add]
        for f in sc.faults:
            names.append(sys_.column(f.dst))
            for c, cs, vs, cd, vd in self.conns:
                if cd.name == f.dst.component and vd is sys_.var(f.dst)[1]:
                    names.append(f"{cs.name}.{vs.role}")
        names += [sys_.column(x) for x in sc.metrics.variables()]
        for p in sc.plots:
            for panel in p.panels:
                names += [sys_.column(x) for x in panel]
            names += [sys_.column(x) for x in p.true_values]
        seen, out = set(), []
        for x in names:
            if x not in seen:
                seen.add(x)
                out.append(x)
        return out

    def _initialise(self, insts: dict[str, Instance], comps: dict[str, _Comp], sig: np.ndarray, t0: float, tf: float) -> None:
        sc = self.sc
        for name, inst in insts.items():
            inst.phase = "setupExperiment"
            inst.call("fmi2SetupExperiment", lambda inst=inst: inst.fmu.setupExperiment(tolerance=sc.tolerance, startTime=t0, stopTime=tf))
        # start values before initialisation (Instantiated state: allowed for parameters, inputs, initial exact/approx)
        for name, spec in sc.components.items():
            inst = insts[name]
            inst.phase = "setting start values"
            cm = self.system.components[name]
            for var, value in spec.start_values().items():
                inst.set_value(cm.lookup(var), value)
        for name, inst in insts.items():
            inst.phase = "fmi2EnterInitializationMode"
            inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
        done: set[str] = set()
        for name in self.init_order:
            cp, inst = comps[name], insts[name]
            inst.phase = "initialisation"
            # connected inputs from already-initialised producers; the others keep their start
            # values (read back, so that the buffers and the first recorded row hold them)
            for v, s_, d in zip(cp.in_vars, cp.in_src, cp.in_dst):
                if self._producer_of_slot(int(s_)) in done:
                    sig[d] = sig[s_]
                    value = float(sig[d]) if v.type == "Real" else (bool(sig[d]) if v.type == "Boolean" else int(sig[d]))
                    inst.set_value(v, value)
                else:
                    sig[d] = float(inst.get_value(v))
            inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)
            inst.phase = "after initialisation"
            if cp.n_out:
                inst.check(cp.get_real(cp.c, cp.out_vr, cp.n_out, cp.out_buf), "fmi2GetReal (outputs after initialisation)", t0)
            if cp.io_out:
                self._get_io(cp, sig, t0)
            if not cp.ft:
                sig[cp.out_lo:cp.out_hi] = sig[cp.next_lo:cp.next_hi]
            if cp.n_extra:
                inst.check(cp.get_real(cp.c, cp.extra_vr, cp.n_extra, cp.extra_buf), "fmi2GetReal (recorded variables)", t0)
            done.add(name)

    def _producer_of_slot(self, s: int) -> str:
        return self._producer[s]


def run_system(system: System, out_dir: Path | str | None = None, **kw) -> RunResult:
    """Convenience: ``Master(system, out_dir, **kw).run()``."""
    return Master(system, out_dir, **kw).run()
