"""Reference trajectory: sums of minimum-jerk (quintic) moves, so eta1d' and eta1d'' exist.

The paper steps x, y, z by 1 m (z from 0 s, x from 10 s, y from 20 s) but its outer loop needs the
first two derivatives of the reference; raw steps make NAS diverge at the x step (docs/model.md).
Each move here is a 4 s quintic with zero velocity and acceleration at both ends.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class Move:
    """A minimum-jerk move of `size` (m, or rad for yaw) starting at `start` (s), lasting `duration` (s)."""

    start: float
    size: float
    duration: float


def min_jerk(t: float, move: Move) -> tuple:
    """(position, velocity, acceleration) offsets of one move at time t (s).

    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - start)/duration clipped to [0, 1].
    """
    if t <= move.start or move.size == 0.0:
        return (0.0, 0.0, 0.0)
    T = move.duration
    if T <= 0.0 or t >= move.start + T:
        return (move.size, 0.0, 0.0)
    tau = (t - move.start) / T
    t2 = tau * tau
    t3 = t2 * tau
    pos = t3 * (10.0 - 15.0 * tau + 6.0 * t2)
    vel = t2 * (30.0 - 60.0 * tau + 30.0 * t2) / T
    acc = tau * (60.0 - 180.0 * tau + 120.0 * t2) / (T * T)
    return (move.size * pos, move.size * vel, move.size * acc)


def axis_reference(t: float, initial: float, moves: tuple) -> tuple:
    """(value, rate, acceleration) of one axis: initial value plus every move's offset at t (s)."""
    p, v, a = initial, 0.0, 0.0
    for move in moves:
        dp, dv, da = min_jerk(t, move)
        p += dp
        v += dv
        a += da
    return (p, v, a)
