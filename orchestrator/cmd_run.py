"""``uavcosim run SCENARIO``: run a scenario and write results.csv, metrics.json, fault events and plots.

Library entry point: :func:`run_scenario`. Exit codes: 0 complete, 1 failed (an FMU error),
3 diverged, 2 bad input.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .errors import InputError, RunError
from .scenario import COUPLINGS, Scenario, apply_overrides, load_scenario, resolve_fmu_dir

EXIT_DIVERGED = 3


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml) or SSP package (.ssp)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: results/<scenario-stem>/)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter/start value (repeatable); VALUE is a TOML value")
    p.add_argument("--step", type=float, metavar="H", help="macro step in s (overrides simulation.step)")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time in s (overrides simulation.stop_time)")
    p.add_argument("--coupling", choices=COUPLINGS, help="coupling algorithm (overrides simulation.coupling)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components are found (default: $UAVCOSIM_FMU_DIR or build/fmus)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary (errors still go to stderr)")
    p.add_argument("--profile", action="store_true", help="measure time inside FMI calls vs the master's own overhead")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")


def ensure_components(sc: Scenario, fmu_dir) -> None:
    """Build (or find up to date) every bare-named component that is one of ours, then insist
    that every bare-named FMU exists. Rebuilding is a no-op when sources are unchanged (a few ms),
    so a stale FMU is never run after the sources changed."""
    fmu_dir = resolve_fmu_dir(fmu_dir)
    builtin = sorted({c.builtin for c in sc.components.values() if c.builtin})
    if not builtin:
        return
    try:
        from .cmd_build import ensure_built  # the only place that knows how to build our components
    except ImportError:
        ensure_built = None
    if ensure_built is not None:
        ensure_built(builtin, Path(fmu_dir))
    missing = sorted({c.builtin for c in sc.components.values() if c.builtin and not c.resolve_fmu(fmu_dir).is_file()})
    if missing:
        raise InputError(
            f"{sc.path}: component FMU(s) {', '.join(missing)} not found in {fmu_dir}; run `uavcosim build` first "
            "(or pass --fmu-dir / set UAVCOSIM_FMU_DIR)"
        )


def run_scenario(
    scenario: Scenario | str | Path,
    out_dir: Path | str | None = None,
    *,
    fmu_dir=None,
    sets: list[str] | None = None,
    step: float | None = None,
    stop_time: float | None = None,
    coupling: str | None = None,
    progress=None,
    profile: bool = False,
    plots: bool = True,
    warn=None,
    build: bool = True,
):
    """Load, check, run; write results, metrics.json, fault events and plots. Returns (RunResult, metrics dict)."""
    from . import metrics as _metrics
    from .master import Master
    from .results import METRICS_JSON, clear_incomplete, mark_incomplete, write_metrics
    from .system import load_system

    if isinstance(scenario, Scenario):
        sc = scenario
    elif Path(scenario).suffix == ".ssp":  # an SSP package (uavcosim.ssp; e.g. from `uavcosim export-ssp`)
        from .ssp import load_ssp

        sc = load_ssp(scenario)
    else:
        sc = load_scenario(scenario)
    apply_overrides(sc, step=step, stop_time=stop_time, coupling=coupling, sets=sets)
    if out_dir is None:
        out_dir = Path("results") / sc.path.stem
    out_dir = Path(out_dir)
    if build:
        ensure_components(sc, fmu_dir)
    system = load_system(sc, fmu_dir)
    master = Master(system, out_dir, profile=profile, progress=progress, warn=warn)
    out_dir.mkdir(parents=True, exist_ok=True)
    from .results import FAULT_EVENTS_CSV, RESULTS_CSV

    for stale in [RESULTS_CSV, FAULT_EVENTS_CSV, METRICS_JSON] + [p.file for p in sc.plots]:
        (out_dir / stale).unlink(missing_ok=True)  # never leave a previous run's files beside this one's
    mark_incomplete(out_dir, "run in progress (or interrupted)")
    try:
        res = master.run()
    except BaseException as exc:  # interrupted (Ctrl-C) or an internal error: results.csv keeps the rows so far
        write_metrics(out_dir / METRICS_JSON, {"scenario": str(sc.path), "name": sc.name, "status": "failed",
                                               "message": f"interrupted: {type(exc).__name__}: {exc}"})
        mark_incomplete(out_dir, f"interrupted: {type(exc).__name__}: {exc}")
        raise

    sim_time = res.t_end - sc.start_time
    data = {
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
        "metrics": {},
    }
    if len(res.data):
        t = res.data[:, 0]
        cols = {c: i for i, c in enumerate(res.columns)}

        def get(name: str) -> np.ndarray:
            return res.data[:, cols[system.column(name)]]

        try:
            data["metrics"] = _metrics.compute(sc.metrics, t, get)
        except Exception as exc:  # a metric must never hide the run's outcome
            data["metrics_error"] = f"{type(exc).__name__}: {exc}"
        if plots and sc.plots:
            from .plots import make_plots

            suffix = "" if res.status == "complete" else f" ({res.status} at t = {res.t_end:g} s)"
            try:
                data["plots"] = [str(p.name) for p in make_plots(sc.plots, t, get, out_dir, suffix, res.fault_events)]
            except Exception as exc:
                data["plots_error"] = f"{type(exc).__name__}: {exc}"
    if res.profile:
        data["profile"] = res.profile
    write_metrics(out_dir / METRICS_JSON, data)
    if res.status == "complete":
        clear_incomplete(out_dir)
    else:
        mark_incomplete(out_dir, f"{res.status}: {res.message}")
    return res, data


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _factor(x) -> str:
    return "—" if x is None else f"{x:.1f}x"


def summary(data: dict, out_dir: Path) -> str:
    lines = [
        f"scenario   {data['name']}  ({data['scenario']})",
        f"status     {data['status']}" + (f": {data['message'].splitlines()[0]}" if data["message"] and data["status"] != "complete" else ""),
        f"simulated  {data['simulated_time_s']:.6g} s in {data['steps']} steps of {data['step_s']:g} s ({data['coupling']}; order {', '.join(data['order'])})",
        f"wall time  {data['wall_time_s']:.3f} s   realtime factor {_factor(data['realtime_factor'])}"
        f" (stepping loop alone: {data['loop_time_s']:.3f} s, {_factor(data['realtime_factor_loop'])})",
    ]
    if data.get("delayed_connections") and data["coupling"] == "gauss-seidel":
        lines.append(f"delayed    {'; '.join(data['delayed_connections'])} (one macro step each)")
    m = data.get("metrics") or {}
    rows: list[tuple[str, str]] = []
    for group, vals in m.items():
        if group == "final":
            for k, v in vals.items():
                rows.append((f"final {k}", _fmt(v)))
            continue
        for k, v in vals.items():
            if k in ("window", "samples"):
                continue
            if isinstance(v, dict):  # one line per pair: whole run, then the max in each window
                windows = "".join(f"  [{w['window'][0]:g}, {w['window'][1]:g}] max {_fmt(w['max'])}" for w in v.get("windows", []))
                rows.append((f"{group}.{k}", f"rms {_fmt(v.get('rms'))}  max {_fmt(v.get('max'))}" + (f"  |{windows}" if windows else "")))
            else:
                rows.append((f"{group}.{k}", _fmt(v)))
    if rows:
        width = max(len(a) for a, _ in rows)
        lines.append("metrics")
        lines += [f"  {a.ljust(width)}  {b}" for a, b in rows]
    if data.get("profile"):
        p = data["profile"]
        lines.append(f"profile    FMU calls {p['fmu_us_per_step']:.1f} us/step, master overhead {p['overhead_us_per_step']:.1f} us/step")
    lines.append(f"output     {out_dir}")
    return "\n".join(lines)


def run(args) -> int:
    from .progress import Progress

    out = Path(args.out) if args.out else Path("results") / Path(args.scenario).stem
    quiet = args.quiet
    prog = Progress(label=Path(args.scenario).stem, enabled=not quiet)
    warn = None if quiet else (lambda msg: print(f"uavcosim run: warning: {msg}", file=sys.stderr))
    try:
        res, data = run_scenario(
            args.scenario, out, fmu_dir=args.fmu_dir, sets=args.set, step=args.step, stop_time=args.stop_time,
            coupling=args.coupling, progress=prog, profile=args.profile, plots=not args.no_plots, warn=warn,
        )
    finally:
        prog.close()
    if not quiet:
        print(summary(data, out))
    if res.status == "failed":
        raise RunError(f"{res.message}\n(results up to t = {res.t_end:g} s are in {out}; metrics.json says status 'failed')")
    if res.status == "diverged":
        print(f"uavcosim run: {res.message}; results up to the divergence are in {out}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0
