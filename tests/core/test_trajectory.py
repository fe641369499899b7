import pytest

from uavcosim_fmus.core.trajectory import Move, axis_reference, min_jerk

MOVE = Move(start=10.0, size=1.0, duration=4.0)


def test_endpoints_have_zero_rate_and_acceleration():
    assert min_jerk(10.0, MOVE) == (0.0, 0.0, 0.0)
    assert min_jerk(14.0, MOVE) == (1.0, 0.0, 0.0)
    assert min_jerk(99.0, MOVE) == (1.0, 0.0, 0.0)


def test_midpoint_values_of_the_quintic():
    p, v, a = min_jerk(12.0, MOVE)
    assert p == pytest.approx(0.5)
    assert v == pytest.approx(30 / 16 / 4)  # s'(1/2) = 30/16, / T
    assert a == pytest.approx(0.0, abs=1e-12)


def test_derivatives_are_consistent_with_finite_differences():
    eps = 1e-6
    for t in (10.3, 11.1, 12.7, 13.9):
        p1, v1, a1 = min_jerk(t - eps, MOVE)
        p2, v2, a2 = min_jerk(t + eps, MOVE)
        p, v, a = min_jerk(t, MOVE)
        assert v == pytest.approx((p2 - p1) / (2 * eps), rel=1e-6)
        assert a == pytest.approx((v2 - v1) / (2 * eps), rel=1e-5, abs=1e-8)


def test_moves_add_up_on_an_axis():
    moves = (Move(start=0.0, size=1.0, duration=4.0), Move(start=10.0, size=-0.5, duration=2.0))
    assert axis_reference(5.0, 2.0, moves) == (3.0, 0.0, 0.0)
    assert axis_reference(20.0, 2.0, moves) == (2.5, 0.0, 0.0)


def test_zero_duration_is_a_step():
    assert min_jerk(1.0, Move(start=1.0, size=2.0, duration=0.0)) == (0.0, 0.0, 0.0)
    assert min_jerk(1.0 + 1e-9, Move(start=1.0, size=2.0, duration=0.0)) == (2.0, 0.0, 0.0)
