"""The execution: runs one checked system once, from loading the FMUs to freeing them.

It owns the parts: the :class:`~uavcosim.engine.plan.Plan` and
:class:`~uavcosim.engine.plan.Layout` (computed at construction, no FMU needed), the
:class:`~uavcosim.engine.manipulators.Manipulators` (faults), the observers (recorder, results
writer, progress, profiler) and the algorithm's loop. Whatever happens, what was computed is
kept and every instance is freed; an FMU error or a results file that could not be written makes
the run ``failed``, a value beyond the divergence bound ``diverged``. An FMU call in this process
that does not return (after a signal, or beyond ``step_timeout``) is the watchdog's
(engine/watchdog.py): it writes the outcome from its own thread (:meth:`Execution._abandon`) and
ends the process.
"""
from __future__ import annotations

import sys
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import interrupts
from ..errors import ComponentDiverged, RunError, Terminated
from ..fmi.instance import Instance, remove_extracted
from ..fmi.instance3 import Instance3
from ..fmi.isolated import isolated
from ..fmi.model_description import is_fmi3
from ..interrupts import Interrupted
from ..results import FAULT_EVENTS_CSV, RESULTS_CSV, open_writer, write_fault_events
from ..system import System
from . import algorithm
from .manipulators import Manipulators
from .observers import ColumnStore, Profiler, Recorder
from .plan import make_layout, make_plan, time_at
from .realtime import Pacer
from .ticks import PacingHook, Ticks
from .watchdog import Watchdog


@dataclass
class ExecutionResult:
    """A run's outcome. The recorded rows are ``data`` (in memory for a run without files; read
    back from results.csv on first use otherwise); ``column(name)`` of a column the metrics or
    plots need reads only that column (:class:`~uavcosim.engine.observers.ColumnStore`)."""

    status: str  # complete | terminated (a component ended it) | failed | diverged | interrupted
    message: str
    columns: list[str]
    rows_in_memory: np.ndarray | None  # None: the rows are in results_csv only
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
    checkpoints: list[str] = field(default_factory=list)  # checkpoint files written
    resumed_from: dict[str, Any] | None = None  # {"checkpoint": path, "time": t} of a resumed run
    realtime: dict[str, Any] | None = None  # the pacing of a paced run (engine/realtime.Pacer.report)
    mavlink: dict[str, Any] | None = None  # what the telemetry sent (uavcosim.mavlink)
    rows: int = 0  # rows recorded
    last_row_time: float | None = None  # the time of the last row (None: no row), what messages quote
    results_csv: Path | None = None
    store: ColumnStore | None = None

    @property
    def data(self) -> np.ndarray:
        if self.rows_in_memory is None:
            self.rows_in_memory = read_rows(self.results_csv, len(self.columns), self.rows)
        return self.rows_in_memory

    @property
    def simulated_time(self) -> float:
        return self.t_end - (self.column("time")[0] if self.rows else self.t_end)

    def column(self, name: str) -> np.ndarray:
        if self.rows_in_memory is None and self.store is not None and name in self.store:
            return self.store.column(name)
        return self.data[:, self.columns.index(name)]


def read_rows(path: Path | None, n_columns: int, n_rows: int) -> np.ndarray:
    """results.csv's rows (exact: written in shortest round-trip form)."""
    if path is None or n_rows == 0:
        return np.zeros((0, max(1, n_columns)))
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, max_rows=n_rows)


class _Outcome:
    """The run's status as it develops (an FMU error, a divergence, a writer failure)."""

    def __init__(self):
        self.status, self.message = "complete", ""
        self.k_done = 0
        self.t_end: float | None = None  # the time reached, when not t_{k_done} (a component ended the run there)
        self.loop_time = 0.0
        self.profile: dict[str, Any] | None = None

    def fail(self, message: str) -> None:
        if message in self.message:
            return
        if self.status == "failed":
            self.message += f"; {message}"
        else:
            self.status, self.message = "failed", (f"{self.message}; then {message}" if self.message else message)


class Execution:
    """Run a :class:`~uavcosim.system.System` (a scenario checked against its FMUs)."""

    def __init__(self, system: System, out_dir: Path | str | None = None, *, profile: bool = False,
                 progress: Callable[[int, int], None] | None = None, warn: Callable[[str], None] | None = None,
                 logging_on: bool = True, background_writer: bool | None = None, keep_rows: bool | None = None,
                 needed_columns: list[str] | None = None, checkpoints=None, results_csv: bool = True, observer=None,
                 on_abandon: Callable[[ExecutionResult], int] | None = None):
        """``on_abandon(result)``: what to do with the result of a run whose FMU call in this process
        did not return (a signal's grace period or ``step_timeout`` ran out, engine/watchdog.py),
        called in the watchdog's thread; returns the exit code of the process, which then ends.
        Default: the message on stderr, exit 1 (128 + N for signal N). ``observer``: the live view's
        feed (:class:`~uavcosim.live.feed.LiveFeed`), whose ``hook(system, layout, sig, faults)`` is
        the run's last step hook (engine/ticks.py), or None."""
        self.system = system
        self.on_abandon = on_abandon
        self.sc = system.scenario
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.profile = profile
        self.progress = progress
        self.warn_cb = warn
        self.logging_on = logging_on
        self.background_writer = background_writer  # None: a forked writer process where possible
        # False: no results.csv in out_dir (the metrics come from the ColumnStore all the same): the
        # writer's formatting costs 0.17 s CPU per 30 s flight (30 % of the run's own), which a
        # campaign that keeps only metrics would pay on the core another worker needs
        self.results_csv = results_csv and self.out_dir is not None
        self.checkpoints = checkpoints  # engine.checkpoint.Checkpointing, or None
        self.observer = observer  # live.LiveFeed, or None: its hook comes after pacing and telemetry (_make_ticks)
        # rows in memory only without results.csv (unless asked): a long run must not grow in memory;
        # a checkpoint holds every row so far, so a run with checkpoints keeps them
        if keep_rows is None:
            keep_rows = self.out_dir is None or checkpoints is not None
        self.keep_rows = keep_rows
        self.needed_columns = needed_columns or []  # kept in a ColumnStore when the rows are not
        self.plan = make_plan(system)
        self.layout = make_layout(system, self.plan)
        # the checks' warnings (printed by `run` before it starts) are recorded too (metrics.json)
        self.warnings: list[str] = [p.message for p in system.problems if p.severity == "warning"]
        for w in self.plan.warnings:
            self._warn(w)

    @property
    def order(self) -> list[str]:
        return self.plan.order

    def _warn(self, msg: str) -> None:
        self.warnings.append(msg)
        if self.warn_cb is not None:
            self.warn_cb(msg)

    def run(self) -> ExecutionResult:
        wall0 = _time.perf_counter()
        insts: dict[str, Instance] = {}
        manipulators = Manipulators(self.system)
        out, state = _Outcome(), algorithm.LoopState()
        self._recorder: Recorder | None = None  # set by _steps once recording can start
        self._ticks: Ticks | None = None  # set by _steps: pacing, telemetry
        self._writer = None  # open until _finish (or the watchdog) closes it
        self._live = (out, state, manipulators, wall0)  # what the watchdog writes if it takes over
        reraise: BaseException | None = None
        sc = self.sc
        watchdog = Watchdog.for_run(step_timeout=sc.step_timeout, abandon=self._abandon,
                                    in_process=any(sc.isolation_of(n) != "process" for n in sc.components))
        with interrupts.deferred():  # a signal ends the run at the next boundary, never inside an FMU call
            try:
                if self.out_dir is not None:
                    self.out_dir.mkdir(parents=True, exist_ok=True)
                if self.results_csv:  # before any FMU is loaded: the writer may fork
                    self._writer = open_writer(self.out_dir / RESULTS_CSV, self.background_writer)
                if watchdog is not None:  # ... unless that call does not return; after the fork (one thread)
                    watchdog.start()
                for name in sc.components:
                    cm = self.system.components[name]
                    if sc.isolation_of(name) == "process":  # the only place that knows: the engine binds both alike
                        insts[name] = isolated(cm, self.logging_on, timeout=sc.step_timeout)
                    else:  # chosen once per component
                        insts[name] = (Instance3 if is_fmi3(cm.md) else Instance)(cm, self.logging_on)
                    interrupts.check(f"while loading the FMUs (after '{name}')")
                self._steps(insts, manipulators, self._writer, out, state)
            except (RunError, KeyboardInterrupt, Exception) as exc:
                reraise = self._on_error(exc, out)
            finally:
                try:
                    self._finish(insts, out)
                finally:
                    if watchdog is not None:
                        watchdog.stop()
        if reraise is not None:
            self._hook_reports()  # closes the hooks (telemetry's socket)
            if self.out_dir is not None:
                write_fault_events(self.out_dir / FAULT_EVENTS_CSV, manipulators.events())
            if self._recorder is not None and self._recorder.store is not None:
                self._recorder.store.remove()
            raise reraise
        return self._result(out, manipulators, wall0)

    def _result(self, out: _Outcome, manipulators: Manipulators, wall0: float) -> ExecutionResult:
        """The fault events written, the outcome as an ExecutionResult."""
        events = manipulators.events()
        if self.out_dir is not None:
            write_fault_events(self.out_dir / FAULT_EVENTS_CSV, events)
        columns = self.layout.columns
        recorder = self._recorder
        data = recorder.data() if recorder is not None and recorder.keep else None
        if data is None and self.out_dir is None:
            data = np.zeros((0, max(1, len(columns))))
        checkpoints = self._checkpoint_info(out.k_done)
        hooks = self._hook_reports()
        return ExecutionResult(
            status=out.status, message=out.message, columns=columns, rows_in_memory=data,
            wall_time=_time.perf_counter() - wall0, rows=recorder.n_flushed if recorder is not None else 0,
            last_row_time=recorder.t_last if recorder is not None else None,
            results_csv=self.out_dir / RESULTS_CSV if self.results_csv else None,
            store=recorder.store if recorder is not None else None,
            steps_done=out.k_done, n_steps=self.sc.n_steps, t_end=out.t_end if out.t_end is not None else self._time(out.k_done),
            order=list(self.plan.order),
            init_order=list(self.plan.init_order), delayed=[e.label for e in self.plan.delayed], fault_events=events,
            warnings=list(self.warnings), profile=out.profile, loop_time=out.loop_time, **hooks, **checkpoints,
        )

    def _make_ticks(self, layout, sig: np.ndarray, k0: int, faults: list) -> Ticks | None:
        """The loop's hooks this run asks for (engine/ticks.py): pacing first, then telemetry, then
        the live view (so a paced run's page moves with the wall clock); None if none. ``faults``:
        the run's instantiated faults (the live view marks their events)."""
        sc, hooks = self.sc, []
        if sc.realtime is not None:
            hooks.append(PacingHook(Pacer(sc.realtime, sc.step)))
        if sc.mavlink.url is not None:
            from ..mavlink import MavlinkHook

            hooks.append(MavlinkHook(self.system, layout, sig, sc.mavlink))
        if self.observer is not None:
            hooks.append(self.observer.hook(self.system, layout, sig, faults))
        self._ticks = Ticks(hooks, k0) if hooks else None
        return self._ticks

    def _hook_reports(self) -> dict[str, Any]:
        """metrics.json's blocks of the hooks (``realtime``, ``mavlink``; none for the live view) and
        their warnings; closes them."""
        if self._ticks is None:
            return {}
        out: dict[str, Any] = {}
        for hook in self._ticks.hooks:
            if hook.block is not None:
                out[hook.block] = hook.report()
            warning = hook.warning()
            hook.close()
            if warning:
                self._warn(warning)
        return out

    def _abandon(self, exc: BaseException) -> int:
        """In the watchdog's thread, while the run's thread hangs in an FMU call: the outcome of
        ``exc`` (every recorded row written, the writer closed; no instance freed: one is in use),
        handed to ``on_abandon``; the extraction folders removed. Returns the process's exit code."""
        out, state, manipulators, wall0 = self._live
        out.k_done = state.k_done
        if state.loop_t0 is not None and not out.loop_time:
            out.loop_time = _time.perf_counter() - state.loop_t0
        self._on_error(exc, out)
        self._close_writer(out)
        res = self._result(out, manipulators, wall0)
        try:
            if self.on_abandon is not None:
                return self.on_abandon(res)
            print(f"uavcosim: {res.message}", file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 1
        finally:
            remove_extracted()

    def _checkpoint_info(self, k_done: int) -> dict[str, Any]:
        ck = self.checkpoints
        if ck is None:
            return {}
        for t in ck.unwritten():
            self._warn(f"no checkpoint at t = {t:g} s: the run ended at t = {self._time(k_done):g} s")
        resumed = None if ck.resume is None else {"checkpoint": str(ck.resume.path), "time": ck.resume.time}
        return {"checkpoints": [str(p) for p in ck.written], "resumed_from": resumed}

    def _time(self, k: int) -> float:
        """The communication point t_k: t0 + k h, and exactly stop_time at the end (algorithm.py)."""
        sc = self.sc
        return sc.stop_time if k == sc.n_steps else time_at(sc.start_time, sc.step, k)

    def _steps(self, insts, manipulators: Manipulators, writer, out: _Outcome, state: algorithm.LoopState) -> None:
        """Bind, initialise, loop, record the final row; the outcome goes into ``out``."""
        sc, layout = self.sc, self.layout
        t0, h, N = sc.start_time, sc.step, sc.n_steps
        tf = sc.stop_time
        slots, sig = algorithm.bind(self.system, layout, insts, manipulators)
        profiler = None
        if self.profile:
            profiler = Profiler()
            profiler.wrap(slots)
        if writer is not None:
            writer.start(layout.columns)
        algorithm.initialise(self.system, self.plan, insts, slots, layout, sig, t0, tf)
        interrupts.check("during initialisation")
        rec_idx = np.array(layout.rec_idx, dtype=np.intp)
        n_fast = len(layout.rec_idx)
        slow_rec = [(1 + n_fast + j, (insts[comp], v)) for j, (_col, comp, v) in enumerate(layout.slow)]
        store = None
        if not self.keep_rows and self.out_dir is not None:
            store = ColumnStore(self.out_dir, layout.columns, [self.system.column(n) for n in self.needed_columns])
        recorder = self._recorder = Recorder(layout.columns, n_fast, sc.divergence_bound, writer, keep=self.keep_rows, store=store)
        rec_every = 1 if sc.record.interval is None else int(round(sc.record.interval / h))
        k0, save_k, on_save = 0, -1, None
        if self.checkpoints is not None:  # a resumed run starts at the checkpoint's step, in its state
            k0, save_k, on_save = self.checkpoints.attach(layout, insts, sig, manipulators.faults, recorder)
            state.k_done = k0
        ticks = self._make_ticks(layout, sig, k0, manipulators.faults)
        bad = ended = None
        try:
            bad = algorithm.run_loop([slots[n] for n in self.plan.order], sig, t0=t0, h=h, n_steps=N, t_stop=tf,
                                     jacobi=sc.coupling == "jacobi", recorder=recorder, rec_idx=rec_idx, slow_rec=slow_rec,
                                     rec_every=rec_every, progress=self.progress, state=state,
                                     k_start=k0, save_k=save_k, on_save=on_save,
                                     tick_k=-1 if ticks is None else ticks.due, on_tick=ticks)
        except Terminated as exc:  # a component (FMI 2.0 or 3.0) ended the run: t_k is its stop time
            ended = exc
        finally:
            out.k_done = state.k_done
            if state.loop_t0 is not None:
                out.loop_time = _time.perf_counter() - state.loop_t0
        if bad is None:  # the final row, at t_stop (or when a component ended the run)
            t_final = tf if ended is None else self._time(state.k_done)
            if ended is not None:
                self._outputs_where_it_stopped(state.k_done, ended, slots, sig)
            algorithm.record_row(recorder, sig, rec_idx, slow_rec, t_final)
            if ended is not None:
                out.t_end = self._row_where_it_ended(state.k_done, ended, slots, sig, recorder, rec_idx, slow_rec)
            bad = recorder.check_and_flush()
            if ticks is not None and not bad:  # released (and sent, shown) like every row
                ticks.last(state.k_done, t_final)
            if self.progress is not None and ended is None:
                self.progress(N, N)
        else:
            recorder.flush()
        if bad:
            out.status, out.message, out.t_end = "diverged", f"diverged: {bad}", None
            out.k_done = int(round((recorder.bad_t - t0) / h))
        elif ended is not None:
            out.status, out.message = "terminated", str(ended)
        if profiler is not None:
            out.profile = profiler.report(out.loop_time, out.k_done)

    def _outputs_where_it_stopped(self, k: int, ended: Terminated, slots, sig) -> None:
        """The outputs of a component that ended the run at t_k itself (its step from t_k discarded
        with fmi2LastSuccessfulTime = t_k, or no time said): read after the discarded step, as
        FMI 2.0 allows, into the row at t_k. They are what it computed from the inputs at t_k,
        the reason it stopped: FlightSafety's raised crash_flag and motor_enable = 0 (before, the
        row kept its outputs of t_k - h, so a crashed flight's last row said crash_flag 0). A
        component that cannot be read there leaves the row as it was: the run's end is still said."""
        cp = slots.get(ended.component)
        if cp is None or (ended.t is not None and ended.t > self._time(k)):
            return  # unknown, or it reached beyond t_k: its row of its own (_row_where_it_ended)
        try:
            _read_outputs(cp, sig, self._time(k), "where it stopped")
        except RunError:
            pass

    def _row_where_it_ended(self, k: int, ended: Terminated, slots, sig, recorder, rec_idx, slow_rec) -> float | None:
        """The row of a component that ended the run after reaching a time beyond t_k (the
        Reference-FMUs' Stair: fmi2LastSuccessfulTime 9 s on its step from 8.99 s; FMI 3.0: the
        completed step): its outputs and recorded variables read there, as FMI 2.0 says and fmpy
        does; every other column as in the row at t_k before it (the others have not reached that
        time). Returns the time of that row, or None when the component stayed at t_k."""
        cp = slots.get(ended.component)
        t_k = self._time(k)
        t_next = self._time(min(k + (cp.ratio if cp is not None else 1), self.sc.n_steps))
        t = ended.t
        if cp is None or t is None or not t_k < t <= t_next:
            return None
        _read_outputs(cp, sig, t, "where it ended")
        algorithm.record_row(recorder, sig, rec_idx, slow_rec, t)
        return t

    def _on_error(self, exc: BaseException, out: _Outcome) -> BaseException | None:
        """Keep what was computed; an FMU error is a result ("failed"), anything else is re-raised."""
        recorder = self._recorder
        reraise = None
        if isinstance(exc, Interrupted):  # a signal at a boundary: every computed row is kept
            out.status, out.message = "interrupted", str(exc)
        elif isinstance(exc, Terminated):  # outside the loop (the loop's own is handled in _steps)
            out.status, out.message = "terminated", str(exc)
        elif isinstance(exc, ComponentDiverged):
            out.status, out.message = "diverged", f"diverged: {exc}"
        elif isinstance(exc, RunError):
            out.status, out.message = "failed", str(exc)
        else:
            out.status, out.message = "failed", f"interrupted: {type(exc).__name__}: {exc}"
            reraise = exc
        if recorder is not None:
            bad = recorder.check_and_flush()
            if bad and isinstance(exc, RunError):  # the values had already left the bound before the FMU gave up
                out.status, out.message = "diverged", f"diverged: {bad} (then: {exc})"
                out.k_done = int(round((recorder.bad_t - self.sc.start_time) / self.sc.step))
        return reraise

    def _close_writer(self, out: _Outcome) -> None:
        """Close results.csv's writer once (its failure fails the run)."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
            except RunError as exc:
                out.fail(str(exc))

    def _finish(self, insts: dict[str, Instance], out: _Outcome) -> None:
        """Close the writer, report FMU warnings, free every instance."""
        fmu_failed = out.status == "failed"  # a failed FMU is freed without fmi2Terminate
        self._close_writer(out)
        for inst in insts.values():
            if inst.warnings or inst.warn_calls:
                last = next((m for m in reversed(inst.log) if m.startswith("[WARNING]")), "(no message)")
                self._warn(f"component '{inst.name}': {inst.warn_calls} FMI call(s) returned fmi{inst.fmi_version}Warning, "
                           f"{inst.warnings} warning message(s) logged; last: {last}")
            inst.terminate_and_free(terminate=not fmu_failed)


def _read_outputs(cp: algorithm.Slot, sig: np.ndarray, t: float, where: str) -> None:
    """A component's outputs and recorded variables read now, at ``t``, into the current row of
    ``sig`` (a state output's read lands in its *next* slot: committed at once here)."""
    if cp.n_out:
        cp.inst.check(cp.get_real(cp.c, cp.out_vr, cp.n_out, cp.out_buf), f"fmi2GetReal (outputs {where})", t)
    if cp.io_out:
        algorithm.get_io(cp, sig, t)
    if not cp.ft:
        sig[cp.out_lo:cp.out_hi] = sig[cp.next_lo:cp.next_hi]
    if cp.n_extra:
        cp.inst.check(cp.get_real(cp.c, cp.extra_vr, cp.n_extra, cp.extra_buf), "fmi2GetReal (recorded variables)", t)
