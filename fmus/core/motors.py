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
   Option ``desaturation`` (yaw last): keep the thrust (clipped likewise), then roll and pitch
   (scaled by one common factor, the largest that fits), and give yaw the largest share of its
   request that still fits. Whatever the rule, ``unmet`` says per axis (thrust, roll, pitch, yaw)
   whether the command set delivers less or other than was asked.
4. The commanded rotor thrust f_cmd_i = cmd_i / cmd_per_newton goes through an optional first-order
   motor lag tau f' = f_cmd - f (``motor_tau``; 0 = no lag, the MathWorks model's static map). The
   lag is solved exactly over the step with f_cmd held: with a = exp(-h/tau),
       f(t + h) = a f(t) + (1 - a) f_cmd
   and the force the plant receives for the step is the mean of f over [t, t + h]:
       f_mean = f_cmd + (f(t) - f_cmd) (1 - a) tau / h,
   so the impulse handed to the plant equals the continuous lag's exactly.
5. Rotor effectiveness (optional, a rotor fault): rotor i delivers ``effectiveness[i]`` times the
   force its command asks for (a damaged or worn propeller: the flight code does not know it, so
   it acts behind the commands and the lag, on the delivered force and with it on the rotor's
   drag torque, which the X mixer takes as d times the force).
6. Back through the mixer (:func:`commands_from_forces`): the delivered thrust and torques, and the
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

from .mixer import arm_moment, commands_from_forces, forces_from_commands, relative_rotor_speed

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
    desaturation: bool = False

    def __post_init__(self):
        if self.thrust_priority and self.desaturation:
            raise ValueError("thrust_priority and desaturation are two saturation rules; choose one")


class MotorOutput(NamedTuple):  # a NamedTuple: built once per step, cheaper than a frozen dataclass
    """One sample: commands [1], delivered (step-mean) rotor forces f [N], delivered thrust [N] and
    torques (tau_p, tau_q, tau_r) [N.m], Omega [rad/s], saturated (the unsaturated commands were
    out of range), state: the rotor forces at the end of the step (the lag's state) [N], and unmet:
    per axis (thrust, roll, pitch, yaw) whether the saturated commands deliver other than asked."""

    commands: tuple
    forces: tuple
    thrust: float
    torques: tuple
    Omega: float
    saturated: bool
    state: tuple
    unmet: tuple = (False, False, False, False)


OFF = (0.0, 0.0, 0.0, 0.0)
ALL_MET = (False, False, False, False)
# What counts as "delivered as asked" in :func:`unmet_axes`: a difference below this share of the
# axis's full range (4 cmd_max of command, times the axis's row of the mixer) is rounding.
UNMET_TOLERANCE = 1e-9


def saturate(cmd: float, cmd_min: float, cmd_max: float) -> float:
    """cmd clipped to [cmd_min, cmd_max] (a value at a limit is returned unchanged)."""
    return cmd_min if cmd < cmd_min else cmd_max if cmd > cmd_max else cmd


def commands(thrust: float, tau_p: float, tau_q: float, tau_r: float, P: MotorParams) -> tuple:
    """Unsaturated motor commands [1] of the requested thrust [N] and torques [N.m]."""
    k = P.cmd_per_newton
    return tuple(k * f for f in forces_from_commands(thrust, tau_p, tau_q, tau_r, l=P.l, d=P.d))


def fit_scale(start: tuple, spread: tuple, lo: float, hi: float) -> tuple:
    """(s, i): the largest s in [0, 1] with lo <= start_j + s spread_j <= hi for every motor j
    (start in range), and the motor i that limits it (None when s = 1 fits). Commands [1]."""
    scale, binding = 1.0, None
    for i, (c0, dc) in enumerate(zip(start, spread)):
        room = hi - c0 if dc > 0.0 else lo - c0 if dc < 0.0 else None
        if room is not None and room / dc < scale:
            scale, binding = room / dc, i
    return scale, binding


def _add_scaled(start: tuple, spread: tuple, scale: float, binding, lo: float, hi: float) -> tuple:
    """start + scale spread, in range; the limiting motor set to its limit exactly (the clip only
    absorbs rounding)."""
    cmds = [saturate(c0 + scale * dc, lo, hi) for c0, dc in zip(start, spread)]
    if binding is not None:
        cmds[binding] = hi if spread[binding] > 0.0 else lo
    return tuple(cmds)


def thrust_priority_commands(thrust: float, tau_p: float, tau_q: float, tau_r: float, P: MotorParams) -> tuple:
    """Commands [1] in range that keep the collective thrust [N] (clipped to 4 cmd_min .. 4 cmd_max
    in command terms) and the torques' direction, scaled by the largest common factor in [0, 1]
    that fits every motor. The motor that limits the factor is set to its limit exactly."""
    k, lo, hi = P.cmd_per_newton, P.cmd_min, P.cmd_max
    base = (saturate(k * thrust / 4.0, lo, hi),) * 4
    spread = tuple(k * f for f in forces_from_commands(0.0, tau_p, tau_q, tau_r, l=P.l, d=P.d))
    scale, binding = fit_scale(base, spread, lo, hi)
    return _add_scaled(base, spread, scale, binding, lo, hi)


def desaturated_commands(thrust: float, tau_p: float, tau_q: float, tau_r: float, P: MotorParams) -> tuple:
    """Commands [1] in range by priority, yaw last: the collective thrust [N] (clipped to
    4 cmd_min .. 4 cmd_max in command terms), then the roll and pitch torques [N.m] scaled by the
    largest common factor in [0, 1] that fits with that thrust, then the yaw torque [N.m] scaled
    by the largest factor that fits with both. Yaw authority is the small one on a quadrotor
    (d against l: 5 % of roll/pitch on the Mambo), so it is what a full motor gives up first."""
    k, lo, hi, l, d = P.cmd_per_newton, P.cmd_min, P.cmd_max, P.l, P.d
    base = (saturate(k * thrust / 4.0, lo, hi),) * 4
    tilt = tuple(k * f for f in forces_from_commands(0.0, tau_p, tau_q, 0.0, l=l, d=d))
    mid = _add_scaled(base, tilt, *fit_scale(base, tilt, lo, hi), lo, hi)
    yaw = tuple(k * f for f in forces_from_commands(0.0, 0.0, 0.0, tau_r, l=l, d=d))
    return _add_scaled(mid, yaw, *fit_scale(mid, yaw, lo, hi), lo, hi)


def unmet_axes(request: tuple, cmds: tuple, P: MotorParams) -> tuple:
    """Per axis (thrust, roll, pitch, yaw), whether the commands [1] deliver other than the request
    (u [N], tau_p, tau_q, tau_r [N.m]) by more than rounding (UNMET_TOLERANCE of the axis's full
    range). The commands' own mix, before any lag or rotor fault: what the allocation gave up."""
    k = P.cmd_per_newton
    got = commands_from_forces(tuple(c / k for c in cmds), l=P.l, d=P.d)
    full = 4.0 * P.cmd_max / k  # N: four motors at their limit
    rows = (1.0, arm_moment(P.l), arm_moment(P.l), P.d)
    return tuple(abs(g - r) > UNMET_TOLERANCE * full * w for g, r, w in zip(got, request, rows))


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
                 state: tuple, h: float, P: MotorParams, effectiveness: tuple | None = None) -> MotorOutput:
    """One macro step of length h [s] from the lag state ``state`` (rotor forces at t [N]).

    h = 0 (initialisation) or motor_tau = 0: the rotors deliver the commanded forces at once.
    ``effectiveness`` (4 shares [1], None = all 1): what each rotor delivers of its (lagged) force.
    """
    if not enable:
        return MotorOutput(OFF, OFF, 0.0, (0.0, 0.0, 0.0), 0.0, False, OFF, ALL_MET)
    # List comprehensions, not tuple(generator): this runs once per macro step.
    k, lo, hi = P.cmd_per_newton, P.cmd_min, P.cmd_max
    raw = tuple([k * f for f in forces_from_commands(thrust, tau_p, tau_q, tau_r, l=P.l, d=P.d)])
    cmds = tuple([lo if c < lo else hi if c > hi else c for c in raw])  # saturate(), inlined
    saturated = cmds != raw
    unmet = ALL_MET
    if saturated:
        if P.thrust_priority:
            cmds = thrust_priority_commands(thrust, tau_p, tau_q, tau_r, P)
        elif P.desaturation:
            cmds = desaturated_commands(thrust, tau_p, tau_q, tau_r, P)
        unmet = unmet_axes((thrust, tau_p, tau_q, tau_r), cmds, P)
    targets = tuple([c / k for c in cmds])
    if h > 0.0 and P.motor_tau > 0.0:
        lagged = [lag_step(f0, fc, h, P.motor_tau) for f0, fc in zip(state, targets)]
        forces = tuple([m for m, _ in lagged])
        end = tuple([e for _, e in lagged])
    else:
        forces = end = targets
    if effectiveness is not None:
        forces = tuple([e * f for e, f in zip(effectiveness, forces)])
    u, tp, tq, tr = commands_from_forces(forces, l=P.l, d=P.d)
    return MotorOutput(cmds, forces, u, (tp, tq, tr), relative_rotor_speed(forces, k_f=P.k_f), saturated, end, unmet)
