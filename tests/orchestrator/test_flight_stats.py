"""The flight report's statistics (orchestrator/paper/flight_stats.py) on hand-made rows, exact answers."""
import math

import pytest

from uavcosim.paper import flight_stats as st

FLAGS = {1: "geofence", 3: "floor contact"}


def test_summarize_mean_sd_and_percentiles():
    s = st.summarize([1.0, 2.0, 3.0, 4.0, 5.0, None, float("nan")])  # None and NaN are no value
    assert s.n == 5 and s.mean == 3.0
    assert s.sd == pytest.approx(math.sqrt(2.5), abs=1e-15)  # ddof 1: sum of squares 10 / 4
    assert s.p5 == pytest.approx(1.2, abs=1e-12) and s.p95 == pytest.approx(4.8, abs=1e-12)  # linear: 1 + 0.05 * 4
    one = st.summarize([7.0])
    assert one.n == 1 and one.sd is None and one.p5 == one.p95 == 7.0
    assert st.summarize([]).n == 0 and st.fmt_summary(st.summarize([])) == "—"
    assert st.fmt_summary(s) == "3.00 ± 1.58 [1.20, 4.80]"


def test_outcome_reads_the_flag_from_the_message_else_the_final_value():
    col = "final.safety.crash_flag"
    assert st.outcome({"status": "complete"}, col, FLAGS).kind == "flew"
    o = st.outcome({"status": "terminated", "message": "safety: crash flag 3 (floor contact): z = -0.01 m at t = 4.2 s"}, col, FLAGS)
    assert (o.kind, o.flag, o.why) == ("crashed", 3, "floor contact")
    o = st.outcome({"status": "terminated", "message": "ended", col: 1.0}, col, FLAGS)
    assert (o.kind, o.flag, o.why) == ("crashed", 1, "geofence")
    assert st.outcome({"status": "terminated", "message": "", col: 7.0}, col, FLAGS).why == "flag 7"
    # ended by a component that names no flag (the flag's own step is never recorded): a crash all the same
    assert st.outcome({"status": "terminated", "message": "safety ended", col: 0.0}, col, FLAGS) == \
        st.Outcome("crashed", None, st.FLAG_NOT_NAMED)
    assert st.outcome({"status": "diverged", "message": "x = 1e7"}, col, FLAGS) == st.Outcome("lost", None, "diverged")


def test_outcomes_count_by_flag_and_status():
    col = "f"
    rows = [{"status": "complete"}] * 5 + [{"status": "terminated", "message": "crash flag 1 (geofence)"}] * 3 \
        + [{"status": "diverged"}, {"status": "timeout"}]
    oc = st.outcomes(rows, col, FLAGS)
    assert (oc.n, oc.flew, oc.crashed, oc.lost) == (10, 5, 3, 2)
    assert oc.by_flag == {"geofence": 3} and oc.by_status == {"diverged": 1, "timeout": 1}
    assert oc.crash_share == 30.0 and oc.not_flown_share == 50.0
    assert st.outcomes([], col, FLAGS).crash_share is None


def test_verdicts_against_the_paper():
    ours = st.summarize([90.0, 91.0, 92.0, 93.0, 94.0])  # 5-95 %: [90.2, 93.8]
    assert st.reproduced(91.0, ours) is True and st.reproduced(95.0, ours) is False
    assert st.verdict_number(91.0, ours, "%").startswith("reproduced: the paper's 91 % is inside our 5-95 % range [90.2, 93.8] %")
    text = st.verdict_number(89.0, ours, "%")
    assert text.startswith("not reproduced: the paper's 89 % is below") and "our mean 92 %, 3 % away" in text
    assert st.verdict_number(1.0, st.summarize([])) == "no flight to compare" and st.reproduced(1.0, st.summarize([])) is None
    assert st.overshoot_share([0.5, 3.0, None, 2.0, 10.0], 2.0) == (2, 4)  # beyond the band only; None is no value
    assert st.no_overshoot_reproduced(1, 20) is True and st.no_overshoot_reproduced(2, 20) is False
    assert st.verdict_no_overshoot(2, 20, 2.0).startswith("not reproduced: 2 of 20 flights (10 %) overshoot by more than 2 %")


def test_compare_two_schemes_by_standard_error():
    a = st.summarize([10.0, 11.0, 12.0, 13.0])  # mean 11.5, sd sqrt(5/3)
    b = st.summarize([1.0, 2.0, 3.0, 4.0])  # mean 2.5
    se = math.sqrt(2 * (5 / 3) / 4)
    assert st.compare(a, b, "NAS", "CAS") == f"NAS better (NAS - CAS = +9, {9 / se:.0f} standard errors)"
    assert st.compare(a, b, "NAS", "CAS", higher_is_better=False).startswith("CAS better")
    assert st.compare(a, st.summarize([11.0, 12.0]), "NAS", "CAS").startswith("NAS and CAS alike")
    assert st.compare(a, st.summarize([]), "NAS", "CAS").startswith("not comparable")


def test_representative_is_the_flight_nearest_the_median():
    rows = [{"status": "complete", "m": v, "seed": i} for i, v in enumerate([5.0, 1.0, 9.0, 4.0, 6.0])]
    rows.append({"status": "terminated", "m": 5.0, "seed": 99})  # did not fly: never representative
    assert st.representative(rows, "m")["seed"] == 0  # median 5.0
    assert st.representative([{"status": "diverged", "m": 1.0}], "m") is None


def test_longest_flight_when_none_flew():
    rows = [{"status": "terminated", "simulated_time_s": t, "seed": i} for i, t in enumerate([3.8, 13.9, 13.9, 5.0])]
    assert st.longest(rows)["seed"] == 1 and st.longest([]) is None


def test_end_time_of_a_flight_that_stopped():
    assert st.end_time({"simulated_time_s": 3.84, "message": "at t = 9 s"}) == 3.84
    assert st.end_time({"message": "component 'safety' ended the simulation at t = 13.86 s (fmi2DoStep: ...)"}) == 13.86
    assert st.end_time({"message": "no time"}) is None
