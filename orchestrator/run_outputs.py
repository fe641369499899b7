"""The files of one run beside results.csv: metrics.json (assembled here), the plots, and the
INCOMPLETE marker of a run that did not complete. Used by :func:`uavcosim.api.run_scenario`."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import metrics as _metrics
from .model import Scenario
from .results import (
    FAULT_EVENTS_CSV,
    INCOMPLETE_MARKER,
    METRICS_JSON,
    RESULTS_CSV,
    clear_incomplete,
    mark_incomplete,
    write_metrics,
)

LIVE_PAGE = "live.html"  # the live view's final page (uavcosim.live.STATIC_PAGE), written by `run --live`


def default_out_dir(scenario_path: Path | str) -> Path:
    """Where a run writes when no folder is named: ``results/<folder>/<stem>/``, the scenario
    file's own folder name and its name without suffix (``scenarios/paper/nas_nominal.toml`` ->
    ``results/paper/nas_nominal``, ``scenarios/flight/nas_nominal.toml`` ->
    ``results/flight/nas_nominal``): two scenarios of one name in two folders never share one.
    Relative to the current folder, as every path a user types (docs/scenario-format.md)."""
    path = Path(scenario_path).resolve()
    return Path("results") / (path.parent.name or "scenarios") / path.stem


def files(sc: Scenario) -> list[str]:
    """The files a run of ``sc`` writes into its folder (its live page too, if it has one)."""
    return [RESULTS_CSV, FAULT_EVENTS_CSV, METRICS_JSON, INCOMPLETE_MARKER, LIVE_PAGE] + [p.file for p in sc.plots]


def prepare(out_dir: Path, sc: Scenario) -> None:
    """Remove the files an earlier run of ours left in the folder, and mark the run in progress.
    Ours: this run's file names, and those the earlier run listed in its metrics.json (``files``;
    ``plots`` for a folder of before that key): another scenario's plots, say, are never left
    beside this run's. Nothing else is touched: another program's files stay, and so do
    checkpoints (a later run may resume from one; they are only ever replaced by name)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in {*files(sc), *earlier_files(out_dir)}:
        if stale != INCOMPLETE_MARKER:
            (out_dir / stale).unlink(missing_ok=True)
    mark_incomplete(out_dir, "run in progress (or interrupted)")


def earlier_files(out_dir: Path) -> list[str]:
    """The files the earlier run in ``out_dir`` wrote, as its metrics.json lists them: plain names
    in the folder only (a name with a path in it, or a checkpoint, is never ours to remove)."""
    import json

    try:
        doc = json.loads((out_dir / METRICS_JSON).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    names = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(names, list):
        names = doc.get("plots") if isinstance(doc, dict) and isinstance(doc.get("plots"), list) else []
    return [n for n in names if isinstance(n, str) and n == Path(n).name and n not in ("", ".", "..")
            and not n.startswith("checkpoint_") and (out_dir / n).is_file()]


def interrupted(out_dir: Path, sc: Scenario, exc: BaseException) -> None:
    from .interrupts import Interrupted

    status = "interrupted" if isinstance(exc, Interrupted) else "failed"
    why = str(exc) if isinstance(exc, Interrupted) else f"interrupted: {type(exc).__name__}: {exc}"
    write_metrics(out_dir / METRICS_JSON, {"scenario": str(sc.path), "name": sc.name, "status": status, "message": why})
    mark_incomplete(out_dir, why)


def finish(out_dir: Path, system, res, *, plots: bool, asked: dict[str, Any] | None = None) -> dict[str, Any]:
    """Metrics and plots of a finished run (whatever its status); returns metrics.json's document.
    ``asked``: ``command``, ``overrides`` and the ``warnings`` said before the run (put before the run's own)."""
    sc = system.scenario
    data = summary_of(sc, res)
    if asked:
        import shlex

        command = asked.get("command")
        data["command"] = shlex.join(command) if command else None  # as typed: copy it to run the same again
        data["overrides"] = asked.get("overrides", [])
        # the run's warnings begin with the checks' (engine/execution.py), which ``asked`` says as printed
        checks = [p.message for p in system.problems if p.severity == "warning"]
        own = res.warnings[len(checks):] if res.warnings[:len(checks)] == checks else res.warnings
        data["warnings"] = list(asked.get("warnings", [])) + list(own)
    if res.rows:
        t = res.column("time")

        def get(name: str) -> np.ndarray:  # one column at a time: a long run's rows are not all in memory
            return res.column(system.column(name))

        try:
            data["metrics"] = _metrics.compute(sc.metrics, t, get)
        except Exception as exc:  # a metric must never hide the run's outcome
            data["metrics_error"] = f"{type(exc).__name__}: {exc}"
        if plots and sc.plots:
            from .plots import make_plots

            suffix = "" if res.status == "complete" else f" ({res.status} at t = {res.t_end:g} s)"
            try:
                units = {v: system.var(v)[1].unit for p in sc.plots for panel in p.panels for v in panel}
                data["plots"] = [str(p.name) for p in make_plots(sc.plots, t, get, out_dir, suffix, res.fault_events, units)]
            except Exception as exc:
                data["plots_error"] = f"{type(exc).__name__}: {exc}"
    if res.profile:
        data["profile"] = res.profile
    for block in ("realtime", "mavlink"):  # a paced run, a run with telemetry
        if getattr(res, block, None) is not None:
            data[block] = getattr(res, block)
    # what this run wrote here: the next run in this folder removes them (prepare), whatever it writes
    data["files"] = sorted(n for n in {*files(sc), *data.get("plots", [])} - {INCOMPLETE_MARKER}
                           if n == METRICS_JSON or (out_dir / n).is_file())
    write_metrics(out_dir / METRICS_JSON, data)
    if res.status in ("complete", "terminated"):  # terminated: a component ended the run, a normal end
        clear_incomplete(out_dir)
    else:
        mark_incomplete(out_dir, f"{res.status}: {res.message}")
    return data


def needed_columns(sc: Scenario) -> list[str]:
    """The variables metrics.json and the plots read after the run."""
    names = list(sc.metrics.variables())
    for p in sc.plots:
        for panel in p.panels:
            names += list(panel)
    return names


def summary_of(sc: Scenario, res) -> dict[str, Any]:
    """metrics.json's run description (the metrics are added by :func:`finish`)."""
    sim_time = res.t_end - sc.start_time
    return {
        "scenario": str(sc.path),
        "name": sc.name,
        "status": res.status,
        "message": res.message,
        "wall_time_s": res.wall_time,
        "simulated_time_s": sim_time,
        "realtime_factor": (sim_time / res.wall_time) if res.wall_time > 0 else None,
        "loop_time_s": res.loop_time,
        "realtime_factor_loop": (sim_time / res.loop_time) if res.loop_time > 0 else None,
        "steps": res.steps_done,
        "steps_planned": res.n_steps,
        "step_s": sc.step,
        "coupling": sc.coupling,
        "order": res.order,
        "init_order": res.init_order,
        "delayed_connections": res.delayed,
        "warnings": res.warnings,
        "checkpoints": res.checkpoints,
        "resumed_from": res.resumed_from,
        "metrics": {},
    }
