"""`uavcosim report --setting flight`: the paper's flight test (Tables 6-7, Figs 12-15) over noise seeds.

Data flow, one module per layer, imports one way (tests/orchestrator/test_layout.py holds it):
the manifest (scenarios/flight/report.toml, :mod:`.flight_manifest`) -> campaign files written
into ``OUT/flight/runs/`` and run by the campaign engine (:mod:`.campaigns`: Dask, one sandbox
per worker) -> the data (:mod:`.flight_data`: the rows, one per flight, and one replayed flight
per scheme with results.csv) -> statistics (:mod:`.flight_stats`) -> figures
(:mod:`.flight_figures`) and the document (:mod:`.flight_document`) -> this module, which runs
them in that order and writes ``OUT/flight/report.md``, ``figures/``, ``tables/*.csv``.
Every number in the report comes from a campaign row; the replayed flights are checked to give
their row's metrics again.
"""
from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from .. import api
from ..campaign import table
from . import flight_stats as st
from .campaigns import rows_of
from .flight_data import FlightData, check_baselines, name_unnamed_flags, replay, replay_command, run_campaigns
from .flight_document import write_document
from .flight_figures import make_figures
from .flight_manifest import FlightManifest
from .report import _git_note


# --------------------------------------------------------------------------- the whole setting
def run_flight_report(m: FlightManifest, out_dir: Path, *, command: str, reuse: bool = False, builder=None,
                      fmu_dir=None, log=print, show_progress: bool = True, own_output: Path | None = None) -> Path:
    """Run (or reuse) every campaign, replay one flight per scheme, draw, write ``out_dir/report.md``.
    ``own_output`` (default ``out_dir``): the folder the whole command writes, whose files the
    report's "clean tree" note does not count as changes (``uavcosim report --out DIR`` writes the
    paper's report into DIR before this one into DIR/flight)."""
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
