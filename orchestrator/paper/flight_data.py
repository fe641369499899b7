"""The flight report's data: its campaigns' designs and rows, the replayed flights of Figs 12-15,
the crash monitor's lines, and the numbers the sensitivity figure and table show.

Layer "data" of the reports' shape (manifest -> campaigns -> data -> statistics -> document):
it imports the manifest, the campaigns and the statistics, never the figures, the document or
the report that assembles them (:mod:`.flight`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .. import api
from ..campaign import table
from ..errors import InputError
from . import flight_stats as st
from .campaigns import (
    CampaignRows,
    Design,
    Runner,
    relative,
    rows_of,
    run_designs,
    same,
    scenario_parameter,
    set_options,
)
from .flight_manifest import FlightManifest
from .report import Series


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
    for sw in m.sweeps:
        run = [v for v in sw.levels if v != sw.baseline]  # the baseline's flights are the [seeds] campaign's first ones
        if run:
            out[sw.name] = ([m.sens_scenario], {sw.key: run, m.seed_key: seeds[:m.sens_seeds]})
    return out


def run_campaigns(m: FlightManifest, runs_dir: Path, *, reuse: bool, builder=None, fmu_dir=None, log=print,
                  show_progress: bool = True) -> dict[str, CampaignRows]:
    """Every campaign of the report through the campaign engine (or, with ``reuse``, the rows a
    previous report left in ``runs_dir``)."""
    designs = {name: Design([(s, t, m.scenario(t, s)) for t in templates for s in m.schemes], grid)
               for name, (templates, grid) in campaign_designs(m).items()}
    return run_designs(designs, Runner(runs_dir, "flight", m.path, "flight", m.workers, m.timeout, m.stop_time, reuse=reuse,
                                       builder=builder, fmu_dir=fmu_dir, log=log, show_progress=show_progress))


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
    identical = all(same(again.get(k), row.get(k)) for k in again)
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


# --------------------------------------------------------------------------- what the runs flew
def parameter_value(m: FlightManifest, key: str, fmu_dir=None) -> tuple[object, str]:
    """(value, where from) of ``comp.var`` in the [seeds] scenario of the first scheme: as the
    scenario sets it ("scenario"), else the FMU's start value ("FMU default"); (None, why) if neither."""
    return scenario_parameter(m.scenario(m.seed_scenario, m.schemes[0]), key, fmu_dir)


def check_baselines(m: FlightManifest, fmu_dir=None) -> None:
    """A sweep's baseline level is not run again only if the [seeds] flights really fly it."""
    for sw in m.sweeps:
        if sw.baseline is None:
            continue
        value, where = parameter_value(m, sw.key, fmu_dir)
        try:
            flies = float(value) == sw.baseline
        except (TypeError, ValueError):
            flies = False
        if not flies:
            raise InputError(f"{m.path}: sensitivity.{sw.name}_baseline = {sw.baseline:g}, but the [seeds] flights fly {sw.key} = "
                             f"{value} ({where}); set it to that value, or remove it to run every level")


def replay_command(m: FlightManifest, camp: CampaignRows, row: dict) -> str:
    """``uavcosim run SCENARIO --set KEY=VALUE ...``: the row's flight again."""
    scheme, template = camp.scheme_of[row["scenario"]]
    swept = [k for k in row if "." in k and k in (*(sw.key for sw in m.sweeps), m.seed_key)]
    stop = f" --stop-time {m.stop_time:g}" if m.stop_time is not None else ""
    return f"uavcosim run {relative(m.scenario(template, scheme))} {set_options(row, swept)}{stop}".strip()


def sensitivity(m: FlightManifest, data: FlightData) -> dict:
    """{sweep: (x label, {scheme: [(level, Table 6 average Summary, % crashed or lost)]})}."""
    out = {}
    seeds = set(m.seeds(m.sens_seeds))
    for sw in m.sweeps:
        by = {}
        for scheme in m.schemes:
            rows = rows_of(data.campaigns[sw.name], scheme) if sw.name in data.campaigns else []
            baseline = [r for r in rows_of(data.campaigns["seeds"], scheme) if r.get(m.seed_key) in seeds]
            pts = []
            for level in sw.levels:
                at = baseline if level == sw.baseline else [r for r in rows if r.get(sw.key) == level]
                oc = st.outcomes(at, m.crash_flag, m.crash_flags)
                pts.append((level * sw.scale, st.summarize(st.column(st.flown(at), f"{m.groups['fitness']}.mean")), oc.not_flown_share))
            by[scheme] = pts
        out[sw.name] = (sw.label, by)
    return out
