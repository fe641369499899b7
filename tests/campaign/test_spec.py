"""The campaign file: expansion into points (grid x samples, links) and its own validation."""
from __future__ import annotations

import pytest
from campaign_helpers import REPO

from uavcosim.campaign.spec import load_campaign
from uavcosim.errors import InputError

CAS = REPO / "scenarios" / "paper" / "cas_fault10.toml"
NAS = REPO / "scenarios" / "paper" / "nas_fault10.toml"


def test_points_are_scenarios_x_grid_x_samples_with_links_and_fixed_values(write_campaign):
    camp = load_campaign(write_campaign(f"""
        scenarios = ["{CAS}", "{NAS}"]
        stop_time = 10.0
        [set]
        "attitude.gamma1" = 0.0
        [grid]
        "faults.effectiveness_p.events[0].k" = [0.1, 0.5]
        "attitude.alpha" = [200.0, 300.0, 400.0]
        [random]
        samples = 2
        seed = 7
        "plant.m" = {{ uniform = [0.055, 0.07] }}
        [link]
        "faults.effectiveness_q.events[0].k" = "faults.effectiveness_p.events[0].k"
        """))
    pts = camp.points()
    assert len(pts) == 2 * 2 * 3 * 2
    assert [p.run_id for p in pts[:3]] == ["00000", "00001", "00002"]
    assert camp.swept == ["faults.effectiveness_p.events[0].k", "attitude.alpha", "plant.m"]
    p = pts[5]
    assert p.scenario == 0 and p.values["faults.effectiveness_p.events[0].k"] == 0.1 and p.values["attitude.alpha"] == 400.0
    assert p.overrides["faults.effectiveness_q.events[0].k"] == 0.1  # linked
    assert p.overrides["simulation.stop_time"] == 10.0 and p.overrides["attitude.gamma1"] == 0.0
    masses = [q.values["plant.m"] for q in pts[:2]]
    assert masses[0] != masses[1] and all(0.055 <= m <= 0.07 for m in masses)
    assert [q.values["plant.m"] for q in pts[12:14]] == masses  # the same samples for every scenario: paired
    assert load_campaign(camp.path).points() == pts  # deterministic: run ids survive a resume


def test_every_problem_of_a_campaign_file_is_named(write_campaign):
    path = write_campaign(f"""
        scenarios = ["{CAS}", "missing.toml"]
        keep = "cvs"
        [grid]
        "attitude.alpha" = []
        [random]
        "plant.m" = {{ unifrom = [1, 2] }}
        [link]
        "plant.k_f" = "plant.mass"
        [[plots]]
        metric = "rate_fitness.p"
        x = "attitude.alpah"
        """)
    with pytest.raises(InputError) as err:
        load_campaign(path)
    msg = str(err.value)
    for part in ("missing.toml", "did you mean 'csv'", "grid.\"attitude.alpha\"", "did you mean 'uniform'",
                 "random.samples", "link.\"plant.k_f\"", "plots[0].x"):
        assert part in msg, part
