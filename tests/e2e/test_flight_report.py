"""`uavcosim report --setting flight --seeds 1` end to end: the checked-in flight manifest with one
seed per scheme, per sensitivity point and per other scenario, on the real flight scenarios (32
flights). The report, its figures and its tables must exist, and its numbers must be the campaign
rows' (which are what `uavcosim run ... --set sensors.seed=N` gives: checked too); `--reuse`
renders the same tables again without running.
"""
import csv
import json
import math
import re

import pytest
from _e2e import uavcosim

from uavcosim.campaign.table import flatten, read_journal
from uavcosim.paper import flight_stats as st

FIGURES = ("fig12_rates.png", "fig13_angles.png", "fig14_positions.png", "fig15_path3d.png", "sensitivity.png")


@pytest.fixture(scope="module")
def flight_report(tmp_path_factory):
    """The documented command at its smallest: one seed per scheme, per sweep point and per other scenario."""
    out = tmp_path_factory.mktemp("flight_report")
    proc = uavcosim("report", "--setting", "flight", "--seeds", "1", "--out", out, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "flight"


def seed_rows(out, scheme):
    rows = sorted(read_journal(out / "runs" / "flight_seeds").values(), key=lambda r: r["run_id"])
    return [r for r in rows if r["scenario"] == f"flight_{scheme}_nominal"]


def section_rows(text, heading):
    """The table rows (cells) of the section whose heading starts with ``heading``."""
    part = text.split(f"\n{heading}", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in part.splitlines()
            if line.startswith("| ") and not line.startswith("| ---")]


def test_report_tables_and_figures_exist_and_are_referenced(flight_report):
    text = (flight_report / "report.md").read_text()
    for heading in ("## Verdict", "## Table 6", "## Table 7", "## Outcomes", "## Sensitivity", "## Uncertain parameters", "## Figures 12-15"):
        assert heading in text
    for name in FIGURES:
        assert (flight_report / "figures" / name).stat().st_size > 10_000, name
        assert f"](figures/{name})" in text
    assert (flight_report / "tables" / "flights.csv").is_file() and (flight_report / "tables" / "crashes.csv").is_file()
    timing = json.loads((flight_report / "timing.json").read_text())
    assert set(timing) >= {"campaign seeds", "campaign noise", "campaign lag", "campaign drag", "replays (Figs 12-15, crash flags)", "total"}


@pytest.mark.parametrize("scheme", ["nas", "cas"])
def test_table_numbers_are_the_campaign_rows(flight_report, scheme):
    rows = seed_rows(flight_report, scheme)
    assert [r["sensors.seed"] for r in rows] == [1]
    flew = st.flown(rows)
    text = (flight_report / "report.md").read_text()
    table6 = {cells[0]: cells for cells in section_rows(text, "## Table 6")}
    col = table6["axis"].index(f"{scheme.upper()} true position")
    for axis, key in (("x", "x"), ("y", "y"), ("z", "z"), ("average", "mean")):
        assert table6[axis][col] == st.fmt_summary(st.summarize([r[f"position_fitness.{key}"] for r in flew]))
        assert table6[axis][col + 1] == st.fmt_summary(st.summarize([r[f"position_fitness_estimate.{key}"] for r in flew]))
    table7 = section_rows(text, "## Table 7")
    rise90 = next(c for c in table7 if c[:2] == ["x", "rise to 90 %"])
    assert rise90[col + 1] == st.fmt_summary(st.summarize([r["step_response.x.rise_90"] for r in flew]), 3)
    outcome = {c[0]: c for c in section_rows(text, "## Outcomes")}[scheme.upper()]
    assert outcome[1:3] == [str(len(rows)), str(len(flew))]


@pytest.mark.parametrize("scheme", ["nas", "cas"])
def test_replayed_flight_has_its_rows_metrics_and_the_replay_command_gives_them_too(flight_report, tmp_path, scheme):
    replay = json.loads((flight_report / "runs" / f"replay_{scheme}" / "metrics.json").read_text())
    seed = int(re.search(rf"^- {scheme.upper()}: .*?seed (\d+) \(", (flight_report / "report.md").read_text(), re.M).group(1))
    row = next(r for r in seed_rows(flight_report, scheme) if r["sensors.seed"] == seed)
    for k, v in flatten(replay["metrics"]).items():
        assert row.get(k) == v or (isinstance(v, float) and math.isnan(v) and math.isnan(row[k])), k
    # the replay command the report prints, as a user runs it
    proc = uavcosim("run", f"scenarios/flight/{scheme}_nominal.toml", "--set", f"sensors.seed={seed}", "--out", tmp_path / "run",
                    "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr[-2000:]
    again = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert again["metrics"] == replay["metrics"]


def test_the_drag_sweep_and_the_uncertain_drag_and_disturbance_are_in_the_report(flight_report):
    text = (flight_report / "report.md").read_text()
    uncertain = {c[0]: c for c in section_rows(text, "## Uncertain parameters")}
    assert uncertain["`plant.k_r`"][2:] == ["0.02 (FMU default)", "0.02, 0.005, 0.001"]
    assert uncertain["`plant.delta`"][3] == "no" and uncertain["`plant.delta`"][2].startswith("0.2 ")
    sens = section_rows(text, "## Sensitivity")
    drag = [c for c in sens if c[0] == "rotational drag (plant.k_r) [N m s]"]
    assert [c[1] for c in drag] == ["0.02", "0.005", "0.001"]
    rows = read_journal(flight_report / "runs" / "flight_drag").values()
    assert sorted({r["plant.k_r"] for r in rows}) == [0.001, 0.005]  # 0.02: the [seeds] flights


def test_crashes_csv_lists_every_flight_that_did_not_fly(flight_report):
    with open(flight_report / "tables" / "crashes.csv") as f:
        listed = {(r["campaign"], r["scenario"], r["seed"]) for r in csv.DictReader(f)}
    expected = set()
    for name in ("seeds", "cases", "noise", "lag", "drag"):
        for r in read_journal(flight_report / "runs" / f"flight_{name}").values():
            if r["status"] != "complete":
                expected.add((name, r["scenario"], str(r["sensors.seed"])))
    assert listed == expected


def test_reuse_renders_the_same_tables_without_running(flight_report):
    before = (flight_report / "report.md").read_text()
    proc = uavcosim("report", "--setting", "flight", "--seeds", "1", "--out", flight_report.parent, "--reuse")
    assert proc.returncode == 0, proc.stderr[-3000:]
    after = (flight_report / "report.md").read_text()
    assert "(reused: --reuse)" in after
    for heading in ("## Table 6", "## Table 7", "## Outcomes"):
        assert section_rows(after, heading) == section_rows(before, heading)
