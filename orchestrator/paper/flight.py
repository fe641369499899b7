"""`uavcosim report --setting flight`: the paper's flight test (Tables 6-7, Figs 12-15) over noise seeds.

Data flow: the manifest (scenarios/flight/report.toml) -> campaign files written into
``OUT/flight/runs/`` (the Table 6-7 seeds of every scheme; the other flight scenarios; the noise
and motor-lag sweeps) -> the campaign engine (``uavcosim.campaign``, Dask, one sandbox per
worker) -> its rows (one per flight: status, message, the flattened metrics.json) -> statistics
(:mod:`.flight_stats`), one replayed flight per scheme with results.csv for Figs 12-15
(:mod:`.flight_figures`) -> ``OUT/flight/report.md``, ``figures/``, ``tables/*.csv``.
Every number in the report comes from a campaign row; the replayed flights are checked to give
their row's metrics again.
"""
from __future__ import annotations

import csv
import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import api
from ..campaign import table
from ..errors import InputError
from ..fmi.model_description import read_model_description
from . import flight_stats as st
from .flight_figures import TRACKING_FIGURES, figure_path3d, figure_sensitivity, figure_tracking
from .flight_manifest import FlightManifest
from .report import Series, _git_note


@dataclass
class CampaignRows:
    name: str
    file: Path
    rows: list[dict]
    wall_s: float | None  # when it ran (with --reuse: as the earlier report measured it, if it did)
    scheme_of: dict[str, tuple[str, str]]  # scenario name -> (scheme, scenario template)
    reused: bool = False


@dataclass
class Replay:
    scheme: str
    seed: int
    out_dir: Path
    status: str
    t_end: float  # s, where the flight ended
    identical: bool  # the replay's metrics equal the campaign row's
    series: Series | None


@dataclass
class FlightData:
    campaigns: dict[str, CampaignRows]
    replays: dict[str, Replay] = field(default_factory=dict)
    crash_lines: dict[str, tuple[int, str]] = field(default_factory=dict)  # scheme -> (seed, the crash monitor's log line)
    phases: dict[str, float] = field(default_factory=dict)  # phase -> wall time (s)


# --------------------------------------------------------------------------- campaigns
def campaign_designs(m: FlightManifest) -> dict[str, tuple[list[str], dict[str, list]]]:
    """name -> (scenario templates, grid): what each campaign of the report runs."""
    seeds = m.seeds()
    out = {"seeds": ([m.seed_scenario], {m.seed_key: seeds})}
    if m.case_scenarios:
        out["cases"] = (m.case_scenarios, {m.seed_key: seeds[:m.case_seeds]})
    for name, key, levels, base in (("noise", m.noise_key, m.noise, m.noise_baseline), ("lag", m.lag_key, m.lag, m.lag_baseline)):
        run = [v for v in levels if v != base]  # the baseline's flights are the [seeds] campaign's first ones
        if run:
            out[name] = ([m.sens_scenario], {key: run, m.seed_key: seeds[:m.sens_seeds]})
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def write_campaign_file(path: Path, name: str, scenarios: list[Path], grid: dict[str, list], m: FlightManifest) -> Path:
    """A campaign file (docs/campaigns.md) for the engine: the scenarios by absolute path."""
    lines = [f"# written by uavcosim report --setting flight from {m.path}", f"name = {_toml_value(name)}",
             f"scenarios = {_toml_value([str(s) for s in scenarios])}", f"timeout = {m.timeout!r}", 'keep = "none"']
    if m.stop_time is not None:
        lines.append(f"stop_time = {m.stop_time!r}")
    lines.append("[grid]")
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in grid.items()]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run_campaigns(m: FlightManifest, runs_dir: Path, *, reuse: bool, builder=None, fmu_dir=None, log=print,
                  show_progress: bool = True) -> dict[str, CampaignRows]:
    """Every campaign of the report through the campaign engine (or, with ``reuse``, the rows a
    previous report left in ``runs_dir``)."""
    from ..campaign.engine import run_campaign

    out = {}
    timing = runs_dir.parent / "timing.json"  # the earlier report's phases, for --reuse
    earlier = json.loads(timing.read_text()) if reuse and timing.is_file() else {}
    for name, (templates, grid) in campaign_designs(m).items():
        pairs = [(scheme, t) for t in templates for scheme in m.schemes]
        scenarios = [m.scenario(t, scheme) for scheme, t in pairs]
        scheme_of = {api.load_scenario(p).name: pair for p, pair in zip(scenarios, pairs)}
        file, folder = runs_dir / f"flight_{name}.toml", runs_dir / f"flight_{name}"
        expected = len(scenarios) * math.prod(len(v) for v in grid.values())
        t0 = time.perf_counter()
        if reuse:
            rows = sorted(table.read_journal(folder).values(), key=lambda r: r["run_id"])
            if len(rows) != expected:
                raise InputError(f"{folder}: {len(rows)} rows, expected {expected}; run the report without --reuse")
        else:
            if folder.exists():
                shutil.rmtree(folder)  # a fresh report: never mix rows of an older tree or design
            write_campaign_file(file, f"flight_{name}", scenarios, grid, m)
            log(f"flight: campaign {name}: {expected} flights ({len(scenarios)} scenarios x {expected // len(scenarios)} points)")
            rows = run_campaign(file, folder, workers=m.workers, fmu_dir=fmu_dir, show_progress=show_progress,
                                make_plots=False, builder=builder).rows
        out[name] = CampaignRows(name, file, rows, earlier.get(f"campaign {name}") if reuse else time.perf_counter() - t0,
                                 scheme_of, reused=reuse)
    return out


def rows_of(c: CampaignRows, scheme: str, template: str | None = None) -> list[dict]:
    return [r for r in c.rows if c.scheme_of.get(r["scenario"], ("", ""))[0] == scheme
            and (template is None or c.scheme_of[r["scenario"]][1] == template)]


# --------------------------------------------------------------------------- replays (Figs 12-15)
def replay(m: FlightManifest, scheme: str, row: dict, out_dir: Path, *, reuse: bool = False, builder=None, fmu_dir=None) -> Replay:
    """Run the row's flight again with results.csv (for the figures; with ``reuse``, take the run a
    previous report left in ``out_dir`` if it is that seed's) and check its metrics equal the row's."""
    seed = int(row[m.seed_key])
    previous, marker = out_dir / "metrics.json", out_dir / "replay.json"  # marker: which seed the run folder holds
    if (reuse and previous.is_file() and (out_dir / "results.csv").is_file() and marker.is_file()
            and json.loads(marker.read_text()).get("seed") == seed):
        metrics = json.loads(previous.read_text())
        status, t_end = metrics.get("status", ""), float(metrics.get("simulated_time_s") or 0.0)
    else:
        overrides = {m.seed_key: seed} | ({"simulation.stop_time": m.stop_time} if m.stop_time is not None else {})
        sc = api.load_scenario(m.scenario(m.seed_scenario, scheme), overrides=overrides)
        res = api.run_scenario(sc, out_dir, api.RunOptions(plots=False, builder=builder, fmu_dir=fmu_dir))
        metrics, status, t_end = res.metrics, res.status, res.t_end
        marker.write_text(json.dumps({"seed": seed, "scenario": str(sc.path)}) + "\n", encoding="utf-8")
    again = table.flatten(metrics.get("metrics") or {})
    identical = all(_same(again.get(k), row.get(k)) for k in again)
    csv_path = out_dir / "results.csv"
    series = Series(csv_path) if csv_path.is_file() and csv_path.stat().st_size else None
    return Replay(scheme, seed, out_dir, status, t_end, identical, series)


def name_unnamed_flags(m: FlightManifest, seeds: CampaignRows, runs_dir: Path, *, builder=None, fmu_dir=None) -> dict[str, tuple[int, str]]:
    """When a scheme's crashes name no flag (a run's message need not quote the FMU's log), run its
    first such flight again and take the crash monitor's line from that run's warnings."""
    out = {}
    for scheme in m.schemes:
        row = next((r for r in rows_of(seeds, scheme) if st.outcome(r, m.crash_flag, m.crash_flags).why == st.FLAG_NOT_NAMED), None)
        if row is None:
            continue
        seed = int(row[m.seed_key])
        overrides = {m.seed_key: seed} | ({"simulation.stop_time": m.stop_time} if m.stop_time is not None else {})
        sc = api.load_scenario(m.scenario(m.seed_scenario, scheme), overrides=overrides)
        res = api.run_scenario(sc, runs_dir / f"crash_{scheme}", api.RunOptions(plots=False, builder=builder, fmu_dir=fmu_dir, results_csv=False))
        line = next((w for w in reversed(res.metrics.get("warnings") or []) if st.FLAG_RE.search(w)), None)
        if line is not None:
            out[scheme] = (seed, line[line.index("crash flag"):] if "crash flag" in line else line)
    return out


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def make_figures(m: FlightManifest, data: FlightData, fig_dir: Path) -> list[tuple[str, Path]]:
    fig_dir.mkdir(parents=True, exist_ok=True)
    series = {s: r.series for s, r in data.replays.items() if r.series is not None}
    seeds = {s: r.seed for s, r in data.replays.items()}
    figs = []
    if series:
        for stem, title, unit, rows in TRACKING_FIGURES:
            path = fig_dir / f"{stem}.png"
            figure_tracking(series, seeds, title, unit, rows, path)
            figs.append((title, path))
        path = fig_dir / "fig15_path3d.png"
        figure_path3d(series, seeds, m.gazebo, path)
        figs.append(("3-D path with the gazebo's bounds (Fig 15)", path))
    path = fig_dir / "sensitivity.png"
    figure_sensitivity(sensitivity(m, data), path)
    figs.append(("Sensitivity to the noise level and the motor lag", path))
    return figs


def sensitivity(m: FlightManifest, data: FlightData) -> dict:
    """{sweep: (x label, {scheme: [(level, Table 6 average Summary, % crashed or lost)]})}."""
    out = {}
    seeds = set(m.seeds(m.sens_seeds))
    for name, key, xlabel, scale, levels, base in (
            ("noise", m.noise_key, f"noise multiplier ({m.noise_key}) [1]", 1.0, m.noise, m.noise_baseline),
            ("lag", m.lag_key, f"motor lag ({m.lag_key}) [ms]", 1000.0, m.lag, m.lag_baseline)):
        by = {}
        for scheme in m.schemes:
            rows = rows_of(data.campaigns[name], scheme) if name in data.campaigns else []
            baseline = [r for r in rows_of(data.campaigns["seeds"], scheme) if r.get(m.seed_key) in seeds]
            pts = []
            for level in levels:
                at = baseline if level == base else [r for r in rows if r.get(key) == level]
                oc = st.outcomes(at, m.crash_flag, m.crash_flags)
                pts.append((level * scale, st.summarize(st.column(st.flown(at), f"{m.groups['fitness']}.mean")), oc.not_flown_share))
            by[scheme] = pts
        out[name] = (xlabel, by)
    return out


# --------------------------------------------------------------------------- the whole setting
def run_flight_report(m: FlightManifest, out_dir: Path, *, command: str, reuse: bool = False, builder=None,
                      fmu_dir=None, log=print, show_progress: bool = True, own_output: Path | None = None) -> Path:
    """Run (or reuse) every campaign, replay one flight per scheme, draw, write ``out_dir/report.md``.
    ``own_output`` (default ``out_dir``): the folder the whole command writes, whose files the
    report's "clean tree" note does not count as changes (``uavcosim report --out DIR`` writes the
    paper's report into DIR before this one into DIR/flight)."""
    from .flight_document import write_document

    runs_dir = out_dir / "runs"
    t0 = time.perf_counter()
    api.ensure_components(api.load_scenario(m.scenario(m.seed_scenario, m.schemes[0])), fmu_dir, builder)
    check_baselines(m, fmu_dir)  # before any flight: a wrong baseline would make the sweeps' points wrong
    campaigns = run_campaigns(m, runs_dir, reuse=reuse, builder=builder, fmu_dir=fmu_dir, log=log, show_progress=show_progress)
    data = FlightData(campaigns, phases={f"campaign {k}": c.wall_s for k, c in campaigns.items() if c.wall_s is not None and not c.reused})
    t1 = time.perf_counter()
    for scheme in m.schemes:
        rows = rows_of(campaigns["seeds"], scheme)
        row = st.representative(rows, f"{m.groups['fitness']}.mean") or st.longest(rows)
        if row is not None:
            data.replays[scheme] = replay(m, scheme, row, runs_dir / f"replay_{scheme}", reuse=reuse, builder=builder, fmu_dir=fmu_dir)
    data.crash_lines = name_unnamed_flags(m, campaigns["seeds"], runs_dir, builder=builder, fmu_dir=fmu_dir)
    t2 = time.perf_counter()
    data.phases["replays (Figs 12-15, crash flags)"] = t2 - t1
    figs = make_figures(m, data, out_dir / "figures")
    write_tables(m, data, out_dir / "tables")
    data.phases["figures and tables"] = time.perf_counter() - t2
    data.phases["total"] = time.perf_counter() - t0
    path = write_document(m, data, figs, out_dir, command=command, git_note=_git_note(own_output or out_dir))
    if not reuse:  # timing.json describes the report that ran the campaigns (a --reuse rendering keeps it)
        (out_dir / "timing.json").write_text(json.dumps(data.phases, indent=2) + "\n", encoding="utf-8")
    log(f"flight: report {path} ({data.phases['total']:.0f} s)")
    return path


def parameter_value(m: FlightManifest, key: str, fmu_dir=None) -> tuple[object, str]:
    """(value, where from) of ``comp.var`` in the [seeds] scenario of the first scheme: as the
    scenario sets it ("scenario"), else the FMU's start value ("FMU default"); (None, why) if neither."""
    sc = api.load_scenario(m.scenario(m.seed_scenario, m.schemes[0]))
    comp, _, var = key.partition(".")
    spec = sc.components.get(comp)
    if spec is None:
        return None, f"no component '{comp}'"
    values = spec.start_values()
    if var in values:
        return values[var], "scenario"
    name = spec.variables.get(var, var)
    try:
        md = read_model_description(spec.resolve_fmu(fmu_dir))
    except InputError as exc:  # the report still says what it could not read
        return None, f"FMU not readable: {exc}"
    v = next((v for v in md.modelVariables if v.name == name), None)
    return (None, f"no variable '{name}' in {spec.fmu}") if v is None else (v.start, "FMU default")


def check_baselines(m: FlightManifest, fmu_dir=None) -> None:
    """A sweep's baseline level is not run again only if the [seeds] flights really fly it."""
    for name, key, base in (("noise", m.noise_key, m.noise_baseline), ("lag", m.lag_key, m.lag_baseline)):
        if base is None:
            continue
        value, where = parameter_value(m, key, fmu_dir)
        try:
            same = float(value) == base
        except (TypeError, ValueError):
            same = False
        if not same:
            raise InputError(f"{m.path}: sensitivity.{name}_baseline = {base:g}, but the [seeds] flights fly {key} = {value} ({where}); "
                             f"set it to that value, or remove it to run every level")


def write_tables(m: FlightManifest, data: FlightData, folder: Path) -> None:
    """Small CSVs beside the report, so a checked-in report keeps the numbers its tables came from:
    one row per flight of the Table 6-7 campaign (the columns the tables use), and every crash."""
    folder.mkdir(parents=True, exist_ok=True)
    c = data.campaigns["seeds"]
    cols = [m.seed_key, "status"] + [f"{m.groups[g]}.{a}" for g in ("fitness", "fitness_estimate") for a in ("x", "y", "z", "mean")]
    cols += [f"{m.groups[g]}.{a}.{q}" for g in ("step_response", "step_response_estimate") for a in "xyz"
             for q in ("rise_10", "rise_90", "peak_time", "overshoot")]
    with open(folder / "flights.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["scheme"] + cols)
        for scheme in m.schemes:
            for r in rows_of(c, scheme):
                w.writerow([scheme] + [table._csv_cell(r.get(k)) for k in cols])
    with open(folder / "crashes.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["campaign", "scenario", "seed", "outcome", "why", "message", "replay"])
        for name, camp in data.campaigns.items():
            for r in camp.rows:
                o = st.outcome(r, m.crash_flag, m.crash_flags)
                if o.kind != "flew":
                    w.writerow([name, r["scenario"], r.get(m.seed_key), o.kind, o.why, (r.get("message") or "")[:300],
                                replay_command(m, camp, r)])


def replay_command(m: FlightManifest, camp: CampaignRows, row: dict) -> str:
    """``uavcosim run SCENARIO --set KEY=VALUE ...``: the row's flight again."""
    scheme, template = camp.scheme_of[row["scenario"]]
    path = m.scenario(template, scheme)
    try:
        path = path.relative_to(Path.cwd())
    except ValueError:
        pass
    swept = [k for k in row if "." in k and k in _swept_keys(m)]
    sets = " ".join(f"--set {k}={row[k]!r}" if not isinstance(row[k], int) else f"--set {k}={row[k]}" for k in swept)
    stop = f" --stop-time {m.stop_time:g}" if m.stop_time is not None else ""
    return f"uavcosim run {path} {sets}{stop}".strip()


def _swept_keys(m: FlightManifest) -> tuple[str, ...]:
    return (m.noise_key, m.lag_key, m.seed_key)
