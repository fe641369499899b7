"""The public library API of uavcosim: what the CLI commands call, and what other programs
(campaigns, notebooks, tests) should call.

* :func:`load_scenario` / :func:`validate`: the one loading path (merge, override, validate);
* :func:`run_scenario` with :class:`RunOptions`: run and write results.csv, metrics.json,
  fault_events.csv and plots; save checkpoints of the run, resume from one;
* :func:`read_checkpoint`: a checkpoint file's manifest (what, when, of which scenario and FMUs);
* :func:`with_fmus`: the same scenario with some components' FMU files replaced;
* :func:`export_ssp`, :func:`check_role`, :func:`describe_fmu`, :func:`fmu_path`.

Our component FMUs are built only through an injected :data:`ComponentBuilder` (``builder=``):
the library never imports ``uavcosim_fmus``; the CLI passes
:func:`uavcosim.cmd_build.ensure_built`, the one place that adapts ``uavcosim_fmus.build``.
"""
from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

from .errors import InputError
from .fmu_home import resolve_fmu_dir
from .model import Scenario, is_bare_name
from .problems import Problem, errors_of, raise_if_errors, suggest

ComponentBuilder = Callable[[list[str], Path], None]
"""``builder(names, fmu_dir)``: build (or find up to date) into ``fmu_dir`` those of the bare
component ``names`` it knows, and leave the others alone (they are then reported as missing).
It may raise :class:`~uavcosim.errors.UavcosimError` with a user message."""

Overrides = Iterable[str] | Mapping[str, Any]


def load_scenario(path: Path | str, *, overrides: Overrides = (), step: float | None = None,
                  stop_time: float | None = None, coupling: str | None = None) -> Scenario:
    """Read a scenario (``.toml`` with its ``extends``, or an ``.ssp``), apply the overrides to the
    merged document, validate once.

    ``overrides``: ``"key=value"`` strings (as ``--set``; the value read as TOML) or a mapping
    key -> Python value. Keys: ``comp.var`` (parameter/start value), ``simulation.<key>``,
    ``faults.<name>.<param>``, ``faults.<name>.events[<i>].<param>`` (a fault by its ``name``,
    default ``<type>@<target>``). ``step``/``stop_time``/``coupling`` are ``simulation.*``.
    Raises :class:`~uavcosim.errors.InputError` naming file, key and what was expected; its
    ``problems`` lists every finding."""
    from .load import load

    sc, problems = load(path, overrides=overrides, step=step, stop_time=stop_time, coupling=coupling)
    raise_if_errors(problems, f"{path}: invalid scenario")
    assert sc is not None
    return sc


@dataclass
class Validation:
    """What :func:`check_scenario` found: every problem, and what could be built."""

    problems: list[Problem]
    scenario: Scenario | None
    system: Any = None  # uavcosim.system.System, if the scenario fits its FMUs
    plan: Any = None  # uavcosim.engine.plan.Plan, if the system could be planned

    @property
    def errors(self) -> list[Problem]:
        return errors_of(self.problems)


def check_scenario(path_or_scenario: Path | str | Scenario, *, fmu_dir=None, overrides: Overrides = (),
                   step: float | None = None, stop_time: float | None = None, coupling: str | None = None,
                   builder: ComponentBuilder | None = None, allow_large_output: bool = False,
                   isolation: str | None = None, results_csv: bool = True) -> Validation:
    """Everything checkable before instantiating anything: the scenario, then against the FMUs'
    model descriptions, then the plan and the size of results.csv (a warning above
    LARGE_OUTPUT_BYTES, an error above OUTPUT_LIMIT_BYTES unless ``allow_large_output``).
    ``isolation`` (``run --isolation``) is forced on every component before the checks;
    ``results_csv=False`` (a run that writes none) skips the size check. InputError only for a file that cannot be read at all."""
    from .engine.plan import make_plan
    from .errors import RunError
    from .load import load
    from .system import check_system

    if isinstance(path_or_scenario, Scenario):
        sc, problems = path_or_scenario, []
    else:
        sc, problems = load(path_or_scenario, overrides=overrides, step=step, stop_time=stop_time, coupling=coupling)
    if sc is None:
        return Validation(problems, None)
    if isolation:
        sc.force_isolation(isolation)
    if resolve_fmu_dir(fmu_dir).is_file():
        return Validation(problems + [Problem("error", f"--fmu-dir {resolve_fmu_dir(fmu_dir)}: is a file; expected the folder of the built FMUs")], sc)
    if builder is not None:
        try:
            ensure_components(sc, fmu_dir, builder)
        except InputError:
            pass  # reported below, per component, by check_system
    system, more = check_system(sc, fmu_dir)
    problems = problems + more
    if system is None:
        return Validation(problems, sc)
    try:
        plan = make_plan(system)
    except RunError as exc:  # a connection the master cannot carry
        return Validation(problems + [Problem("error", str(exc))], sc, system)
    size = output_problems(system, plan, allow_large_output) if results_csv else []
    return Validation(problems + size, sc, system, plan)


def output_problems(system, plan, allow_large_output: bool) -> list[Problem]:
    """results.csv's expected size: said when large, refused beyond the limit unless allowed."""
    from .engine.plan import expected_output
    from .model import LARGE_OUTPUT_BYTES, OUTPUT_LIMIT_BYTES

    est = expected_output(system, plan)
    where = f"{system.scenario.path}: simulation.stop_time = {system.scenario.stop_time:g} s"
    if est.bytes > OUTPUT_LIMIT_BYTES and not allow_large_output:
        return [Problem("error", f"{where}: {est}, more than the limit of {OUTPUT_LIMIT_BYTES / 1e9:g} GB; pass "
                                 "--allow-large-output (API: RunOptions(allow_large_output=True)), or record less ([record] interval, variables)")]
    if est.bytes > LARGE_OUTPUT_BYTES:
        return [Problem("warning", f"{where}: {est}")]
    return []


def validate(path_or_scenario: Path | str | Scenario, **kw) -> list[Problem]:
    """Every problem :func:`check_scenario` finds (errors and warnings, the plan's warnings
    about delayed connections last); same keywords."""
    v = check_scenario(path_or_scenario, **kw)
    return v.problems + ([Problem("warning", w) for w in v.plan.warnings] if v.plan is not None else [])


def check_fmu_dir_option(fmu_dir) -> None:
    """A folder of built FMUs the user named (``--fmu-dir``, or ``UAVCOSIM_FMU_DIR``) must exist;
    only the default (a checkout's ``build/fmus`` or the per-user cache: :mod:`uavcosim.fmu_home`)
    is created (and filled by the builder) when missing, as a first ``uavcosim run`` needs. Why: a
    named folder that does not exist is far more often a typo or another machine's path than a
    wish to rebuild every component into a new folder, which costs a minute and hides the
    mistake. InputError otherwise."""
    from .fmu_home import default_fmu_dir

    d = resolve_fmu_dir(fmu_dir)
    default = default_fmu_dir()
    if d.exists() or d.resolve() == default.resolve():  # the default, also when named
        return
    named = f"--fmu-dir {fmu_dir}" if fmu_dir else f"UAVCOSIM_FMU_DIR={d}"
    raise InputError(f"{named}: no such folder; expected the folder of the built FMUs (`uavcosim build --out {d}` "
                     f"makes one; without --fmu-dir or UAVCOSIM_FMU_DIR, {default} is created as needed)")


def ensure_components(sc: Scenario, fmu_dir, builder: ComponentBuilder | None) -> None:
    """Let ``builder`` build the scenario's bare-named components, then insist that each exists."""
    fmu_dir = resolve_fmu_dir(fmu_dir)
    bare = sorted({c.builtin for c in sc.components.values() if c.builtin})
    if not bare:
        return
    if Path(fmu_dir).exists() and not Path(fmu_dir).is_dir():
        raise InputError(f"--fmu-dir {fmu_dir}: is a file; expected the folder of the built FMUs")
    if builder is not None:
        builder(bare, Path(fmu_dir))
    missing = sorted({c.builtin for c in sc.components.values() if c.builtin and not c.resolve_fmu(fmu_dir).is_file()})
    if missing:
        raise InputError(
            f"{sc.path}: component FMU(s) {', '.join(missing)} not found in {fmu_dir}; run `uavcosim build` first "
            "(or pass --fmu-dir / set UAVCOSIM_FMU_DIR)"
        )


def check_out_dir(out: Path, files: Iterable[str] = ()) -> None:
    """The output folder is a folder we can write (or can be created), and none of the run's
    ``files`` in it is a folder (the run replaces them), before anything runs."""
    import os

    for name in files:
        if (out / name).is_dir():
            raise InputError(f"--out {out}: {out / name} is a folder; the run writes a file of that name there "
                             "(move the folder away, or choose another --out)")
    for p in (out, *out.parents):
        if p.exists():
            if not p.is_dir():
                what = "is a file" if p == out else f"is under {p}, which is a file"
                raise InputError(f"--out {out}: {what}; expected a folder for the results")
            if not os.access(p, os.W_OK | os.X_OK):
                raise InputError(f"--out {out}: {p} is not writable")
            return


@dataclass
class RunResult:
    """The outcome of :func:`run_scenario`. ``metrics`` is the metrics.json document exactly as
    written; ``execution`` the engine's result (columns, data, fault events, profile)."""

    status: Literal["complete", "terminated", "failed", "diverged", "interrupted"]
    message: str
    metrics: dict[str, Any]
    wall_time: float
    out_dir: Path
    execution: Any  # uavcosim.engine.ExecutionResult

    @property
    def t_end(self) -> float:
        return self.execution.t_end


@dataclass(frozen=True)
class RunOptions:
    """How :func:`run_scenario` runs a scenario: one value (an *execution configuration*, as
    libcosim calls its own) that a caller builds once, passes on and varies with
    :func:`dataclasses.replace`, instead of a long list of keywords. Every field has a default:
    ``RunOptions()`` is a plain run that writes everything.

    Where the FMUs come from: ``fmu_dir`` (bare-named components; default ``$UAVCOSIM_FMU_DIR``
    or build/fmus) and ``builder`` (a :data:`ComponentBuilder` that builds ours there first; the
    CLI passes ``uavcosim.cmd_build.ensure_built``).

    What the run writes: ``plots`` (the PNG figures); ``results_csv`` (False: no results.csv at
    all, the same metrics: they never read it); ``allow_large_output`` (a results.csv expected
    beyond ``model.OUTPUT_LIMIT_BYTES`` is refused unless set); ``profile`` (the time inside FMI
    calls, metrics.json ``profile``); ``save_state_at``: times (s, on the macro grid) at which a
    checkpoint of the whole run is written to ``out_dir/checkpoint_<t>s.zip``; ``resume_from``: a
    checkpoint of this same scenario and FMUs to continue from, bit-identically
    (docs/checkpoints.md). A run with checkpoints keeps its rows in memory (a checkpoint holds
    them all); others keep only the columns metrics and plots need (engine/observers.ColumnStore).

    Who watches it: ``progress(k, n)``, called during the loop; ``warn(message)`` for each
    warning; ``observer``: something with ``hook(system, layout, sig, faults)`` returning a step
    hook (engine/ticks.py), run after pacing and telemetry (the live view's
    :class:`uavcosim.live.LiveFeed`); ``on_abandon(result)``, see :func:`run_scenario`.

    How it was asked for, recorded in metrics.json: ``command`` (the exact command line, e.g. the
    CLI's argv) and ``warnings`` (what the caller printed before the run; default: the checks of
    the scenario against its FMUs), followed there by the run's own. ``initialisation_probe=False``
    skips initialising our components in throw-away processes before the run
    (system.check_system): a campaign has probed each kind of point once while preparing, and a
    point whose values a component refuses then ends ``failed`` at initialisation, naming why."""

    fmu_dir: Path | str | None = None
    builder: ComponentBuilder | None = None
    plots: bool = True
    results_csv: bool = True
    allow_large_output: bool = False
    profile: bool = False
    save_state_at: Sequence[float] = ()
    resume_from: Path | str | None = None
    progress: Callable[[int, int], None] | None = None
    warn: Callable[[str], None] | None = None
    observer: Any = None
    on_abandon: Callable[[RunResult], int] | None = None
    command: Sequence[str] | None = None
    warnings: Sequence[str] | None = None
    initialisation_probe: bool = True


def run_scenario(scenario: Scenario | Path | str, out_dir: Path | str | None = None,
                 options: RunOptions | None = None) -> RunResult:
    """Run a scenario (a :class:`Scenario`, or the path of one: loaded as it is; for overrides,
    :func:`load_scenario` first) as ``options`` say (:class:`RunOptions`; default: everything
    written), and write, into ``out_dir`` (default ``results/<the scenario file's folder>/<its
    stem>``, run_outputs.default_out_dir; docs/scenario-format.md, "Where outputs go"):
    results.csv, metrics.json, fault_events.csv and the plots. A run that fails keeps what it
    computed; its status says so (and an INCOMPLETE marker file). Bad input raises InputError, as
    does a folder another run is using (lock file ``.uavcosim.lock``); the checkpoints asked for
    are checked before anything is instantiated (InputError naming the component, the time or
    what differs). Under the CLI's signal handling (:mod:`uavcosim.interrupts`) a signal ends the
    run as ``interrupted``.

    metrics.json records how the run was asked for: ``options.command``, ``overrides``
    (``scenario.overrides``: what was set on top of the file as it was loaded) and, in
    ``warnings``, ``options.warnings`` followed by the run's own.

    An FMU call in this process that does not return, when a signal came (a grace period of
    ``engine.watchdog.GRACE`` s) or beyond ``[simulation] step_timeout``, cannot be abandoned: the
    watchdog writes every output as for a run that ended there (status ``interrupted`` or
    ``failed``, naming the component and the call), releases the folder, calls
    ``options.on_abandon(result)`` (in its own thread; default: the message on stderr) and ends
    the process with the code it returns (default 128 + N for signal N, else 1)."""
    from . import run_outputs
    from .engine import Execution
    from .engine.checkpoint import prepare
    from .folder_lock import LOCK_FILE, FolderLock
    from .interrupts import deferred
    from .system import load_system

    o = options if options is not None else RunOptions()
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    out = Path(out_dir) if out_dir is not None else run_outputs.default_out_dir(sc.path)
    check_out_dir(out, run_outputs.files(sc) + [LOCK_FILE])
    ensure_components(sc, o.fmu_dir, o.builder)
    system = load_system(sc, o.fmu_dir, initialisation_probe=o.initialisation_probe)
    checkpoints = prepare(system, out, o.save_state_at, o.resume_from)
    lock = FolderLock(out)
    asked = {"command": list(o.command) if o.command is not None else None,
             "overrides": list(sc.overrides),
             "warnings": [_bare(p) for p in system.problems if p.severity == "warning"] if o.warnings is None else list(o.warnings)}
    execution = Execution(system, out, profile=o.profile, progress=o.progress, warn=o.warn, checkpoints=checkpoints,
                          needed_columns=run_outputs.needed_columns(sc), results_csv=o.results_csv, observer=o.observer,
                          on_abandon=_when_abandoned(out, system, o.plots, asked, lock, o.on_abandon))
    if o.results_csv:
        raise_if_errors(output_problems(system, execution.plan, o.allow_large_output), f"{sc.path}: results too large")
    with lock:  # one run per folder: a second one is refused (InputError) before touching it
        run_outputs.prepare(out, sc)
        try:
            res = execution.run()
        except BaseException as exc:  # an internal error: results.csv keeps the rows so far
            run_outputs.interrupted(out, sc, exc)
            raise
        try:
            with deferred():  # a signal now waits until every output is written
                doc = run_outputs.finish(out, system, res, plots=o.plots, asked=asked)
        finally:
            if res.store is not None:  # later reads of res.execution go to results.csv
                res.store.remove()
    return RunResult(res.status, res.message, doc, res.wall_time, out, res)


def _when_abandoned(out: Path, system, plots: bool, asked: dict[str, Any], lock,
                    on_abandon: Callable[[RunResult], int] | None) -> Callable[[Any], int]:
    """What :func:`run_scenario`'s watchdog does with the result of a run whose FMU call did not
    return (in the watchdog's thread, the run's own hanging): every output written, the folder
    released, then ``on_abandon(result)`` or the message on stderr; returns the exit code."""
    from . import interrupts, run_outputs
    from .interrupts import deferred

    def abandoned(res) -> int:
        try:
            with deferred():
                doc = run_outputs.finish(out, system, res, plots=plots, asked=asked)
        finally:
            if res.store is not None:
                res.store.remove()
            lock.release()
        result = RunResult(res.status, res.message, doc, res.wall_time, out, res)
        if on_abandon is not None:
            return on_abandon(result)
        print(f"uavcosim: {res.message}", file=sys.stderr)
        return 128 + interrupts.STOP.signum if res.status == "interrupted" and interrupts.STOP.signum else 1

    return abandoned


def _bare(problem) -> str:
    """A warning as metrics.json keeps it: its text, without the 'warning: ' severity tag."""
    return str(problem).removeprefix("warning: ")


def read_checkpoint(path: Path | str) -> dict[str, Any]:
    """The manifest of a checkpoint file written by ``RunOptions(save_state_at=...)``: time,
    step index, the scenario's path, content and SHA-256, each component's FMU, GUID, SHA-256 and
    state size (docs/checkpoints.md). InputError if the file is not a readable checkpoint."""
    from .engine.checkpoint import read

    return read(path).manifest


def export_ssp(scenario: Scenario | Path | str, out: Path | str, *, fmu_dir=None, builder: ComponentBuilder | None = None,
               overrides: Overrides = (), step: float | None = None, stop_time: float | None = None):
    """Write the scenario's system as an SSP 1.0 package (faults as FaultBlock FMUs); returns
    :class:`uavcosim.ssp.ExportReport`. ``builder`` also builds FaultBlock when faults need it."""
    from .ssp import FAULT_BLOCK
    from .ssp import export_ssp as _export

    sc = _scenario(scenario, overrides, step=step, stop_time=stop_time)
    if builder is not None:
        ensure_components(sc, fmu_dir, builder)
        if sc.faults and not (resolve_fmu_dir(fmu_dir) / f"{FAULT_BLOCK}.fmu").is_file():
            builder([FAULT_BLOCK], resolve_fmu_dir(fmu_dir))
    return _export(sc, out, fmu_dir)


def with_fmus(scenario: Scenario, fmus: Mapping[str, Path | str]) -> Scenario:
    """A copy of ``scenario`` whose components named in ``fmus`` run the given FMU files instead
    (a third-party swap, or a built component shipped to another machine). Only the file
    changes: parameters, connections and faults stay, so the copy is checked like the original
    (:func:`check_scenario`). Raises InputError for an unknown component or a missing file."""
    unknown = sorted(set(fmus) - set(scenario.components))
    if unknown:
        raise InputError(f"{scenario.path}: no component named {', '.join(map(repr, unknown))}"
                         f"{suggest(unknown[0], scenario.components)}; components: {', '.join(scenario.components)}")
    components = dict(scenario.components)
    for name, fmu in fmus.items():
        path = Path(fmu).resolve()
        if not path.is_file():
            raise InputError(f"{scenario.path}: component '{name}': FMU file {path} not found")
        components[name] = replace(components[name], fmu=str(path), fmu_path=path, builtin=None)
    return replace(scenario, components=components)


def _scenario(scenario: Scenario | Path | str, overrides: Overrides, **simulation) -> Scenario:
    """A path is loaded with the overrides; a Scenario is already validated, so overrides are refused."""
    if not isinstance(scenario, Scenario):
        return load_scenario(scenario, overrides=overrides, **simulation)
    if overrides or any(v is not None for v in simulation.values()):
        raise TypeError("overrides apply while loading: pass them to load_scenario(), or pass a path")
    return scenario


def check_role(fmu: Path | str, role: str, *, mapping: Mapping[str, str] | None = None,
               units: Mapping[str, str] | None = None, macro_step: float = 0.005) -> list[Problem]:
    """Can the FMU play ``role`` (plant, trajectory, position_controller, attitude_controller)?
    Reads only its model description and file list. Problems carry ``kind``/``variable``/``suggestion``."""
    from .roles import check_fmu, load_role

    return check_fmu(fmu, load_role(role), mapping=mapping, units=units, macro_step=macro_step)


def fmu_path(name_or_path: str, fmu_dir=None) -> Path:
    """An FMU path as given, or a built component's bare name resolved in ``fmu_dir``."""
    path = Path(name_or_path)
    if is_bare_name(name_or_path) and not path.exists():
        return resolve_fmu_dir(fmu_dir) / f"{name_or_path}.fmu"
    return path


def describe_fmu(path: Path | str, show_all: bool = False) -> str:
    """An FMU's interface as text (``uavcosim info``), read through the one model-description reader."""
    from .fmi.describe import describe

    return describe(Path(path), show_all)
