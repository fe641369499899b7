"""The algorithm: fixed macro step on an integer index, Gauss-Seidel or Jacobi coupling, the one
FMI call sequence and its status handling.

Every component is an FMI 2.0 CS instance (:class:`~uavcosim.fmi.instance.Instance`); the hot
loop calls the FMI entry points directly (``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``) with
value-reference arrays and ctypes buffers prepared once by :func:`bind`. All values live in one
numpy vector ``sig`` (see :class:`~uavcosim.engine.plan.Layout`); each component's output and
input buffers are ctypes views into it, so a connection is a numpy copy ``sig[dst] = sig[src]``
and a recorded row is ``sig[record_index]``.

Semantics (see docs/scenario-format.md, "Coupling and delays"):

* t_k = t0 + k*h from the integer k, never accumulated, except t_N = stop_time exactly; each
  call is ``doStep(t_k, H)`` with H = n*h (n the component's ratio) when t_k + H == t_{k+n} in
  floating point, else H = t_{k+n} - t_k (for t0 >= 0 exact, Sterbenz, so t_k + H == t_{k+n}):
  the last step of every component ends exactly at stop_time and each step starts where the
  previous one ended (the FMI convention), while an FMU sees the nominal step wherever that
  lands exactly (its messages, its own fixed-step checks). A constant h would end the last
  step at 10.000000000000002 for a 10 s run at 5 ms, which an FMU that refuses to step past
  its stop time (OpenModelica 1.20) answers with fmi2Error;
* non-feedthrough components (state outputs) write their outputs into a *next* buffer that is
  committed when the macro step is over: consumers always read their value at t_k;
* Gauss-Seidel: feedthrough producers step before their consumers (fresh value); Jacobi: all read
  the values at the start of the macro step, then all step;
* a component with step n*h is called every n-th macro step with ``doStep(t_k, H)`` as above.

Row k of the results holds, at t_k: the inputs as set at step k, the outputs of non-feedthrough
components at t_k, and the outputs feedthrough components computed at step k (held over
[t_k, t_k+h)). The last row, at t_stop, holds the state outputs at t_stop and the other values
as last set.
"""
from __future__ import annotations

import ctypes
import time as _time

import numpy as np

from ..errors import RunError
from ..fmi.instance import Instance
from ..fmi.variable_types import INTEGER_RANGES, declared_range, kind
from ..interrupts import STOP, Interrupted
from ..system import System
from .manipulators import Manipulators
from .plan import Layout, Plan, group


class Slot:
    """One component as the hot loop sees it: its FMI entry points, buffers and wiring."""

    __slots__ = (
        "name", "inst", "ratio", "H", "ft", "c", "get_real", "b_set", "b_get", "b_step", "cv",
        "in_vr", "in_buf", "n_in", "n_in_real", "in_vars", "in_src", "in_dst", "faulted",
        "out_vr", "out_buf", "n_out", "out_lo", "out_hi", "next_lo", "next_hi",
        "extra_vr", "extra_buf", "n_extra", "io_in", "io_out", "n_in_c", "n_out_c", "n_extra_c", "H_c",
    )


class LoopState:
    """What the loop leaves behind, also when an FMU error ends it: macro steps done, loop start."""

    __slots__ = ("k_done", "loop_t0")

    def __init__(self):
        self.k_done = 0
        self.loop_t0: float | None = None


def bind(system: System, layout: Layout, insts: dict[str, Instance], manipulators: Manipulators) -> tuple[dict[str, Slot], np.ndarray]:
    """Allocate ``sig`` and one :class:`Slot` per component, its buffers viewing into ``sig``."""
    sig = np.zeros(layout.size)
    base_addr = sig.ctypes.data

    def view(lo: int, count: int):
        return (ctypes.c_double * max(count, 1)).from_address(base_addr + 8 * lo)

    slots: dict[str, Slot] = {}
    for name, cm in system.components.items():
        outs, lo, hi, nlo, nhi, ins, ilo = layout.parts[name]
        inst = insts[name]
        cp = Slot()
        cp.name, cp.inst, cp.ratio, cp.H, cp.ft = name, inst, cm.ratio, cm.ratio * system.scenario.step, cm.feedthrough
        cp.c, cp.get_real = inst.c, inst.raw_get_real
        cp.b_set, cp.b_get, cp.b_step, cp.cv = inst.bare_set_real, inst.bare_get_real, inst.bare_do_step, inst.c_obj
        cp.H_c = ctypes.c_double(cp.H)
        routs = [v for v in outs if group(v.type) == "Real"]
        rins = [v for v in ins if group(v.type) == "Real"]
        olo = lo if cm.feedthrough else nlo
        cp.n_out, cp.out_vr, cp.out_buf = len(routs), _vrs(routs), view(olo, len(routs))
        cp.out_lo, cp.out_hi, cp.next_lo, cp.next_hi = lo, hi, nlo, nhi
        cp.n_in, cp.n_in_real, cp.in_vr, cp.in_buf = len(ins), len(rins), _vrs(rins), view(ilo, len(rins))
        cp.io_out = _io_buffers(inst, outs, olo, "get")
        cp.io_in = _io_buffers(inst, ins, ilo, "set")
        _wire_inputs(cp, name, cm.ratio, ins, layout, manipulators)
        ex = layout.extra[name]
        cp.n_extra, cp.extra_vr = len(ex), _vrs(ex)
        cp.extra_buf = view(layout.slot[(name, ex[0].name, "extra")] if ex else 0, len(ex))
        cp.n_in_c, cp.n_out_c, cp.n_extra_c = ctypes.c_size_t(cp.n_in_real), ctypes.c_size_t(cp.n_out), ctypes.c_size_t(cp.n_extra)
        slots[name] = cp
    return slots, sig


def _vrs(variables) -> ctypes.Array:
    return (ctypes.c_uint * max(1, len(variables)))(*[v.vr for v in variables])


def _io_buffers(inst: Instance, variables, base: int, direction: str) -> list[tuple]:
    """The non-Real buffers of a component, chosen once here: an FMI 3.0 instance has one per type
    (``typed_buffers``), an FMI 2.0 one an Integer and a Boolean buffer."""
    typed = getattr(inst, "typed_buffers", None)
    if typed is not None:
        return typed(variables, base, direction)
    names = ("fmi2GetInteger", "fmi2GetBoolean") if direction == "get" else ("fmi2SetInteger", "fmi2SetBoolean")
    return _int_buffers(inst, variables, base, *names)


def _int_buffers(inst: Instance, variables, base: int, int_fn: str, bool_fn: str) -> list[tuple]:
    """Integer/Boolean variables: their own c_int buffers, copied to/from their slots in sig:
    (function, vrs, count, buffer, numpy view of buffer, slot lo, slot hi) per group."""
    out = []
    for grp, fn in (("Integer", int_fn), ("Boolean", bool_fn)):
        idx = [i for i, v in enumerate(variables) if group(v.type) == grp]
        if idx:
            buf = (ctypes.c_int * len(idx))()
            out.append((inst.bare(fn), (ctypes.c_uint * len(idx))(*[variables[i].vr for i in idx]), ctypes.c_size_t(len(idx)),
                        buf, np.ctypeslib.as_array(buf), base + idx[0], base + idx[-1] + 1))
    return out


def _wire_inputs(cp: Slot, name: str, ratio: int, ins, layout: Layout, manipulators: Manipulators) -> None:
    src, dst, faulted = [], [], []
    for v in ins:
        sname, sv = layout.src_of[(name, v.name)]
        s, d = layout.slot[(sname, sv.name, "out")], layout.slot[(name, v.name, "in")]
        src.append(s)
        dst.append(d)
        apply = manipulators.on(name, v, ratio)
        if apply is None:
            apply = _range_guard(sname, sv, name, v)
        if apply is not None:  # faults (Real inputs) and range guards (integer inputs) never meet
            faulted.append((d, s, apply))
    cp.in_vars = list(ins)
    cp.in_src = np.array(src, dtype=np.intp)
    cp.in_dst = np.array(dst, dtype=np.intp)
    cp.faulted = faulted


def _range_guard(src_name: str, sv, dst_name: str, dv):
    """For an integer connection whose source range does not fit the destination's (e.g. FMI 3.0
    UInt32 -> FMI 2.0 Integer): a transform that passes each value and fails the run on one out of
    range (instead of letting the C conversion wrap it). None when every source value fits."""
    if kind(sv.type) != "integer" or kind(dv.type) != "integer":
        return None
    slo, shi = declared_range(sv.type, getattr(sv, "min", None), getattr(sv, "max", None))
    dlo, dhi = INTEGER_RANGES[dv.type]
    if dlo <= slo and shi <= dhi:
        return None
    label = f"{src_name}.{sv.role} -> {dst_name}.{dv.role}"

    def guard(k, t, value):
        if dlo <= value <= dhi:
            return value
        raise RunError(f"connection '{label}': value {value:.17g} at t = {t:.9g} s is outside the range of "
                       f"{dst_name}.{dv.role} ({dv.type}: [{dlo}, {dhi}]); it cannot be passed on without wrapping")

    return guard


# --------------------------------------------------------------------------------------------
# pieces of the call sequence


def transfer(cp: Slot, sig: np.ndarray, k: int, t: float) -> None:
    """Connections into ``cp``: copy the producers' values, then apply the faults on them."""
    sig[cp.in_dst] = sig[cp.in_src]
    for j, src, apply in cp.faulted:
        sig[j] = apply(k, t, sig.item(src))


def set_io(cp: Slot, sig: np.ndarray, t: float) -> None:
    """Integer/Boolean inputs: slots in sig -> c_int buffers -> fmi2SetInteger/fmi2SetBoolean."""
    for fn, vr, n, buf, arr, lo, hi in cp.io_in:
        arr[:] = sig[lo:hi]
        code = fn(cp.cv, vr, n, buf)
        if code > 1:
            raise cp.inst.fail("fmi2SetInteger/fmi2SetBoolean (inputs)", code, t)


def get_io(cp: Slot, sig: np.ndarray, t: float) -> None:
    """Integer/Boolean outputs: fmi2GetInteger/fmi2GetBoolean -> c_int buffers -> slots in sig."""
    for fn, vr, n, buf, arr, lo, hi in cp.io_out:
        code = fn(cp.cv, vr, n, buf)
        if code > 1:
            raise cp.inst.fail("fmi2GetInteger/fmi2GetBoolean (outputs)", code, t)
        sig[lo:hi] = arr


def initialise(system: System, plan: Plan, insts: dict[str, Instance], slots: dict[str, Slot], layout: Layout,
               sig: np.ndarray, t0: float, tf: float) -> None:
    """setupExperiment, start values, initialisation mode in the plan's init order; afterwards
    ``sig`` holds every output and connected input at t0."""
    sc = system.scenario
    for inst in insts.values():
        inst.phase = "setupExperiment"
        inst.call("fmi2SetupExperiment", lambda inst=inst: inst.fmu.setupExperiment(tolerance=sc.tolerance, startTime=t0, stopTime=tf))
    # start values before initialisation (Instantiated state: allowed for parameters, inputs, initial exact/approx)
    for name, spec in sc.components.items():
        inst, cm = insts[name], system.components[name]
        inst.phase = "setting start values"
        for var, value in spec.start_values().items():
            inst.set_value(cm.lookup(var), value)
    for inst in insts.values():
        inst.phase = "fmi2EnterInitializationMode"
        inst.call("fmi2EnterInitializationMode", inst.fmu.enterInitializationMode)
    producer = {i: comp for (comp, _v, kind), i in layout.slot.items() if kind == "out"}
    done: set[str] = set()
    for name in plan.init_order:
        cp, inst = slots[name], insts[name]
        inst.phase = "initialisation"
        # connected inputs from already-initialised producers; the others keep their start
        # values (read back, so that the buffers and the first recorded row hold them)
        for v, s_, d in zip(cp.in_vars, cp.in_src, cp.in_dst):
            if producer[int(s_)] in done:
                sig[d] = sig[s_]
                value = float(sig[d]) if kind(v.type) == "float" else (bool(sig[d]) if v.type == "Boolean" else int(sig[d]))
                inst.set_value(v, value)
            else:
                sig[d] = float(inst.get_value(v))
        inst.call("fmi2ExitInitializationMode", inst.fmu.exitInitializationMode)
        inst.phase = "after initialisation"
        if cp.n_out:
            inst.check(cp.get_real(cp.c, cp.out_vr, cp.n_out, cp.out_buf), "fmi2GetReal (outputs after initialisation)", t0)
        if cp.io_out:
            get_io(cp, sig, t0)
        if not cp.ft:
            sig[cp.out_lo:cp.out_hi] = sig[cp.next_lo:cp.next_hi]
        if cp.n_extra:
            inst.check(cp.get_real(cp.c, cp.extra_vr, cp.n_extra, cp.extra_buf), "fmi2GetReal (recorded variables)", t0)
        done.add(name)


def record_row(recorder, sig: np.ndarray, rec_idx: np.ndarray, slow_rec: list, t: float) -> None:
    """One row (the final one; the loop inlines the same for speed)."""
    nb = recorder.nb
    recorder.tcol[nb] = t
    np.take(sig, rec_idx, out=recorder.rows[nb])
    for j, (inst, v) in slow_rec:
        recorder.batch[nb, j] = float(inst.get_value(v))
    recorder.nb = nb + 1


def run_loop(order: list[Slot], sig: np.ndarray, *, t0: float, h: float, n_steps: int, t_stop: float, jacobi: bool,
             recorder, rec_idx: np.ndarray, slow_rec: list, rec_every: int, progress, state: LoopState,
             k_start: int = 0, save_k: int = -1, on_save=None, tick_k: int = -1, on_tick=None) -> str | None:
    """The macro steps k_start .. n_steps-1 (t_{n_steps} = ``t_stop``): the one FMI call sequence. Returns the divergence message
    (None if none); FMU errors raise RunError, with ``state.k_done`` the steps completed; a signal
    (:data:`uavcosim.interrupts.STOP`, set by the handler) raises Interrupted after the step it came in.
    At step ``save_k`` (before anything of it happens) ``on_save(k)`` writes a checkpoint and
    returns the next index to save at (-1: none): one integer comparison per step. The same for
    ``tick_k``/``on_tick`` (:class:`~uavcosim.engine.ticks.Ticks`: pacing, telemetry), called once
    row k is recorded, with the signal vector holding that row.

    One function on purpose, and longer than the others: it runs 6000 x 4 times per paper run,
    so everything is a local, nothing is a call that need not be, and each FMI status is handled
    inline (0 OK; 1 fmi2Warning counted on the instance and reported after the run; > 1 raises).
    Profiling (:class:`~uavcosim.engine.observers.Profiler`) wraps the FMI functions in the slots
    and runs this same loop."""
    commits = [(cp.ratio, cp.out_lo, cp.out_hi, cp.next_lo, cp.next_hi) for cp in order if not cp.ft]
    CH = recorder.CHECK_ROWS
    rows, tcol, batch = recorder.rows, recorder.tcol, recorder.batch
    prog_every = max(1, n_steps // 200)
    take = np.take
    t_c = ctypes.c_double(0.0)
    ONE = ctypes.c_int(1)  # noSetFMUStatePriorToCurrentPoint
    h_c = ctypes.c_double(h)  # t_{k+1} - t_k, shared by the components stepping every macro step
    for cp in order:
        if cp.ratio == 1:
            cp.H_c = h_c
    last = n_steps - 1
    state.k_done = k_start
    stop = STOP
    state.loop_t0 = _time.perf_counter()
    for k in range(k_start, n_steps):
        if k == save_k:
            save_k = on_save(k)
        t = t0 + k * h
        t_next = t0 + (k + 1) * h if k < last else t_stop
        h_c.value = h if t + h == t_next else t_next - t  # the FMU's t + h lands on t_next exactly
        if jacobi:
            for cp in order:
                if cp.n_in and k % cp.ratio == 0:
                    transfer(cp, sig, k, t)
        for cp in order:
            if cp.ratio > 1:
                if k % cp.ratio:
                    continue
                t_next = t0 + (k + cp.ratio) * h if k + cp.ratio < n_steps else t_stop
                cp.H_c.value = cp.H if t + cp.H == t_next else t_next - t
            if cp.n_in:
                if not jacobi:
                    sig[cp.in_dst] = sig[cp.in_src]
                    for j, src, apply in cp.faulted:
                        sig[j] = apply(k, t, sig.item(src))
                if cp.n_in_real:
                    code = cp.b_set(cp.cv, cp.in_vr, cp.n_in_c, cp.in_buf)
                    if code:
                        if code > 1:
                            raise cp.inst.fail("fmi2SetReal (inputs)", code, t)
                        cp.inst.warn_calls += 1
                if cp.io_in:
                    set_io(cp, sig, t)
            t_c.value = t
            code = cp.b_step(cp.cv, t_c, cp.H_c, ONE)
            if code:
                if code > 1:
                    raise cp.inst.fail(f"fmi2DoStep(t = {t:.9g}, h = {cp.H_c.value:g})", code, t)
                cp.inst.warn_calls += 1
            if cp.n_out:
                code = cp.b_get(cp.cv, cp.out_vr, cp.n_out_c, cp.out_buf)
                if code:
                    if code > 1:
                        raise cp.inst.fail("fmi2GetReal (outputs)", code, t + cp.H_c.value)
                    cp.inst.warn_calls += 1
            if cp.io_out:
                get_io(cp, sig, t + cp.H_c.value)
            if cp.n_extra:
                code = cp.b_get(cp.cv, cp.extra_vr, cp.n_extra_c, cp.extra_buf)
                if code:
                    if code > 1:
                        raise cp.inst.fail("fmi2GetReal (recorded variables)", code, t + cp.H_c.value)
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
                    return bad
                if nb == recorder.size:
                    recorder.flush()
        if k == tick_k:
            tick_k = on_tick(k, t)
        for ratio, lo, hi, nlo, nhi in commits:
            if ratio == 1 or (k + 1) % ratio == 0:
                sig[lo:hi] = sig[nlo:nhi]
        state.k_done = k + 1
        if stop.signum:
            raise Interrupted(stop.signum, f"at t = {t + h_c.value:.9g} s, after {k + 1} macro steps")
        if progress is not None and k % prog_every == 0:
            progress(k, n_steps)
    return None
