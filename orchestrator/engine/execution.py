"""The execution: runs one checked system once, from loading the FMUs to freeing them.

It owns the parts: the :class:`~uavcosim.engine.plan.Plan` and
:class:`~uavcosim.engine.plan.Layout` (computed at construction, no FMU needed), the
:class:`~uavcosim.engine.manipulators.Manipulators` (faults), the observers (recorder, results
writer, progress, profiler) and the algorithm's loop. Whatever happens, what was computed is
kept and every instance is freed; an FMU error or a results file that could not be written makes
the run ``failed``, a value beyond the divergence bound ``diverged``.
"""
from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import interrupts
from ..errors import ComponentDiverged, RunError, Terminated
from ..fmi.instance import Instance
from ..fmi.instance3 import Instance3
from ..fmi.isolated import IsolatedInstance
from ..fmi.model_description import is_fmi3
from ..interrupts import Interrupted
from ..results import FAULT_EVENTS_CSV, RESULTS_CSV, open_writer, write_fault_events
from ..system import System
from . import algorithm
from .manipulators import Manipulators
from .observers import ColumnStore, Profiler, Recorder
from .plan import make_layout, make_plan, time_at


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
    rows: int = 0  # rows recorded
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
                 needed_columns: list[str] | None = None, checkpoints=None, results_csv: bool = True, observer=None):
        self.system = system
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
        self.observer = observer  # live.LiveFeed (bind(system, layout, faults) -> observe(k, t, sig)), or None
        # rows in memory only without results.csv (unless asked): a long run must not grow in memory;
        # a checkpoint holds every row so far, so a run with checkpoints keeps them
        if keep_rows is None:
            keep_rows = self.out_dir is None or checkpoints is not None
        self.keep_rows = keep_rows
        self.needed_columns = needed_columns or []  # kept in a ColumnStore when the rows are not
        self.plan = make_plan(system)
        self.layout = make_layout(system, self.plan)
        self.warnings: list[str] = []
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
        sc = self.sc
        t0, h, N = sc.start_time, sc.step, sc.n_steps
        wall0 = _time.perf_counter()
        insts: dict[str, Instance] = {}
        manipulators = Manipulators(self.system)
        out, state = _Outcome(), algorithm.LoopState()
        self._recorder: Recorder | None = None  # set by _steps once recording can start
        writer = None
        reraise: BaseException | None = None
        with interrupts.deferred():  # a signal ends the run at the next boundary, never inside an FMU call
            try:
                if self.out_dir is not None:
                    self.out_dir.mkdir(parents=True, exist_ok=True)
                if self.results_csv:  # before any FMU is loaded: the writer may fork
                    writer = open_writer(self.out_dir / RESULTS_CSV, self.background_writer)
                for name in sc.components:
                    cm = self.system.components[name]
                    if sc.isolation_of(name) == "process":  # the only place that knows: the engine binds both alike
                        insts[name] = IsolatedInstance(cm, self.logging_on, timeout=sc.step_timeout)
                    else:  # chosen once per component (FMI 3.0 with isolation is refused by load_system)
                        insts[name] = (Instance3 if is_fmi3(cm.md) else Instance)(cm, self.logging_on)
                    interrupts.check(f"while loading the FMUs (after '{name}')")
                self._steps(insts, manipulators, writer, out, state)
            except (RunError, KeyboardInterrupt, Exception) as exc:
                reraise = self._on_error(exc, out)
            finally:
                self._finish(writer, insts, out)
        events = manipulators.events()
        if self.out_dir is not None:
            write_fault_events(self.out_dir / FAULT_EVENTS_CSV, events)
        if reraise is not None:
            if self._recorder is not None and self._recorder.store is not None:
                self._recorder.store.remove()
            raise reraise
        columns = self.layout.columns
        recorder = self._recorder
        data = recorder.data() if recorder is not None and recorder.keep else None
        if data is None and self.out_dir is None:
            data = np.zeros((0, max(1, len(columns))))
        checkpoints = self._checkpoint_info(out.k_done)
        return ExecutionResult(
            status=out.status, message=out.message, columns=columns, rows_in_memory=data,
            wall_time=_time.perf_counter() - wall0, rows=recorder.n_flushed if recorder is not None else 0,
            results_csv=self.out_dir / RESULTS_CSV if self.results_csv else None,
            store=recorder.store if recorder is not None else None,
            steps_done=out.k_done, n_steps=N, t_end=time_at(t0, h, out.k_done), order=list(self.plan.order),
            init_order=list(self.plan.init_order), delayed=[e.label for e in self.plan.delayed], fault_events=events,
            warnings=list(self.warnings), profile=out.profile, loop_time=out.loop_time, **checkpoints,
        )

    def _checkpoint_info(self, k_done: int) -> dict[str, Any]:
        ck = self.checkpoints
        if ck is None:
            return {}
        for t in ck.unwritten():
            self._warn(f"no checkpoint at t = {t:g} s: the run ended at t = {time_at(self.sc.start_time, self.sc.step, k_done):g} s")
        resumed = None if ck.resume is None else {"checkpoint": str(ck.resume.path), "time": ck.resume.time}
        return {"checkpoints": [str(p) for p in ck.written], "resumed_from": resumed}

    def _steps(self, insts, manipulators: Manipulators, writer, out: _Outcome, state: algorithm.LoopState) -> None:
        """Bind, initialise, loop, record the final row; the outcome goes into ``out``."""
        sc, layout = self.sc, self.layout
        t0, h, N = sc.start_time, sc.step, sc.n_steps
        tf = time_at(t0, h, N)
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
        observe = None if self.observer is None else self.observer.bind(self.system, layout, manipulators.faults)
        bad = ended = None
        try:
            bad = algorithm.run_loop([slots[n] for n in self.plan.order], sig, t0=t0, h=h, n_steps=N,
                                     jacobi=sc.coupling == "jacobi", recorder=recorder, rec_idx=rec_idx, slow_rec=slow_rec,
                                     rec_every=rec_every, progress=self.progress, state=state,
                                     k_start=k0, save_k=save_k, on_save=on_save, observe=observe)
        except Terminated as exc:  # a component (FMI 2.0 or 3.0) ended the run: t_k is its stop time
            ended = exc
        finally:
            out.k_done = state.k_done
            if state.loop_t0 is not None:
                out.loop_time = _time.perf_counter() - state.loop_t0
        if bad is None:  # the final row, at t_stop (or when a component ended the run)
            t_last = tf if ended is None else time_at(t0, h, state.k_done)
            algorithm.record_row(recorder, sig, rec_idx, slow_rec, t_last)
            if observe is not None:
                observe(0, t_last, sig)  # the last row too (k = 0: never decimated away)
            bad = recorder.check_and_flush()
            if self.progress is not None and ended is None:
                self.progress(N, N)
        else:
            recorder.flush()
        if bad:
            out.status, out.message = "diverged", f"diverged: {bad}"
            out.k_done = int(round((recorder.bad_t - t0) / h))
        elif ended is not None:
            out.status, out.message = "terminated", str(ended)
        if profiler is not None:
            out.profile = profiler.report(out.loop_time, out.k_done)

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

    def _finish(self, writer, insts: dict[str, Instance], out: _Outcome) -> None:
        """Close the writer (its failure fails the run), report FMU warnings, free every instance."""
        fmu_failed = out.status == "failed"  # a failed FMU is freed without fmi2Terminate
        if writer is not None:
            try:
                writer.close()
            except RunError as exc:
                out.fail(str(exc))
        for inst in insts.values():
            if inst.warnings or inst.warn_calls:
                last = next((m for m in reversed(inst.log) if m.startswith("[WARNING]")), "(no message)")
                self._warn(f"component '{inst.name}': {inst.warn_calls} FMI call(s) returned fmi{inst.fmi_version}Warning, "
                           f"{inst.warnings} warning message(s) logged; last: {last}")
            inst.terminate_and_free(terminate=not fmu_failed)
