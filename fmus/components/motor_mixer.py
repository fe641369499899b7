"""MotorMixer FMU: thrust and torques -> four saturated (optionally lagged) motors -> what they deliver.

The math is uavcosim_fmus.core.motors (mixer, command map 1530.7 per N, per-motor clip to
[10, 500] or, with thrust_priority = 1, thrust kept and torques scaled, or, with desaturation = 1,
thrust kept, then roll and pitch, yaw last; first-order lag solved exactly over the step; an
optional loss of effectiveness of single rotors from a given time). Sampled feedthrough: after
do_step(t, h) every output is a function of the inputs at t (and the lag state), held over
[t, t + h): thrust_out and tau_*_out go straight to the plant's inputs in the same step
(Gauss-Seidel). At initialisation the outputs are those of the initial inputs with the rotors
already at their commanded thrust (no lag transient at t = 0).

l, d and k_f must be the plant's: the plant mixes thrust_out and tau_*_out again into its rotor
forces, which are then exactly this FMU's f1..f4, and its Omega this FMU's Omega.

The rotor fault is a set of parameters, not an input: the scenario format's faults act on
connections, and the single rotors' forces are no connection of the flight loop (the plant takes
thrust and torques); docs/flight-test.md says why. Variables added after the first release are
declared last, so the older ones keep their value references.
"""
from __future__ import annotations

from .base import UavComponent
from ..core import params
from ..core.motors import CMD_MAX, CMD_MIN, CMD_PER_NEWTON, MotorParams, motor_sample

INPUTS = ("thrust", "tau_p", "tau_q", "tau_r", "motor_enable")


class MotorMixer(UavComponent):
    description = ("Motors behind the X mixer: thrust and torques to four motor commands (1530.7 per N), "
                   "clipped per motor to [10, 500] (or thrust first, or yaw last), optional first-order motor lag, "
                   "optional rotor faults, and the thrust, torques and rotor speeds the rotors deliver")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        vehicle = params.vehicle("mambo_flight")
        self.parameter("l", vehicle["l"], "m", "Arm length, rotor to centre (the plant's)", bound=">0")
        self.parameter("d", vehicle["d"], "m", "Yaw torque per unit rotor force (the plant's)", bound=">0")
        self.parameter("k_f", vehicle["k_f"], "N.s2", "Rotor thrust coefficient f = k_f Omega^2 (the plant's)", bound=">0")
        self.parameter("cmd_per_newton", CMD_PER_NEWTON, "1/N",
                       "Motor command per newton of rotor thrust (MathWorks' minidrone model)", bound=">0")
        self.parameter("cmd_min", CMD_MIN, "1", "Lowest motor command (a running motor; commands below are clipped)", bound=">=0")
        self.parameter("cmd_max", CMD_MAX, "1", "Highest motor command (commands above are clipped)", bound=">0")
        self.parameter("motor_tau", 0.0, "s", "Motor time constant of the first-order lag on rotor thrust (0: none)",
                       bound=">=0")
        self.integer_parameter("thrust_priority", 0, "Saturation rule: 0 clips each motor command on its own (the support "
                               "package's); 1 keeps the collective thrust and scales the torques down together",
                               allowed=(0, 1))
        self.input("thrust", 0.0, "N", "Requested collective thrust (from the position controller)")
        for axis, about in zip("pqr", "xyz"):
            self.input(f"tau_{axis}", 0.0, "N.m", f"Requested torque about body {about} (from the attitude controller or fault block)")
        self.input("motor_enable", 1.0, "1", "Motors on when >= 0.5; below: motors cut (commands 0, no thrust)")
        self.output("thrust_out", 0.0, "N", "Collective thrust the rotors deliver over the step (to the plant)", depends_on=INPUTS)
        for axis, about in zip("pqr", "xyz"):
            self.output(f"tau_{axis}_out", 0.0, "N.m", f"Torque about body {about} the rotors deliver over the step (to the plant)",
                        depends_on=INPUTS)
        for i in range(1, 5):
            self.output(f"cmd{i}", 0.0, "1", f"Motor {i} command after saturation ({CMD_MIN:g}..{CMD_MAX:g}; 0 when cut)",
                        depends_on=INPUTS)
        for i in range(1, 5):
            self.output(f"f{i}", 0.0, "N", f"Rotor {i} thrust delivered, mean over the step", depends_on=INPUTS)
        self.output("Omega", 0.0, "rad/s", "Relative rotor speed Omega1 - Omega2 + Omega3 - Omega4 of the delivered forces "
                    "(as the plant computes it; informational)", depends_on=INPUTS)
        self.output("saturated", 0.0, "1", "1 when any motor command was clipped this step "
                    "(the unsaturated commands did not fit the range, whatever the rule), else 0", depends_on=INPUTS)
        self.integer_parameter("desaturation", 0, "Saturation rule yaw last: 1 keeps the collective thrust, then roll and "
                               "pitch (one common scale), and gives yaw what is left (0: the rule above; not with "
                               "thrust_priority = 1)", allowed=(0, 1))
        self.parameter("rotor_fault_time", 0.0, "s", "From the first step at or after this time, rotor i delivers "
                       "rotor<i>_effectiveness of its force (a rotor fault; before it every rotor is whole)")
        for i in range(1, 5):
            self.parameter(f"rotor{i}_effectiveness", 1.0, "1", f"Share of its commanded force (and drag torque) rotor {i} "
                           "delivers from rotor_fault_time on, in [0, 1] (1: whole)", bound=">=0")
        for axis, text in (("thrust", "the collective thrust"), ("tau_p", "the roll torque"), ("tau_q", "the pitch torque"),
                           ("tau_r", "the yaw torque")):
            self.output(f"sat_{axis}", 0.0, "1", f"1 when this step's saturated commands do not deliver {text} asked for "
                        "(beyond rounding), else 0", depends_on=INPUTS)
        self._lag = (0.0,) * 4
        self._P = None
        self._faulty = None  # the rotors' shares under the rotor fault (None: every rotor whole)

    state_attributes = ("_lag",)  # rotor forces at the end of the last step (the lag's state)

    def check_parameters(self) -> None:
        if not self.cmd_max > self.cmd_min:
            self.fail(f"parameter cmd_max must be > cmd_min, got cmd_max = {self.cmd_max!r}, cmd_min = {self.cmd_min!r}")
        if self.thrust_priority and self.desaturation:
            self.fail("parameters thrust_priority = 1 and desaturation = 1 are two saturation rules; set one of them to 0")
        self.require_finite("rotor_fault_time")
        for i in range(1, 5):
            value = getattr(self, f"rotor{i}_effectiveness")
            if not 0.0 <= value <= 1.0:
                self.fail(f"parameter rotor{i}_effectiveness must be in [0, 1] (the share of its force the rotor "
                          f"delivers), got {value!r}")

    def derive(self) -> None:
        self._P = MotorParams(l=self.l, d=self.d, k_f=self.k_f, cmd_per_newton=self.cmd_per_newton,
                              cmd_min=self.cmd_min, cmd_max=self.cmd_max, motor_tau=self.motor_tau,
                              thrust_priority=bool(self.thrust_priority), desaturation=bool(self.desaturation))
        shares = tuple(float(getattr(self, f"rotor{i}_effectiveness")) for i in range(1, 5))
        self._faulty = None if shares == (1.0,) * 4 else shares

    def compute_outputs(self) -> None:
        self._sample(0.0, None)  # like the scenario's faults, the rotor fault does not act at initialisation

    def step(self, t: float, h: float) -> None:
        # from the first communication point t_k >= rotor_fault_time on (tolerance 1e-9 h), as the
        # scenario's fault events and the FaultBlock FMU take effect
        faulty = self._faulty
        self._sample(h, faulty if faulty is not None and self.rotor_fault_time <= t + 1e-9 * h else None)

    def _sample(self, h: float, effectiveness) -> None:
        out = motor_sample(self.thrust, self.tau_p, self.tau_q, self.tau_r, enable=self.motor_enable >= 0.5,
                           state=self._lag, h=h, P=self._P, effectiveness=effectiveness)
        self._lag = out.state
        self.thrust_out = out.thrust
        self.tau_p_out, self.tau_q_out, self.tau_r_out = out.torques
        self.cmd1, self.cmd2, self.cmd3, self.cmd4 = out.commands
        self.f1, self.f2, self.f3, self.f4 = out.forces
        self.Omega = out.Omega
        self.saturated = 1.0 if out.saturated else 0.0
        self.sat_thrust, self.sat_tau_p, self.sat_tau_q, self.sat_tau_r = (1.0 if u else 0.0 for u in out.unmet)
