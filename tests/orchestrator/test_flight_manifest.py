"""The flight report's manifest (orchestrator/paper/flight_manifest.py): the checked-in one, and
errors that name the file and key."""
from pathlib import Path

import pytest

from uavcosim.errors import InputError
from uavcosim.paper.flight_data import campaign_designs
from uavcosim.paper.flight_manifest import load_flight_manifest

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = ROOT / "scenarios" / "flight" / "report.toml"


def test_the_checked_in_manifest_loads_and_designs_at_least_200_seeds_per_scheme():
    m = load_flight_manifest(MANIFEST)
    assert m.schemes == ["nas", "cas"] and m.seed_count >= 200 and m.seed_key == "sensors.seed"
    assert m.noise == [0.0, 0.5, 1.0, 2.0, 3.0, 4.0] and max(m.lag) >= 0.04
    designs = campaign_designs(m)
    assert designs["seeds"] == (["{scheme}_nominal.toml"], {"sensors.seed": list(range(1, m.seed_count + 1))})
    # the baselines (noise 1, lag 0) are what the [seeds] flights fly: not run again
    assert m.noise_baseline == 1.0 and m.lag_baseline == 0.0
    assert designs["noise"][1]["sensors.noise_scale"] == [0.0, 0.5, 2.0, 3.0, 4.0] and 0.0 not in designs["lag"][1]["mixer.motor_tau"]
    assert len(designs["lag"][1]["sensors.seed"]) == m.sens_seeds
    # the plant's rotational drag (issue 25): Table 1's 0.02 is the baseline, 0.005 and 0.001 are flown
    assert (m.drag_key, m.drag, m.drag_baseline) == ("plant.k_r", [0.02, 0.005, 0.001], 0.02)
    assert designs["drag"][1]["plant.k_r"] == [0.005, 0.001]
    assert {u.key: u.swept for u in m.uncertain if u.key.startswith("plant.")} == {"plant.k_r": "drag", "plant.delta": None}
    assert m.scenario(m.seed_scenario, "cas") == ROOT / "scenarios" / "flight" / "cas_nominal.toml"
    assert m.paper["table6"]["nas"]["mean"] == 91.6827 and m.paper["table7"]["nas"]["y"]["peak_time"] == "none"
    small = load_flight_manifest(MANIFEST, seeds=3)  # --seeds caps every count
    assert (small.seed_count, small.sens_seeds, small.case_seeds) == (3, 3, 3)


def test_the_paper_manifest_names_the_flight_setting():
    import tomllib

    doc = tomllib.loads((ROOT / "scenarios" / "paper" / "report.toml").read_text())
    assert (ROOT / "scenarios" / "paper" / doc["settings"]["flight"]["manifest"]).resolve() == MANIFEST


def test_bad_manifest_names_file_and_key(tmp_path):
    p = tmp_path / "report.toml"
    p.write_text(MANIFEST.read_text().replace("count = 200", "count = 0").replace('scenario = "{scheme}_nominal.toml"\nfirst',
                 'scenario = "nominal.toml"\nfirst').replace("lag = [0.0, 0.01, 0.02, 0.04]", "lag = [0.0, -0.01]")
                 .replace("noise_baseline = 1.0", "noise_baseline = 1.5"))
    with pytest.raises(InputError) as e:
        load_flight_manifest(p)
    text = str(e.value)
    assert f"{p}: seeds.count: expected a whole number >= 1, got 0" in text
    assert f"{p}: seeds.scenario: expected a file name with {{scheme}}" in text
    assert f"{p}: sensitivity.lag: expected a non-empty list of distinct numbers >= 0, got [0.0, -0.01]" in text
    assert f"{p}: sensitivity.noise_baseline: expected one of sensitivity.noise's levels" in text
    # the scenarios are relative to the manifest: here they do not exist
    assert f"{p}: sensitivity.scenario: scenario {tmp_path / 'nas_nominal.toml'} (scheme 'nas') not found" in text
    p.write_text('title = "x"\n')
    with pytest.raises(InputError, match=r"kind: expected \"flight\""):
        load_flight_manifest(p)


def test_report_names_an_unknown_setting_and_a_bad_seed_count(capsys, monkeypatch):
    from uavcosim.cli import main

    monkeypatch.chdir(ROOT)
    assert main(["report", "--setting", "flihgt"]) == 2
    err = capsys.readouterr().err
    assert "scenarios/paper/report.toml: --setting flihgt: no such setting; settings: sampled, continuous" in err and "flight" in err
    assert main(["report", "--setting", "flight", "--seeds", "0"]) == 2
    assert "--seeds: expected a whole number >= 1, got 0" in capsys.readouterr().err
