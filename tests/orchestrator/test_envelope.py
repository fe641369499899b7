"""The fault envelope's statistics, designs and verdict (orchestrator/paper/envelope_*.py) on
made-up rows: the intervals against published values, the adaptive second stage, the lowest
level flown and the words of the verdict, which must follow the numbers either way."""
from pathlib import Path

import pytest

from uavcosim.errors import InputError
from uavcosim.paper import envelope_stats as es
from uavcosim.paper.campaigns import CampaignRows
from uavcosim.paper.envelope_data import Cell, EnvelopeData, groups, replay_command, sort_cells, stage1, stage2
from uavcosim.paper.envelope_document import verdict
from uavcosim.paper.envelope_manifest import load_envelope_manifest

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = ROOT / "scenarios" / "flight" / "report_faults.toml"
LEVEL = "faults.effectiveness_p.events[0].k"


def test_wilson_interval_matches_the_published_values():
    lo, hi = es.wilson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(3.8415 / 23.8415, abs=1e-4)  # z^2 / (n + z^2)
    assert es.wilson(10, 20) == pytest.approx((0.2993, 0.7007), abs=1e-4)
    assert es.wilson(20, 20)[1] == 1.0 and es.wilson(0, 0) == (0.0, 1.0)


def test_newcombe_difference_interval_matches_newcombe_1998():
    d, lo, hi = es.newcombe(56, 70, 48, 80)  # Newcombe (1998), Stat Med 17:873, method 10: 0.0524 to 0.3339
    assert d == pytest.approx(0.2) and lo == pytest.approx(0.0524, abs=1e-4) and hi == pytest.approx(0.3339, abs=1e-4)


def _stats(crashed: int, n: int = 20) -> es.CellStats:
    rows = [{"status": "terminated", "message": "crash flag 2 (position rate) at t = 13.5 s", "simulated_time_s": 13.5}] * crashed
    rows += [{"status": "complete", "position_fitness.mean": 95.0}] * (n - crashed)
    return es.cell_stats(rows, "final.safety.crash_flag", {2: "position rate"}, "position_fitness.mean")


def test_cell_stats_and_the_lowest_level_flown_stops_at_the_first_gap():
    s = _stats(3)
    assert (s.n, s.crashed, s.share, s.flags) == (20, 3, 15.0, {"position rate": 3}) and s.crash_time.mean == 13.5
    assert s.fitness.n == 17 and not s.flies(95.0) and _stats(1).flies(95.0)  # 19/20 = 95 % flew
    levels = [1.0, 0.7, 0.5, 0.4]
    assert es.lowest_flown(levels, {1.0: _stats(0), 0.7: _stats(1), 0.5: _stats(20), 0.4: _stats(0)}, 95.0) == 0.7
    assert es.lowest_flown(levels, {1.0: _stats(5)}, 95.0) is None


def test_splits_name_the_scheme_that_flies_and_whether_the_margin_is_beyond_the_noise():
    levels = [1.0, 0.4, 0.3]
    nas = {1.0: _stats(0), 0.4: _stats(0), 0.3: _stats(1)}
    cas = {1.0: _stats(0), 0.4: _stats(20), 0.3: _stats(2)}
    sp = es.splits(levels, nas, cas, ("nas", "cas"), 95.0)
    assert [(s.level, s.flies, s.fails, s.significant) for s in sp] == [(0.4, "nas", "cas", True), (0.3, "nas", "cas", False)]
    assert sp[0].diff[0] == pytest.approx(100.0) and "beyond the noise" in es.fmt_split(sp[0])
    assert "within the noise" in es.fmt_split(sp[1])


def _manifest(tmp_path, extra=20):
    """The checked-in manifest's design with one scenario template for every family (files the
    test does not fly; only their paths are read)."""
    text = MANIFEST.read_text().replace('scenario = "{scheme}_fault10{files}.toml"', 'scenario = "{scheme}{files}.toml"')
    text = text.replace('scenario = "{scheme}_multifault{files}.toml"', 'scenario = "{scheme}{files}.toml"')
    text = text.replace("extra = 20", f"extra = {extra}")
    for name in ("nas", "cas", "nas_hold", "cas_hold"):
        (tmp_path / f"{name}.toml").write_text(f'name = "flight_{name}"\n')
    (tmp_path / "m.toml").write_text(text)
    return load_envelope_manifest(tmp_path / "m.toml")


def test_the_design_groups_option_sets_by_file_and_key_and_covers_every_cell(tmp_path):
    m = _manifest(tmp_path)
    assert [(g.name, g.axis) for g in groups(m)] == [("today_desat", "mixer.desaturation"), ("hold_project", "attitude.estimate_projection")]
    designs, plan = stage1(m)
    assert sorted(designs) == sorted(f"{f}_{g}" for f in ("levels", "rotor", "profile") for g in ("today_desat", "hold_project"))
    lv = designs["levels_today_desat"]
    assert lv.grid[LEVEL] == [1.0, 0.7, 0.5, 0.4, 0.3, 0.2, 0.1] and lv.grid["plant.k_r"] == [0.02, 0.005, 0.001]
    assert lv.link == {"faults.effectiveness_q.events[0].k": LEVEL, "faults.effectiveness_r.events[0].k": LEVEL}
    assert designs["rotor_hold_project"].fixed["mixer.rotor_fault_time"] == 2.0
    assert sum(d.size for d in designs.values()) == 2 * 4 * (7 + 2 + 1) * 3 * 20  # every cell, 20 seeds


def _campaign(m, plan, name, shares):
    """Rows of campaign ``name``: ``shares[(scheme, level, option value)]`` = crashed of 20 seeds."""
    f, g = plan[name]
    rows = []
    for (scheme, level, value), crashed in shares.items():
        for seed in range(1, 21):
            rows.append({"scenario": f"flight_{scheme}", LEVEL: level, g.axis: value, "plant.k_r": 0.02, "sensors.seed": seed,
                         "status": "terminated" if seed <= crashed else "complete",
                         "message": "crash flag 2 (position rate)" if seed <= crashed else ""})
    return CampaignRows(name, Path(f"{name}.toml"), rows, 1.0, {"flight_nas": ("nas", f.scenario), "flight_cas": ("cas", f.scenario)})


def test_the_second_stage_flies_the_next_seeds_only_where_the_crash_share_is_uncertain(tmp_path):
    m = _manifest(tmp_path)
    _, plan = stage1(m)
    c = _campaign(m, plan, "levels_today_desat", {("nas", 0.4, 0): 10, ("nas", 0.3, 0): 20, ("cas", 0.4, 0): 0, ("cas", 0.3, 1): 1})
    designs, more = stage2(m, {"levels_today_desat": c}, plan)
    d = designs["levels_today_desat_more"]
    assert [s for s, _, _ in d.scenarios] == ["nas"]  # 10/20 is uncertain; 20/20, 0/20 and 1/20 (5 %: at the bound) are not
    assert d.grid == {LEVEL: [0.4], "mixer.desaturation": [0], "plant.k_r": [0.02], "sensors.seed": list(range(21, 41))}
    assert more["levels_today_desat_more"] == plan["levels_today_desat"]
    assert stage2(_manifest(tmp_path, extra=0), {"levels_today_desat": c}, plan) == ({}, {})


def _data(m, plan, shares):
    c = _campaign(m, plan, "levels_today_desat", shares)
    return EnvelopeData({c.name: c}, plan, sort_cells(m, {c.name: c}, plan))


def test_the_verdict_follows_the_numbers_either_way(tmp_path):
    from uavcosim.paper.envelope_document import all_stats

    m = _manifest(tmp_path)
    m.drag = [0.02]
    _, plan = stage1(m)
    base = {(s, lv, v): 0 for s in ("nas", "cas") for lv in (1.0, 0.7, 0.5) for v in (0, 1)}
    nas_better = _data(m, plan, base | {("nas", 0.4, 1): 0, ("cas", 0.4, 1): 20, ("nas", 0.4, 0): 20, ("cas", 0.4, 0): 20})
    text = "\n".join(verdict(m, all_stats(m, nas_better)))
    assert "**Remark 5 holds in flight" in text and "NAS flies where CAS does not at 40 %" in text
    assert "The largest step down: desaturating mixer" in text
    assert "- NAS, plant.k_r = 0.02: today 50 %; + desaturating mixer lowers it (50 % -> 40 %)" in text  # the option that made it
    assert "+ hold while saturated raises it (40 % -> none)" in text and "the set that flies lowest: desat (40 %)" in text
    cas_better = _data(m, plan, base | {("nas", 0.4, 0): 20, ("cas", 0.4, 0): 0})
    text = "\n".join(verdict(m, all_stats(m, cas_better)))
    assert "**The opposite of Remark 5**: CAS flies where NAS does not" in text and "never the reverse" in text
    alike = _data(m, plan, base)
    assert "**Remark 5 is not borne out in flight**" in "\n".join(verdict(m, all_stats(m, alike)))
    cell = Cell("levels", 0.4, "desat", "cas", 0.02)
    assert all_stats(m, nas_better)[cell].crashed == 20


def test_the_replay_command_names_the_template_and_every_override_of_the_row(tmp_path):
    m = _manifest(tmp_path)
    _, plan = stage1(m)
    data = _data(m, plan, {("nas", 0.4, 1): 1})
    row = data.campaigns["levels_today_desat"].rows[0]
    cmd = replay_command(m, data, "levels_today_desat", row)
    assert cmd.startswith(f"uavcosim run {tmp_path / 'nas.toml'} ")
    for part in (f"--set {LEVEL}=0.4", "--set mixer.desaturation=1", "--set plant.k_r=0.02", "--set sensors.seed=1",
                 "--set faults.effectiveness_q.events[0].k=0.4", "--set faults.effectiveness_r.events[0].k=0.4"):
        assert part in cmd


def test_bad_manifest_names_file_and_key(tmp_path):
    m = _manifest(tmp_path)
    text = m.path.read_text().replace("values = [1.0, 0.7, 0.5, 0.4, 0.3, 0.2, 0.1]", "values = [0.1, 0.5]")
    text = text.replace("between = [5.0, 95.0]", "between = [95.0, 5.0]").replace('files = "_hold"', 'files = "_none"', 1)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        load_envelope_manifest(p)
    msg = str(e.value)
    assert f"{p}: levels.values: expected effectiveness shares in (0, 1], highest first, got [0.1, 0.5]" in msg
    assert f"{p}: adaptive.between: expected [lo, hi] in % with 0 <= lo < hi <= 100, got [95.0, 5.0]" in msg
    assert f"{p}: levels.scenario: scenario {tmp_path / 'nas_none.toml'} (scheme 'nas', option set 'hold') not found" in msg
    p.write_text('kind = "flight"\n')
    with pytest.raises(InputError, match=r'kind: expected "flight-faults"'):
        load_envelope_manifest(p)


def test_the_paper_manifest_names_the_fault_envelope_and_runs_it_only_on_request(capsys, monkeypatch):
    import tomllib

    from uavcosim.cli import main
    from uavcosim.cmd_report import _split_settings

    doc = tomllib.loads((ROOT / "scenarios" / "paper" / "report.toml").read_text())
    assert (ROOT / "scenarios" / "paper" / doc["settings"]["flight-faults"]["manifest"]).resolve() == MANIFEST
    paper, own = _split_settings(doc, MANIFEST, None)  # `uavcosim report` without --setting
    assert "flight-faults" not in paper + own and "flight" in own
    assert _split_settings(doc, MANIFEST, ["flight-faults"]) == ([], ["flight-faults"])
    monkeypatch.chdir(ROOT)
    assert main(["report", "--setting", "flight-faults", "--seeds", "0"]) == 2
    assert "--seeds: expected a whole number >= 1, got 0" in capsys.readouterr().err


def test_the_checked_in_manifest_designs_every_cell_of_issue_25():
    m = load_envelope_manifest(MANIFEST)
    designs, _ = stage1(m)
    assert [o.name for o in m.option_sets] == ["today", "desat", "hold", "project"] and m.schemes == ["nas", "cas"]
    assert sum(d.size for d in designs.values()) == 2 * 4 * (7 + 2 + 1) * 3 * 20
    assert (m.seed_count, m.extra_seeds, m.between, m.flies, m.confidence) == (20, 20, (5.0, 95.0), 95.0, 0.95)
    for d in designs.values():  # every scenario file exists (faults-physics's option files among them)
        assert all(p.is_file() for _, _, p in d.scenarios)
