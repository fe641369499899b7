"""`uavcosim report --setting flight-faults --seeds 1` end to end on the real flight scenarios and
FMUs, with the checked-in fault-envelope manifest cut to a few cases (levels 100 and 40 %, one
rotor at 25 %, the multiple-fault profile; k_r 0.02 and 0.001; all four option sets: 64 flights):
the report, its figures and tables exist, its crash shares are the campaign rows' outcomes, every
flight that did not fly is in crashes.csv and its replay command gives the row's metrics, and
`--reuse` renders the same tables without running. The whole design is the same code with longer
lists (tests/orchestrator/test_envelope.py checks its size and its adaptive stage)."""
import csv
import json
import math
import re
import shlex
from pathlib import Path

import pytest
from _e2e import uavcosim

from uavcosim.campaign.table import flatten, read_journal
from uavcosim.paper.envelope_stats import wilson

ROOT = Path(__file__).resolve().parents[2]
FLIGHT = ROOT / "scenarios" / "flight"


def _small_manifests(folder: Path) -> Path:
    """A paper manifest whose flight-faults setting names a cut-down copy of the checked-in one."""
    text = (FLIGHT / "report_faults.toml").read_text()
    text = text.replace("values = [1.0, 0.7, 0.5, 0.4, 0.3, 0.2, 0.1]", "values = [1.0, 0.4]")
    text = text.replace("values = [0.5, 0.25]", "values = [0.25]").replace("values = [0.02, 0.005, 0.001]", "values = [0.02, 0.001]")
    text = text.replace('scenario = "{scheme}_', f'scenario = "{FLIGHT.as_posix()}/{{scheme}}_')
    (folder / "faults.toml").write_text(text)
    paper = (ROOT / "scenarios" / "paper" / "report.toml").read_text()
    paper = paper.replace('manifest = "../flight/report_faults.toml"', f'manifest = "{(folder / "faults.toml").as_posix()}"')
    paper = paper.replace('manifest = "../flight/report.toml"', f'manifest = "{(FLIGHT / "report.toml").as_posix()}"')
    (folder / "paper.toml").write_text(paper)
    return folder / "paper.toml"


@pytest.fixture(scope="module")
def envelope(tmp_path_factory):
    folder = tmp_path_factory.mktemp("envelope")
    manifest = _small_manifests(folder)
    proc = uavcosim("report", "--manifest", manifest, "--setting", "flight-faults", "--seeds", "1", "--out", folder / "out", timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return folder / "out" / "flight-faults", manifest


def _rows(out: Path) -> dict[str, list[dict]]:
    return {d.name.removeprefix("faults_"): sorted(read_journal(d).values(), key=lambda r: r["run_id"])
            for d in sorted((out / "runs").iterdir()) if d.is_dir() and d.name.startswith("faults_")}


def section(text: str, heading: str) -> str:
    return text.split(f"\n{heading}", 1)[1].split("\n## ", 1)[0]


def table_rows(part: str) -> list[list[str]]:
    return [[c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))] for line in part.splitlines()
            if line.startswith("| ") and not line.startswith("| ---")]


def test_every_cell_flew_once_per_option_set_and_drag_and_the_report_is_whole(envelope):
    out, _ = envelope
    rows = _rows(out)
    assert sorted(rows) == sorted(f"{f}_{g}" for f in ("levels", "rotor", "profile") for g in ("today_desat", "hold_project"))
    assert sum(len(r) for r in rows.values()) == 2 * 4 * (2 + 1 + 1) * 2  # schemes x sets x cases x drag, one seed
    assert {r["plant.k_r"] for r in rows["levels_today_desat"]} == {0.02, 0.001}
    assert {r["mixer.desaturation"] for r in rows["rotor_today_desat"]} == {0, 1}
    text = (out / "report.md").read_text()
    for heading in ("## Verdict: the paper's Remark 5 in flight", "## Runs", "## The lowest level each combination flies",
                    "## Crash share and fitness", "## Crash flags and times", "## Reproduce"):
        assert heading in text
    for name in ("envelope_crash_share.png", "envelope_fitness.png"):
        assert (out / "figures" / name).stat().st_size > 10_000 and f"](figures/{name})" in text
    assert re.search(r"\*\*(Remark 5 holds in flight|The opposite of Remark 5|Mixed|Remark 5 is not borne out in flight)", text)


def test_crash_shares_are_the_rows_outcomes(envelope):
    out, _ = envelope
    rows = _rows(out)["levels_today_desat"]
    with open(out / "tables" / "cells.csv") as f:
        cells = {(c["case"], c["option_set"], c["scheme"], c["plant.k_r"]): c for c in csv.DictReader(f) if c["family"] == "levels"}
    for r in rows:
        scheme = "nas" if "nas" in r["scenario"] else "cas"
        c = cells[(repr(r["faults.effectiveness_p.events[0].k"]), ["today", "desat"][r["mixer.desaturation"]], scheme, repr(r["plant.k_r"]))]
        crashed = int(r["status"] != "complete")
        assert (int(c["seeds"]), int(c["crashed_or_lost"])) == (1, crashed)
        assert float(c["wilson_hi_pct"]) == pytest.approx(100 * wilson(crashed, 1)[1], abs=1e-3)
        if not crashed:
            assert float(c["fitness_mean"]) == r["position_fitness.mean"]
    text = (out / "report.md").read_text()
    share = {(c[0], c[1]): c for c in table_rows(section(text, "### plant.k_r = 0.02 N m s"))}
    nas100 = next(r for r in rows if "nas" in r["scenario"] and r["faults.effectiveness_p.events[0].k"] == 1.0
                  and r["mixer.desaturation"] == 0 and r["plant.k_r"] == 0.02)
    assert share[("100 % effectiveness", "today")][2].startswith(f"{int(nas100['status'] != 'complete')}/1 = ")


def test_crashes_csv_lists_every_flight_that_did_not_fly_and_its_replay_gives_the_rows_metrics(envelope, tmp_path):
    out, _ = envelope
    expected = {(name, r["scenario"], str(r["sensors.seed"]), r["run_id"]) for name, rows in _rows(out).items()
                for r in rows if r["status"] != "complete"}
    with open(out / "tables" / "crashes.csv") as f:
        listed = list(csv.DictReader(f))
    assert len(listed) == len(expected) > 0  # at 40 % and in the profile some flights crash (docs/flight-test.md)
    assert {(c["campaign"], c["scenario"], c["seed"], c["run_id"]) for c in listed} == expected
    crash = listed[-1]  # the last campaign's: an option set beyond today's
    argv = shlex.split(crash["replay"])
    assert argv[:2] == ["uavcosim", "run"]
    proc = uavcosim(*argv[1:], "--out", tmp_path / "run", "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr[-2000:]
    again = flatten(json.loads((tmp_path / "run" / "metrics.json").read_text())["metrics"])
    row = next(r for r in _rows(out)[crash["campaign"]] if r["run_id"] == crash["run_id"])
    for k, v in again.items():
        assert row.get(k) == v or (isinstance(v, float) and math.isnan(v) and math.isnan(row[k])), k


def test_reuse_renders_the_same_tables_without_running(envelope):
    out, manifest = envelope
    before = (out / "report.md").read_text()
    proc = uavcosim("report", "--manifest", manifest, "--setting", "flight-faults", "--seeds", "1", "--out", out.parent, "--reuse")
    assert proc.returncode == 0, proc.stderr[-3000:]
    after = (out / "report.md").read_text()
    assert "(reused: --reuse)" in after
    for heading in ("## The lowest level", "## Crash share and fitness", "## Crash flags and times", "## Verdict"):
        assert section(after, heading) == section(before, heading)
