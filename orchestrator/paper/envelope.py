"""`uavcosim report --setting flight-faults`: the fault envelope of the flight setting (issue 25).

The third report of the package's one shape, imports one way (tests/orchestrator/test_layout.py):
the manifest (scenarios/flight/report_faults.toml, :mod:`.envelope_manifest`) -> campaign files
in ``OUT/flight-faults/runs/`` run by the campaign engine (:mod:`.campaigns`), stage 1 over every
cell and an adaptive stage 2 where the crash share is uncertain (:mod:`.envelope_data`) ->
statistics (:mod:`.envelope_stats`: Wilson and Newcombe intervals, the lowest level flown) ->
figures (:mod:`.envelope_figures`) and the document with the verdict on Remark 5
(:mod:`.envelope_document`) -> this module, which runs them in that order and writes
``OUT/flight-faults/report.md``, ``figures/``, ``tables/*.csv``.
"""
from __future__ import annotations

import csv
import json
import time
from pathlib import Path

from .. import api
from . import flight_stats as st
from .envelope_data import EnvelopeData, replay_command, run_envelope
from .envelope_document import all_stats, by_level, levels_of, write_document
from .envelope_figures import figure_envelope
from .envelope_manifest import EnvelopeManifest
from .report import _git_note


def run_envelope_report(m: EnvelopeManifest, out_dir: Path, *, command: str, reuse: bool = False, builder=None, fmu_dir=None,
                        log=print, show_progress: bool = True, own_output: Path | None = None) -> Path:
    """Run (or reuse) both stages' campaigns, draw, tabulate, write ``out_dir/report.md``."""
    t0 = time.perf_counter()
    first = m.families[0]
    api.ensure_components(api.load_scenario(m.scenario(first.scenario, m.schemes[0], m.option_sets[0].files)), fmu_dir, builder)
    data = run_envelope(m, out_dir / "runs", reuse=reuse, builder=builder, fmu_dir=fmu_dir, log=log, show_progress=show_progress)
    t1 = time.perf_counter()
    figs = make_figures(m, data, out_dir / "figures")
    write_tables(m, data, out_dir / "tables")
    if not reuse:
        data.phases["replays, figures and tables"] = time.perf_counter() - t1
        data.phases["total"] = time.perf_counter() - t0
    path = write_document(m, data, figs, out_dir, command=command, git_note=_git_note(own_output or out_dir))
    if not reuse:  # timing.json describes the report that ran the campaigns (a --reuse rendering keeps it)
        (out_dir / "timing.json").write_text(json.dumps(data.phases, indent=2) + "\n", encoding="utf-8")
    log(f"flight-faults: report {path} ({time.perf_counter() - t0:.0f} s)")
    return path


def make_figures(m: EnvelopeManifest, data: EnvelopeData, fig_dir: Path) -> list[tuple[str, Path]]:
    fig_dir.mkdir(parents=True, exist_ok=True)
    stats = all_stats(m, data)
    by = {(o.name, d): {s: by_level(stats, o.name, s, d) for s in m.schemes} for o in m.option_sets for d in m.drag}
    sets = [(o.name, o.label) for o in m.option_sets]
    figs = []
    for quantity, stem, caption in (("crash", "envelope_crash_share", "Crash share against the effectiveness level"),
                                    ("fitness", "envelope_fitness", "Fitness of the flights that flew against the effectiveness level")):
        path = fig_dir / f"{stem}.png"
        figure_envelope(by, levels_of(m), sets, m.drag, quantity, path, drag_key=m.drag_key, threshold=m.flies, confidence=m.confidence)
        figs.append((caption, path))
    return figs


def write_tables(m: EnvelopeManifest, data: EnvelopeData, folder: Path) -> None:
    """Every cell's numbers (cells.csv) and every flight that did not fly to the end (crashes.csv)."""
    folder.mkdir(parents=True, exist_ok=True)
    stats = all_stats(m, data)
    with open(folder / "cells.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["family", "case", "option_set", "scheme", m.drag_key, "seeds", "crashed_or_lost", "crash_share_pct",
                    "wilson_lo_pct", "wilson_hi_pct", "fitness_mean", "fitness_sd", "fitness_p5", "fitness_p95", "flags"])
        for c, s in stats.items():
            fit = s.fitness
            w.writerow([c.family, "" if c.case is None else repr(c.case), c.options, c.scheme, repr(c.drag), s.n, s.crashed,
                         "" if s.share is None else f"{s.share:.6g}", f"{s.lo:.6g}", f"{s.hi:.6g}",
                         *("" if v is None else repr(v) for v in (fit.mean, fit.sd, fit.p5, fit.p95)),
                         "; ".join(f"{k}: {v}" for k, v in s.flags.items())])
    with open(folder / "crashes.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["campaign", "run_id", "scenario", "seed", "outcome", "why", "t_end_s", "message", "replay"])
        for name, camp in data.campaigns.items():
            for r in camp.rows:
                o = st.outcome(r, m.crash_flag, m.crash_flags)
                if o.kind != "flew":
                    w.writerow([name, r["run_id"], r["scenario"], r.get(m.seed_key), o.kind, o.why, st.end_time(r), (r.get("message") or "")[:300],
                                replay_command(m, data, name, r)])
