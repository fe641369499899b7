"""Motors behind the mixer: thrust and torques -> four motor commands -> what the rotors deliver.

One sample (macro step h, inputs held over it):

1. Mix: the rotor forces that produce the requested (u, tau_p, tau_q, tau_r), through the project's
   X mixer (:func:`uavcosim_fmus.core.mixer.forces_from_commands`, the paper's Eq 6 inverted).
2. Command map (MathWorks' Parrot minidrone model): cmd_i = cmd_per_newton * f_i, a
   dimensionless motor command (1530.7 per N: 10 ... 500 is 0.0065 ... 0.327 N per rotor).
3. Saturation to [cmd_min, cmd_max]. Default: plain per-motor clipping, as the support package
   does it: each rotor is clipped on its own, so a clipped rotor changes the thrust *and* all
   three torques (no axis is given priority; docs/flight-test.md says what that means in flight).
   Option ``thrust_priority``: when a command is out of range, keep the collective thrust (itself
   clipped to what four motors can give) and scale the three torques by one common factor, the
   largest that fits every motor in range (the torque direction is kept, its size given up).
4. The commanded rotor thrust f_cmd_i = cmd_i / cmd_per_newton goes through an optional first-order
   motor lag tau f' = f_cmd - f (``motor_tau``; 0 = no lag, the MathWorks model's static map). The
   lag is solved exactly over the step with f_cmd held: with a = exp(-h/tau),
       f(t + h) = a f(t) + (1 - a) f_cmd
   and the force the plant receives for the step is the mean of f over [t, t + h]:
       f_mean = f_cmd + (f(t) - f_cmd) (1 - a) tau / h,
   so the impulse handed to the plant equals the continuous lag's exactly.
5. Back through the mixer (:func:`commands_from_forces`): the delivered thrust and torques, and the
   relative rotor speed Omega as the plant computes it (:func:`relative_rotor_speed`).

Motors cut (``enable`` False): commands 0, forces 0, the lag state reset to 0 (a cut motor is not
spun down through the lag: the cut is the safety monitor's, and it wants no thrust at once).

Units: forces in N, torques in N.m, commands dimensionless, cmd_per_newton in 1/N, times in s,
l and d in m, k_f in N.s2 (N per (rad/s)^2), Omega in rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import exp
from typing import NamedTuple

from .mixer import commands_from_forces, forces_from_commands, relative_rotor_speed

CMD_PER_NEWTON = 1530.7  # MathWorks' minidrone model: motor command per newton of rotor thrust
CMD_MIN = 10.0           # its command limits (saturated in its controller and in its plant)
CMD_MAX = 500.0


@dataclass(frozen=True, kw_only=True)
class MotorParams:
    """l [m] arm length, d [m] yaw torque per unit rotor force, k_f [N.s2] rotor thrust
    coefficient, cmd_per_newton [1/N], cmd_min/cmd_max [1] command limits, motor_tau [s] lag, thrust_priority: the saturation rule
    (False: plain per-motor clip)."""

    l: float
    d: float
    k_f: float
    cmd_per_newton: float = CMD_PER_NEWTON
    cmd_min: float = CMD_MIN
    cmd_max: float = CMD_MAX
    motor_tau: float = 0.0
    thrust_priority: bool = False


class MotorOutput(NamedTuple):  # a NamedTuple: built once per step, cheaper than a frozen dataclass
    """One sample: commands [1], delivered (step-mean) rotor forces f [N], delivered thrust [N] and
    torques (tau_p, tau_q, tau_r) [N.m], Omega [rad/s], saturated (any command clipped), and
    state: the rotor forces at the end of the step (the lag's state) [N]."""

    commands: tuple
    forces: tuple
    thrust: float
    torques: tuple
    Omega: float
    saturated: bool
    state: tuple


OFF = (0.0, 0.0, 0.0, 0.0)


def saturate(cmd: float, cmd_min: float, cmd_max: float) -> float:
    """cmd clipped to [cmd_min, cmd_max] (a value at a limit is returned unchanged)."""
    return cmd_min if cmd < cmd_min else cmd_max if cmd > cmd_max else cmd


def commands(thrust: float, tau_p: float, tau_q: float, tau_r: float, P: MotorParams) -> tuple:
    """Unsaturated motor commands [1] of the requested thrust [N] and torques [N.m]."""
    k = P.cmd_per_newton
    return tuple(k * f for f in forces_from_commands(thrust, tau_p, tau_q, tau_r, l=P.l, d=P.d))


def thrust_priority_commands(thrust: float, tau_p: float, tau_q: float, tau_r: float, P: MotorParams) -> tuple:
    """Commands [1] in range that keep the collective thrust [N] (clipped to 4 cmd_min .. 4 cmd_max
    in command terms) and the torques' direction, scaled by the largest common factor in [0, 1]
    that fits every motor. The motor that limits the factor is set to its limit exactly."""
    k, lo, hi = P.cmd_per_newton, P.cmd_min, P.cmd_max
    base = saturate(k * thrust / 4.0, lo, hi)
    spread = tuple(k * f for f in forces_from_commands(0.0, tau_p, tau_q, tau_r, l=P.l, d=P.d))
    scale, binding = 1.0, None
    for i, dc in enumerate(spread):
        room = hi - base if dc > 0.0 else lo - base if dc < 0.0 else None
        if room is not None and room / dc < scale:
            scale, binding = room / dc, i
    cmds = [saturate(base + scale * dc, lo, hi) for dc in spread]  # the clip only absorbs rounding
    if binding is not None:
        cmds[binding] = hi if spread[binding] > 0.0 else lo
    return tuple(cmds)


def lag_factor(h: float, motor_tau: float) -> float:
    """a = exp(-h / motor_tau) (0 for no lag, motor_tau = 0): the share of f(t) left after h [s]."""
    return exp(-h / motor_tau) if motor_tau > 0.0 else 0.0


def lag_step(f0: float, f_cmd: float, h: float, motor_tau: float) -> tuple:
    """(mean over the step, value at its end) of the first-order lag from f0 towards f_cmd [N]
    held for h [s]; with motor_tau = 0 both are f_cmd."""
    if not motor_tau > 0.0:
        return f_cmd, f_cmd
    a = exp(-h / motor_tau)
    rest = f0 - f_cmd
    return f_cmd + rest * (1.0 - a) * motor_tau / h, f_cmd + rest * a


def motor_sample(thrust: float, tau_p: float, tau_q: float, tau_r: float, *, enable: bool,
                 state: tuple, h: float, P: MotorParams) -> MotorOutput:
    """One macro step of length h [s] from the lag state ``state`` (rotor forces at t [N]).

    h = 0 (initialisation) or motor_tau = 0: the rotors deliver the commanded forces at once.
    """
    if not enable:
        return MotorOutput(OFF, OFF, 0.0, (0.0, 0.0, 0.0), 0.0, False, OFF)
    # List comprehensions, not tuple(generator): this runs once per macro step.
    k, lo, hi = P.cmd_per_newton, P.cmd_min, P.cmd_max
    raw = tuple([k * f for f in forces_from_commands(thrust, tau_p, tau_q, tau_r, l=P.l, d=P.d)])
    cmds = tuple([lo if c < lo else hi if c > hi else c for c in raw])  # saturate(), inlined
    saturated = cmds != raw
    if saturated and P.thrust_priority:
        cmds = thrust_priority_commands(thrust, tau_p, tau_q, tau_r, P)
    targets = tuple([c / k for c in cmds])
    if h > 0.0 and P.motor_tau > 0.0:
        lagged = [lag_step(f0, fc, h, P.motor_tau) for f0, fc in zip(state, targets)]
        forces = tuple([m for m, _ in lagged])
        end = tuple([e for _, e in lagged])
    else:
        forces = end = targets
    u, tp, tq, tr = commands_from_forces(forces, l=P.l, d=P.d)
    return MotorOutput(cmds, forces, u, (tp, tq, tr), relative_rotor_speed(forces, k_f=P.k_f), saturated, end)
