"""AttitudeCAS and AttitudeNAS FMUs: the angle-to-rate loop and the adaptive rate controllers.

Both have exactly the same interface, so one replaces the other by changing only the FMU. Sampled:
do_step(t, h) computes the torque from the inputs at t and the current estimates, outputs it (held
over [t, t + h]) together with the estimates it used, then advances the estimates (and CAS's
reference model) by forward Euler over h. The rate-loop gain used per step is chosen by
alpha_discretisation (0: alpha as given; 1: alpha_d = (1 - exp(-alpha h))/h), see docs/model.md.

Saturation-aware options (both off by default, the paper's law; docs/flight-test.md):

* ``saturation_hold = 1``: the estimates do not advance for a step whose torque the mixer reports
  not delivered. The input ``saturated`` (mixer.saturated, default 0: never saturated, so a loop
  without the connection runs today's law) is the mixer's verdict on this controller's torque of
  the *previous* step (the mixer steps after it), so the advance of step k is deferred to the start
  of step k + 1, where that verdict is known: the torque of step k + 1 then uses exactly the
  estimates it would use without the option whenever nothing saturated.
* ``estimate_projection = 1``: the estimates the law uses are kept in I_R >= 0, 0 <= k_r <= k_r_max,
  |delta| <= delta_max. CAS's estimates are its parameter values; NAS's torque uses the effective
  estimates hat - rho, so NAS's projection acts on those (its raw hat is moved by what the clip
  removes, so it does not wind up behind the clip).

Variables added after the first release (``saturated`` and the options) are declared last, so the
older ones keep their value references.
"""
from __future__ import annotations

from .base import UavComponent
from .plant import declare_disturbance_shape
from ..core import attitude_control as ac
from ..core import params
from ..core.attitude_model import disturbance_shape
from ..core.rotations import check_not_singular

INPUTS = (
    ("phi_ref", "rad", "Desired roll angle"), ("theta_ref", "rad", "Desired pitch angle"), ("psi_ref", "rad", "Desired yaw angle"),
    ("phi", "rad", "Measured roll angle"), ("theta", "rad", "Measured pitch angle"), ("psi", "rad", "Measured yaw angle"),
    ("p", "rad/s", "Measured body roll rate"), ("q", "rad/s", "Measured body pitch rate"), ("r", "rad/s", "Measured body yaw rate"),
    ("Omega", "rad/s", "Relative rotor speed (Eq 4)"),
)
INPUT_NAMES = tuple(n for n, _, _ in INPUTS) + ("saturated",)  # saturated: declared last (below)
# Magnitude (SI units) beyond which a controller quantity counts as run away. The largest we
# recorded in flying runs is 43 (NAS's raw delta_hat under multiple faults), so this only
# catches divergence.
DIVERGENCE_LIMIT = 1e6
ESTIMATES = (("I_R", "kg.m2", "propeller inertia I_R"), ("k_r", "N.m.s", "rotational drag k_r"), ("delta", "rad/s2", "disturbance amplitude delta"))
# Projection ranges (estimate_projection = 1): Table 1's k_r is 0.02 N.m.s and uncertain (the flight
# report sweeps it down to 0.001), the disturbance the plants carry is 0.2 rad/s2 (0.1 for
# multiple faults): bounds that hold every value we simulate with room, and exclude the runaway
# values of the fault flights (k_r_eff < 0, delta_eff 45-530 rad/s2, docs/flight-test.md).
K_R_MAX = 0.04
DELTA_MAX = 2.0


class AttitudeController(UavComponent):
    """What CAS and NAS share: interface, angle-to-rate loop, known model, checks."""

    scheme = ""
    gain_names = ()  # (name, unit, description) of the three adaptation gains
    gain_key = ""  # key of the gain triple in params/gains.toml

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        vehicle, gains = params.vehicle("paper"), params.gains("gs_5ms")
        for axis in ("x", "y", "z"):
            self.parameter(f"I{axis}", vehicle[f"I{axis}"], "kg.m2", f"Moment of inertia about body {axis} known to the controller",
                           bound=">0")
        declare_disturbance_shape(self)
        self.parameter("K_eta", gains["K_eta"], "1/s", "Angle-to-rate gain: nu2d = J2^-1 K_eta (eta2d - eta2)", tunable=True)
        self.parameter("alpha", gains["alpha"], "1/s", "Rate-tracking gain alpha (Theorems 1, 2)", tunable=True)
        self.integer_parameter(
            "alpha_discretisation", gains["alpha_discretisation"],
            "How alpha becomes the per-step gain: 0 = alpha as given; 1 = alpha is a continuous rate, use (1 - exp(-alpha h))/h",
            allowed=(ac.ALPHA_AS_GIVEN, ac.ALPHA_ZOH_EXACT))
        for (name, unit, text), value in zip(self.gain_names, gains[self.gain_key]):
            self.parameter(name, value, unit, text, tunable=True)
        for name, unit, text in ESTIMATES:
            self.parameter(f"{name}_hat0", 0.0, unit, f"Initial estimate of the {text}")
        self.parameter("divergence_limit", DIVERGENCE_LIMIT, "1",
                       "A step fails (fmi2Discard) when a torque, estimate or (CAS) reference-model rate "
                       "exceeds this magnitude in SI units, or is not finite", tunable=True, bound=">0")
        for name, unit, text in INPUTS:
            self.input(name, 0.0, unit, text)
        for axis, about in zip("pqr", "xyz"):
            self.output(f"tau_{axis}", 0.0, "N.m", f"Commanded torque about body {about}", depends_on=INPUT_NAMES)
        for axis in "pqr":
            self.output(f"{axis}_ref", 0.0, "rad/s", f"Desired body rate {axis} from the angle loop", depends_on=INPUT_NAMES)
        for name, unit, text in ESTIMATES:
            self.output(f"{name}_hat", 0.0, unit, f"Raw estimate of the {text}", depends_on=INPUT_NAMES)
        for name, unit, text in ESTIMATES:
            self.output(f"{name}_eff", 0.0, unit, f"Effective estimate of the {text} ({self.effective_text})", depends_on=INPUT_NAMES)
        self.integer_parameter("saturation_hold", 0, "1: the estimates do not advance for a step whose torque the mixer "
                               "reports saturated (input saturated); 0: the paper's law", allowed=(0, 1))
        self.integer_parameter("estimate_projection", 0, "1: the estimates the law uses are kept in I_R >= 0, "
                               "0 <= k_r <= k_r_max, |delta| <= delta_max (NAS: the effective estimates); 0: the paper's law",
                               allowed=(0, 1))
        self.parameter("k_r_max", K_R_MAX, "N.m.s", "Projection: the largest k_r estimate (twice Table 1's 0.02)",
                       bound=">=0")
        self.parameter("delta_max", DELTA_MAX, "rad/s2", "Projection: the largest |delta| estimate (ten times the paper's 0.2)",
                       bound=">=0")
        self.input("saturated", 0.0, "1", "Mixer's report (mixer.saturated) that this controller's torque of the previous "
                   "step was not delivered (>= 0.5); used by saturation_hold; default 0: never saturated")
        self._estimates = (0.0, 0.0, 0.0)
        self._last_step = self.default_step
        self._model: tuple[float, ...] = ()  # CAS's reference model rates; NAS has none
        self._pending = None  # saturation_hold: (h, estimate rates) of the last step, waiting for the mixer's verdict

    state_attributes = ("_estimates", "_last_step", "_pending")

    def check_parameters(self) -> None:
        self.require_finite("K_eta", "alpha", "h_p", "h_q", "h_r", "h_omega",
                            *(n for n, _, _ in self.gain_names), "I_R_hat0", "k_r_hat0", "delta_hat0")
        try:
            ac.check_projection_range(self.k_r_max, self.delta_max)
        except ValueError as exc:
            self.fail(f"parameter {exc}")

    def compute_outputs(self) -> None:
        self._estimates = (self.I_R_hat0, self.k_r_hat0, self.delta_hat0)
        self._pending = None
        self._reset_scheme_state()
        self._control(self.start_time, self._last_step)

    def step(self, t: float, h: float) -> None:
        self._last_step = h
        if self.saturation_hold:
            if self._pending is not None:  # the last step's advance, now that the mixer has judged its torque
                T, rates = self._pending
                self._estimates = ac.advance_estimates(self._estimates, rates, T, hold=self.saturated >= 0.5)
            self._pending = (h, self._advance_scheme_state(h, self._control(t, h)))
        else:
            self._advance(h, self._control(t, h))
        # A sampled adaptive loop that is unstable at this step grows without bound (CAS with
        # alpha = 300 at 7 ms reached 1e144): fail the step once anything leaves the limit.
        # The desired rates need no watch: they follow from the plant's angles, which the plant
        # guards. One max() over the tuple: NaN and inf fail the comparison too.
        watched = (self.tau_p, self.tau_q, self.tau_r, *self._estimates, *self._model)
        if not max(map(abs, watched)) <= self.divergence_limit:
            self._report_divergence(t, h, watched)

    def _report_divergence(self, t: float, h: float, watched: tuple) -> None:
        names = ("tau_p", "tau_q", "tau_r", "I_R_hat", "k_r_hat", "delta_hat", "p_model", "q_model", "r_model")
        name, value = next((n, v) for n, v in zip(names, watched) if not abs(v) <= self.divergence_limit)
        self.fail(f"{name} = {value!r} after the step from t = {t!r} s with step size h = {h!r} s "
                  f"(beyond divergence_limit {self.divergence_limit:g}, or not finite): the {self.scheme.upper()} "
                  f"loop is unstable at this step size; reduce h, alpha or the adaptation gains")

    def _control(self, t: float, T: float):
        """Compute and publish the outputs at t; return what _advance needs."""
        try:
            check_not_singular(self.theta)
        except ValueError as exc:
            self.fail(f"input theta: {exc}")
        att = (self.phi, self.theta, self.psi)
        nu2d = ac.angle_to_rate((self.phi_ref, self.theta_ref, self.psi_ref), att, self.K_eta)
        self.p_ref, self.q_ref, self.r_ref = nu2d
        h = disturbance_shape(t, (self.h_p, self.h_q, self.h_r), self.h_omega)
        alpha = ac.effective_alpha(self.alpha, T, self.alpha_discretisation)
        control = self._scheme_control((self.p, self.q, self.r), nu2d, self._estimates, h, alpha)
        self.I_R_hat, self.k_r_hat, self.delta_hat = self._estimates  # as used (projected, with the option)
        return control

    def _advance(self, T: float, control) -> None:
        """Advance the scheme's own states and the estimates by one step T."""
        self._estimates = ac.advance_estimates(self._estimates, self._advance_scheme_state(T, control), T)

    def _projected(self, values: tuple) -> tuple:
        return ac.project_estimates(values, self.k_r_max, self.delta_max)

    def _publish_torque_and_effective(self, tau: tuple, eff: tuple) -> None:
        self.tau_p, self.tau_q, self.tau_r = tau
        self.I_R_eff, self.k_r_eff, self.delta_eff = eff

    @property
    def inertia(self) -> dict:
        return {"Ix": self.Ix, "Iy": self.Iy, "Iz": self.Iz}


class AttitudeCAS(AttitudeController):
    description = "Classical adaptive attitude-rate controller (CAS, Theorem 1): certainty equivalence with a reference model"
    scheme = "cas"
    effective_text = "equal to the raw estimate for CAS"
    gain_key = "cas_gamma"
    gain_names = (
        ("gamma1", "kg2.m4.s2", "Adaptation gain of I_R (Eq 28)"),
        ("gamma2", "kg2.m4", "Adaptation gain of k_r (Eq 28)"),
        ("gamma3", "1/s2", "Adaptation gain of delta (Eq 28)"),
    )

    state_attributes = AttitudeController.state_attributes + ("_model",)

    def _reset_scheme_state(self) -> None:
        self._model = (self.p, self.q, self.r)  # reference model starts at the measured rates (nu~ = 0)

    def _scheme_control(self, nu2, nu2d, est, h, alpha):
        inertia = self.inertia
        if self.estimate_projection:
            est = self._estimates = self._projected(est)
        tau = ac.cas_torque(nu2=nu2, nu2d=nu2d, estimates=est, Omega=self.Omega, h=h, alpha=alpha, **inertia)
        self._publish_torque_and_effective(tau, est)
        rates = ac.cas_estimate_rates(nu2=nu2, nu2_model=self._model, Omega=self.Omega, h=h,
                                      gamma=(self.gamma1, self.gamma2, self.gamma3), **inertia)
        return rates, nu2d, alpha

    def _advance_scheme_state(self, T: float, control) -> tuple:
        """Advance the reference model by T; return the estimates' rates."""
        rates, nu2d, alpha = control
        self._model = ac.reference_model_step(self._model, nu2d, alpha, T)
        return rates


class AttitudeNAS(AttitudeController):
    description = "New adaptive attitude-rate controller (NAS, Theorem 2): estimates converge through the rho functions"
    scheme = "nas"
    effective_text = "raw estimate minus rho, the quantity that converges to the true value"
    gain_key = "nas_lambda"
    gain_names = (
        ("lambda1", "kg2.m4.s3", "Adaptation gain of I_R (Eq 35)"),
        ("lambda2", "kg2.m4.s", "Adaptation gain of k_r (Eq 35)"),
        ("lambda3", "1/s", "Adaptation gain of delta (Eq 35)"),
    )

    def _reset_scheme_state(self) -> None:
        pass

    def _scheme_control(self, nu2, nu2d, est, h, alpha):
        inertia = self.inertia
        lam = (self.lambda1, self.lambda2, self.lambda3)
        rho = ac.nas_rho(nu2=nu2, Omega=self.Omega, h=h, lam=lam, **inertia)
        if self.estimate_projection:
            eff = (est[0] - rho[0], est[1] - rho[1], est[2] - rho[2])
            used = self._projected(eff)
            if used != eff:  # move a clipped raw estimate by what the clip removed (the others stay as they are)
                self._estimates = tuple(e if u == f else u + r for e, u, f, r in zip(est, used, eff, rho))
            tau = ac.adaptive_torque(nu2=nu2, nu2d=nu2d, params_used=used, Omega=self.Omega, h=h, alpha=alpha, **inertia)
            self._publish_torque_and_effective(tau, used)
        else:
            tau = ac.nas_torque(nu2=nu2, nu2d=nu2d, estimates=est, rho=rho, Omega=self.Omega, h=h, alpha=alpha, **inertia)
            self._publish_torque_and_effective(tau, (est[0] - rho[0], est[1] - rho[1], est[2] - rho[2]))
        return ac.nas_estimate_rates(nu2=nu2, nu2d=nu2d, Omega=self.Omega, h=h, alpha=alpha, lam=lam, **inertia)

    def _advance_scheme_state(self, T: float, control) -> tuple:
        """NAS has no state besides the estimates: the control's result is their rates."""
        return control
