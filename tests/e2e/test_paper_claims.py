"""The paper's qualitative claims that our 5 ms runs support, pinned.

Tolerances come from our runs (docs/report/report.md, the sampled setting), with margin, never
from the paper's tables. Claims our runs do not support are stated in docs/reproduction.md and
not asserted here.
"""
import json
import math
import re

import pytest

TRUE = {"I_R": 1.0209e-2, "k_r": 0.02, "delta": 0.2}


def metrics(report_dir, name):
    return json.loads((report_dir / "metrics" / f"{name}.json").read_text())


def rate_error(m):
    g = m["metrics"]["rate_error"]
    return math.sqrt(sum(g[a]["rms"] ** 2 for a in "pqr"))


def settled_max(m):
    g = m["metrics"]["position_settled"]
    return max(w["max"] for a in "xyz" for w in g[a]["windows"])


def final(m, var):
    return m["metrics"]["final"][f"attitude.{var}"]


@pytest.mark.parametrize("name", ["cas_nominal", "nas_nominal", "cas_fault10", "nas_fault10", "cas_multifault", "nas_multifault"])
def test_every_5ms_experiment_completes(sampled_report, name):
    assert metrics(sampled_report, name)["status"] == "complete"


@pytest.mark.parametrize("scheme", ["cas", "nas"])
def test_nominal_position_error_after_each_move_settles_is_below_5cm(sampled_report, scheme):
    # measured: 2.9 mm for both schemes
    assert settled_max(metrics(sampled_report, f"{scheme}_nominal")) < 0.05


def test_nas_tracks_rates_at_least_as_well_as_cas_nominally(sampled_report):
    # measured rms |nu2d - nu2| over 30 s: NAS 1.75e-3, CAS 2.87e-3 rad/s
    assert rate_error(metrics(sampled_report, "nas_nominal")) <= rate_error(metrics(sampled_report, "cas_nominal"))


def test_nas_effective_k_r_and_delta_converge_nominally(sampled_report):
    m = metrics(sampled_report, "nas_nominal")
    # measured: k_r_eff -2.0 %, delta_eff -0.3 %
    assert final(m, "k_r_eff") == pytest.approx(TRUE["k_r"], rel=0.05)
    assert final(m, "delta_eff") == pytest.approx(TRUE["delta"], rel=0.02)


@pytest.mark.parametrize("case", ["fault10", "multifault"])
def test_nas_stays_bounded_and_tracking_under_faults(sampled_report, case):
    nas, cas = metrics(sampled_report, f"nas_{case}"), metrics(sampled_report, f"cas_{case}")
    # measured: NAS settles within 3.0 mm; its rate error 1.83e-2 vs CAS 2.87e-2 rad/s
    assert settled_max(nas) < 0.01
    assert rate_error(nas) < rate_error(cas)
    assert max(abs(final(nas, v)) for v in ("I_R_hat", "k_r_hat", "delta_hat")) < 10.0


@pytest.mark.parametrize("case", ["fault10", "multifault"])
def test_nas_estimates_absorb_the_lost_effectiveness(sampled_report, case):
    """With torque effectiveness 0.1 the law can only match the plant with k_r/0.1, delta/0.1."""
    m = metrics(sampled_report, f"nas_{case}")
    # measured: k_r_eff -6.2 %, delta_eff -1.2 % from k_r/0.1, delta/0.1
    assert final(m, "k_r_eff") == pytest.approx(TRUE["k_r"] / 0.1, rel=0.10)
    assert final(m, "delta_eff") == pytest.approx(TRUE["delta"] / 0.1, rel=0.05)


def test_report_tables_are_the_metrics_files(sampled_report):
    """Every 'ours' number in Tables 3-5 of report.md is the metrics.json value, rounded."""
    text = (sampled_report / "report.md").read_text()
    tables = re.findall(r"### Table (\d): rate fitness \(%\), (.+?)\n\n(.+?)\n\n", text, re.S)
    assert len(tables) == 3
    cases = {"3": "nominal", "4": "fault10", "5": "multifault"}
    for number, _, body in tables:
        rows = [r.strip("|").split("|") for r in body.splitlines()[2:]]
        for row in rows:
            axis = row[0].strip()
            key = "mean" if axis == "average" else axis
            for scheme, col in (("cas", 1), ("nas", 4)):
                value = metrics(sampled_report, f"{scheme}_{cases[number]}")["metrics"]["rate_fitness"][key]
                assert row[col].strip() == f"{value:.2f}"


def test_report_has_every_figure(sampled_report):
    text = (sampled_report / "report.md").read_text()
    figures = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", text)
    assert len(figures) >= 10
    for f in figures:
        assert (sampled_report / f).stat().st_size > 10_000


# ---- with the yaw move (our extension: r moves inside the fitness window) -------------------
@pytest.mark.parametrize("scheme", ["cas", "nas"])
def test_with_yaw_excited_every_eq43_column_is_high_nominally(sampled_yaw_report, scheme):
    f = metrics(sampled_yaw_report, f"{scheme}_nominal_yaw")["metrics"]["rate_fitness"]
    # measured: NAS 97.93/97.39/99.67 %, CAS 97.33/98.09/99.65 % (p/q/r)
    assert min(f["p"], f["q"], f["r"]) > 95.0


@pytest.mark.parametrize("case", ["fault10", "multifault"])
def test_with_yaw_nas_stays_bounded_and_tracks_better_than_cas_under_faults(sampled_yaw_report, case):
    nas, cas = metrics(sampled_yaw_report, f"nas_{case}_yaw"), metrics(sampled_yaw_report, f"cas_{case}_yaw")
    assert nas["status"] == "complete"
    # measured: rms rate error NAS 1.83e-2 vs CAS 2.95e-2 rad/s; p fitness NAS 82.3 % vs CAS 60.6 %
    assert rate_error(nas) < rate_error(cas)
    assert nas["metrics"]["rate_fitness"]["p"] > cas["metrics"]["rate_fitness"]["p"]
