"""Closed-loop facts of the core alone (no FMI): the discretisation choice and integrator accuracy."""

import pytest

from uavcosim_fmus.core import params
from uavcosim_fmus.core.reference_loop import LoopConfig, effectiveness_at, run

VEH = params.vehicle("paper")


def gains(name, **over):
    g = params.gains(name)
    g.update(over)
    return g


@pytest.mark.parametrize("scheme", ["cas", "nas"])
def test_paper_alpha_diverges_at_5ms_but_its_continuous_reading_does_not(scheme):
    # alpha = 1000 used directly under a 5 ms hold: per-step error multiplier ~ -4: diverges fast
    as_given = run(LoopConfig(vehicle=VEH, gains=gains("jacobi_5ms", alpha_discretisation=0), scheme=scheme, stop_time=2.0))
    assert "diverged_at" in as_given and as_given["diverged_at"][0] < 0.5
    # the same alpha read as a continuous rate (alpha_d = 198.7): stable, and the hover climb tracks
    zoh = run(LoopConfig(vehicle=VEH, gains=gains("jacobi_5ms", alpha_discretisation=1), scheme=scheme, stop_time=6.0))
    assert "diverged_at" not in zoh
    assert zoh["z"][-1] == pytest.approx(1.0, abs=0.02)


def test_paper_gains_work_at_a_fine_step():
    out = run(LoopConfig(vehicle=VEH, gains=gains("paper"), scheme="nas", step=1e-4, stop_time=3.0, plant_substep=1e-4), record_every=100)
    assert "diverged_at" not in out
    assert max(abs(p - pr) for p, pr in zip(out["p"], out["p_ref"])) < 0.05


def test_plant_substep_error_is_far_below_the_tracking_error():
    """The default 2.5 ms RK4 sub-step (2 per 5 ms step) against a 0.1 ms reference."""
    cfg = dict(vehicle=VEH, gains=gains("gs_5ms"), scheme="nas", stop_time=30.0)
    ref = run(LoopConfig(plant_substep=1e-4, **cfg))
    default = run(LoopConfig(**cfg))
    integration_error = max(abs(a - b) for a, b in zip(default["p"], ref["p"]))
    tracking_error = max(abs(a - b) for a, b in zip(ref["p"], ref["p_ref"]))
    assert integration_error < tracking_error / 100


def test_effectiveness_schedule():
    sched = ((2.0, 0.7), (5.0, 0.4), (8.0, 0.1))
    assert [effectiveness_at(t, sched) for t in (0.0, 1.999, 2.0, 4.9, 5.0, 9.0)] == [1.0, 1.0, 0.7, 0.7, 0.4, 0.1]
