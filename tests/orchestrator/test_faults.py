"""Fault blocks as pure transforms (no FMI)."""

import pytest

from uavcosim import faults as F


def run(fault, us, h=0.01, t0=0.0):
    return [fault.apply(k, t0 + k * h, u) for k, u in enumerate(us)]


def test_gain_scales_exactly():
    f = F.make_fault("gain", "g", "p.u", {"k": 0.1})
    assert run(f, [1.0, 2.0, -3.0]) == [0.1 * 1.0, 0.1 * 2.0, 0.1 * -3.0]


def test_bias_and_window():
    sched = F.build_schedule(0.02, 0.04, None, 0.0, 0.01)
    f = F.make_fault("bias", "b", "p.u", {"b": 5.0}, sched)
    assert run(f, [1.0] * 6) == [1.0, 1.0, 6.0, 6.0, 1.0, 1.0]
    assert [(e["time"], e["active"]) for e in f.log] == [(0.02, True), (0.04, False)]


def test_stuck_holds_value_at_onset():
    sched = F.build_schedule(0.02, None, None, 0.0, 0.01)
    f = F.make_fault("stuck", "s", "p.u", {}, sched)
    assert run(f, [0.0, 1.0, 2.0, 3.0, 4.0]) == [0.0, 1.0, 2.0, 2.0, 2.0]
    f2 = F.make_fault("stuck", "s", "p.u", {"value": -7.0})
    assert run(f2, [1.0, 2.0]) == [-7.0, -7.0]


def test_drift_from_onset():
    sched = F.build_schedule(0.01, None, None, 0.0, 0.01)
    f = F.make_fault("drift", "d", "p.u", {"rate": 2.0}, sched)
    out = run(f, [1.0] * 4)
    assert out[0] == 1.0
    assert out[1:] == pytest.approx([1.0, 1.02, 1.04])


def test_noise_is_seeded_and_reproducible():
    a = run(F.make_fault("noise", "n", "p.u", {"sigma": 0.5}, seed=42), [0.0] * 50)
    b = run(F.make_fault("noise", "n", "p.u", {"sigma": 0.5}, seed=42), [0.0] * 50)
    c = run(F.make_fault("noise", "n", "p.u", {"sigma": 0.5}, seed=43), [0.0] * 50)
    assert a == b and a != c
    assert 0.2 < (sum(x * x for x in a) / len(a)) ** 0.5 < 0.9


def test_delay_shifts_by_exact_steps():
    f = F.make_fault("delay", "d", "p.u", {"steps": 3})
    us = [float(i) for i in range(10)]
    out = run(f, us)
    assert out[3:] == us[:-3]
    assert out[:3] == [0.0, 0.0, 0.0]  # oldest value until history is full


def test_delay_in_seconds_and_late_onset_uses_history():
    sched = F.build_schedule(0.05, None, None, 0.0, 0.01)
    f = F.make_fault("delay", "d", "p.u", {"delay": 0.02}, sched, sample_dt=0.01)
    us = [float(i) for i in range(8)]
    assert run(f, us) == [0.0, 1.0, 2.0, 3.0, 4.0, 3.0, 4.0, 5.0]


def test_dropout_holds_last_delivered():
    sched = F.build_schedule(0.02, 0.04, None, 0.0, 0.01)
    f = F.make_fault("dropout", "d", "p.u", {}, sched)
    assert run(f, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]) == [0.0, 1.0, 1.0, 1.0, 4.0, 5.0]
    g1 = run(F.make_fault("dropout", "d", "p.u", {"probability": 0.5}, seed=3), [float(i) for i in range(40)])
    g2 = run(F.make_fault("dropout", "d", "p.u", {"probability": 0.5}, seed=3), [float(i) for i in range(40)])
    assert g1 == g2
    held = sum(1 for i, y in enumerate(g1) if y != i)
    assert 5 < held < 35


def test_schedule_of_several_events():
    class Ev:
        def __init__(self, time, active=True, **params):
            self.time, self.active, self.params = time, active, params

    sched = F.build_schedule(None, None, [Ev(0.01, k=0.5), Ev(0.03, k=0.2), Ev(0.05, active=False)], 0.0, 0.01)
    f = F.make_fault("gain", "g", "p.u", {"k": 1.0}, sched)
    assert run(f, [10.0] * 7) == [10.0, 5.0, 5.0, 2.0, 2.0, 10.0, 10.0]
    assert [(e["time"], e["active"], e["params"]["k"]) for e in f.log] == [(0.01, True, 0.5), (0.03, True, 0.2), (0.05, False, 0.2)]


def test_step_index_is_tolerant_to_float_noise():
    assert F.step_index(0.3, 0.0, 0.1) == 3  # 0.3/0.1 = 2.9999999999999996
    assert F.step_index(0.30001, 0.0, 0.1) == 4
    assert F.step_index(-1.0, 0.0, 0.1) == 0


def test_chain_applies_in_order():
    chain = F.FaultChain([F.make_fault("gain", "g", "x", {"k": 2.0}), F.make_fault("bias", "b", "x", {"b": 1.0})])
    assert chain.apply(0, 0.0, 3.0) == 7.0


def test_unknown_type():
    with pytest.raises(ValueError, match="unknown fault type"):
        F.make_fault("gian", "g", "x")
