"""QuadrotorPlant FMU through fmpy: physics against independent, hand-derived expectations.

Nothing here calls uavcosim_fmus.core: expectations come from closed-form solutions (hover, free
fall, first-order rate response, forced rate response) and from the corrected equations of
docs/model.md written out again with numpy (mixer, rotor speeds, the full right-hand side of
Eqs 1-7 at a generic state).

Tolerances: the plant integrates with classical RK4, which is exact (up to round-off) on
polynomials of degree <= 4, so polynomial motions are checked to ~1e-12 (a few hundred RK4 stages
of round-off, each ~1e-16 relative). Exponential responses are checked with sub-steps h such that
lambda h <= 3e-3: RK4's local relative error there is ~(lambda h)^5/120 < 2e-15 per step.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from _fmi import J1, J2, STEP, fmu_instances, start, step, values  # noqa: F401 (fixture)

STATES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")

# Table 1 (docs/model.md, fmus/params/vehicle.toml "paper"), written out for the expectations.
M, G, K_R, L, D = 0.063, 9.8, 0.02, 0.0624, 0.0024
IX, IY, IZ = 0.0686e-3, 0.092e-3, 0.1366e-3
INERTIA = {"p": IX, "q": IY, "r": IZ}


@pytest.fixture
def plant(built_fmus, load_fmu):
    """plant(name, **start values) -> initialised QuadrotorPlant instance (start time 0)."""
    def make(name="plant", **start_values):
        return start(load_fmu, built_fmus["QuadrotorPlant"], name, **start_values)
    return make


def run(fmu, t0, h, n, **inputs):
    """n steps of h from t0 with the inputs held; returns the end time."""
    fmu.set(**inputs)
    t = t0
    for k in range(n):
        fmu.slave.doStep(t0 + k * h, h)
        t = t0 + (k + 1) * h
    return t


def test_hover_at_thrust_mg_stays_at_rest(plant):
    fmu = plant("hover", m=M, g=G, delta=0.0, thrust=M * G)
    run(fmu, 0.0, STEP, 200)  # 1 s
    got = values(fmu, *STATES)
    # az = (m g)/m - g is zero up to one rounding (~2e-15 m/s2): after 1 s |z| < 1e-14.
    for name in STATES:
        assert abs(got[name]) <= 1e-12, (name, got[name])
    f = fmu.get("f1", "f2", "f3", "f4", "Omega")
    assert f[:4] == pytest.approx([M * G / 4] * 4, rel=1e-15, abs=0)  # equal forces, one rounding
    assert f[4] == 0.0  # sqrt(f1) - sqrt(f2) + sqrt(f3) - sqrt(f4) of four equal forces


def test_free_fall_is_exact_parabola(plant):
    # Zero thrust: eta1'' = -g e3. Give it an initial height, climb rate and horizontal speed:
    # z = z0 + vz0 t - g t^2/2, x = x0 + vx0 t (k_t = 0). RK4 is exact on these polynomials.
    z0, vz0, x0, vx0 = 10.0, 2.0, -1.0, 0.5
    fmu = plant("fall", g=G, k_t=0.0, delta=0.0, z0=z0, vz0=vz0, x0=x0, vx0=vx0, thrust=0.0)
    for k in range(200):
        fmu.slave.doStep(k * STEP, STEP)
        t = (k + 1) * STEP
        if (k + 1) % 50 == 0:
            x, z, vx, vz = fmu.get("x", "z", "vx", "vz")
            # |z| <= 10 m: 400 RK4 sub-steps of round-off stay well below 1e-12 m.
            assert z == pytest.approx(z0 + vz0 * t - G * t * t / 2, abs=1e-12)
            assert vz == pytest.approx(vz0 - G * t, abs=1e-12)
            assert x == pytest.approx(x0 + vx0 * t, abs=1e-12)
            assert vx == pytest.approx(vx0, abs=1e-15)
    assert fmu.get("phi", "theta", "psi", "p", "q", "r") == [0.0] * 6  # no torque, no disturbance


@pytest.mark.parametrize("axis", ["p", "q", "r"])
def test_pure_torque_gives_first_order_rate_response(plant, axis):
    """nu2' = (tau - k_r nu)/I on one axis from level rest (delta = 0). A pure roll or pitch
    torque keeps the four rotor speeds pairwise equal, so Omega = 0; a pure yaw torque gives
    Omega != 0, but g1 = Omega [-q/Ix, p/Iy, 0] vanishes with p = q = 0. Analytic solution:
    w(t) = tau/k_r (1 - exp(-k_r t/I)), angle(t) = tau/k_r (t - I/k_r (1 - exp(-k_r t/I)))."""
    tau = 1e-4  # N.m; with thrust = m g every rotor force stays positive
    I = INERTIA[axis]
    h = 1e-5  # s; k_r h / I <= 2.9e-3 (see module docstring)
    fmu = plant(f"torque_{axis}", m=M, g=G, k_r=K_R, Ix=IX, Iy=IY, Iz=IZ, l=L, d=D, delta=0.0,
                thrust=M * G, **{f"tau_{axis}": tau})
    fmu.slave.doStep(0.0, h)
    w1 = fmu.get(axis)[0]
    # One tiny step: w(h) ~ tau h/I minus the drag term tau k_r h^2/(2 I^2), i.e. 0.15 % less.
    first_order = tau * h / I
    assert w1 == pytest.approx(first_order * (1 - K_R * h / (2 * I)), rel=1e-5)
    assert w1 < first_order
    t = run(fmu, h, h, 99)  # to t = 1 ms, about a third of the time constant I/k_r
    lam = K_R / I
    expected_rate = tau / K_R * (1 - math.exp(-lam * t))
    expected_angle = tau / K_R * (t - (1 - math.exp(-lam * t)) / lam)
    angle = {"p": "phi", "q": "theta", "r": "psi"}[axis]
    got = values(fmu, *STATES)
    # 100 steps of local relative error < 2e-15, plus round-off: 1e-11 relative is generous.
    assert got[axis] == pytest.approx(expected_rate, rel=1e-11)
    assert got[angle] == pytest.approx(expected_angle, rel=1e-10)
    for other in set("pqr") - {axis}:
        assert got[other] == 0.0


def _mixer(l, d):
    """The corrected Eq 6 (docs/model.md): rows [1 1 1 1], [c -c -c c], [c c -c -c], [d -d d -d]."""
    c = l * math.sqrt(2) / 2
    return np.array([[1, 1, 1, 1], [c, -c, -c, c], [c, c, -c, -c], [d, -d, d, -d]], dtype=float)


SPIN = np.array([1.0, -1.0, 1.0, -1.0])


@pytest.mark.parametrize("commands", [
    (0.7, 2e-3, -1e-3, 1e-4),     # all forces positive
    (0.7, 1e-3, 5e-4, 3e-3),      # yaw demand large enough that rotors 2 and 4 go negative
])
def test_rotor_forces_and_omega_are_the_mixer_inverse(plant, commands):
    u, tp, tq, tr = commands
    l, d, k_f = 0.08, 0.003, 2.5  # non-default, so the FMU must use the parameters
    fmu = plant("mixer", l=l, d=d, k_f=k_f, thrust=u, tau_p=tp, tau_q=tq, tau_r=tr)
    M4 = _mixer(l, d)
    f = np.linalg.solve(M4, np.array(commands))
    omega = float(SPIN @ np.sqrt(np.maximum(f, 0.0) / k_f))  # a rotor cannot push: clip at 0
    names = ("f1", "f2", "f3", "f4", "Omega")
    at_init = fmu.get(*names)
    # linalg.solve vs the closed-form inverse: both a few roundings of O(1) numbers.
    np.testing.assert_allclose(at_init[:4], f, rtol=0, atol=1e-14)
    assert at_init[4] == pytest.approx(omega, abs=1e-13)
    np.testing.assert_allclose(M4 @ np.array(at_init[:4]), commands, rtol=0, atol=1e-14)
    if commands[3] == 3e-3:
        assert f[1] < 0 and f[3] < 0  # the clipping case really clips
    # The outputs after doStep(t, h) are the forces held over that step: the same values.
    fmu.slave.doStep(0.0, STEP)
    assert fmu.get(*names) == at_init
    # New commands at the next communication point show after the next step.
    step(fmu, STEP, STEP, thrust=0.6, tau_p=0.0, tau_q=0.0, tau_r=0.0)
    np.testing.assert_allclose(fmu.get(*names), [0.15, 0.15, 0.15, 0.15, 0.0], rtol=0, atol=1e-15)


def test_initial_state_parameters_appear_in_outputs(plant):
    initial = dict(zip(STATES, (1.5, -2.0, 3.25, 0.1, -0.2, 0.3, 0.2, -0.3, 2.5, 0.4, -0.5, 0.6)))
    fmu = plant("initial", **{f"{k}0": v for k, v in initial.items()})
    assert values(fmu, *STATES) == initial  # exactly: copied, not computed


def test_disturbance_drives_roll_rate_with_the_sign_and_size_of_its_integral(plant):
    """Zero torque and thrust (Omega = 0), only the p component of h: p' = delta sin(t) - k p,
    k = k_r/Ix. From rest: p(t) = delta/(k^2 + 1) (k sin t - cos t + exp(-k t)); for small t,
    p ~ delta t^2/2 (the integral of sin t delta) less the drag, delta k t^3/6."""
    delta = 0.2
    h = 1e-5
    fmu = plant("disturbance", k_r=K_R, Ix=IX, delta=delta, h_p=1.0, h_q=0.0, h_r=0.0, h_omega=1.0)
    k = K_R / IX
    run(fmu, 0.0, h, 10)
    t = 10 * h
    p = fmu.get("p")[0]
    assert p > 0  # sin(t) > 0 for small t > 0 pushes p up
    assert p == pytest.approx(delta * (t * t / 2 - k * t ** 3 / 6), rel=2e-4)  # next term: (k t)^2/12 = 7e-5
    t = run(fmu, t, h, 990)  # to t = 10 ms, three time constants
    expected = delta / (k * k + 1) * (k * math.sin(t) - math.cos(t) + math.exp(-k * t))
    assert fmu.get("p")[0] == pytest.approx(expected, rel=1e-9)  # cancellation of O(1/k) terms
    assert fmu.get("q", "r") == [0.0, 0.0]


def test_disturbance_sign_follows_delta_and_frequency(plant):
    """h(t) = sin(h_omega t) [h_p h_q h_r]: negative delta or a negative weight pushes the other
    way; a larger h_omega makes the early push larger (sin(w t) ~ w t)."""
    h, n = 1e-4, 5
    got = {}
    for label, kw in {"base": {}, "neg_delta": {"delta": -0.2}, "neg_weight": {"h_q": -0.8},
                      "fast": {"h_omega": 2.0}}.items():
        fmu = plant(label, **{"delta": 0.2, "h_q": 0.8, "h_omega": 1.0, **kw})
        run(fmu, 0.0, h, n)
        got[label] = fmu.get("p", "q")
    assert got["base"][0] > 0 and got["base"][1] > 0
    assert got["neg_delta"] == pytest.approx([-got["base"][0], -got["base"][1]], rel=1e-12)
    assert got["neg_weight"][0] == pytest.approx(got["base"][0], rel=1e-12)
    assert got["neg_weight"][1] == pytest.approx(-got["base"][1], rel=1e-12)
    assert got["fast"][0] == pytest.approx(2 * got["base"][0], rel=1e-6)  # sin(2 t)/sin(t) = 2 cos t


def _manoeuvre(fmu, n=100):
    """0.5 s of varying commands (step-started at t = 0) with the paper's disturbance on."""
    out = []
    for k in range(n):
        t = k * STEP
        step(fmu, t, STEP, thrust=M * G * (1 + 0.2 * math.sin(3 * t)), tau_p=2e-4 * math.sin(7 * t),
             tau_q=-1.5e-4 * math.cos(5 * t), tau_r=1e-4 * math.sin(2 * t))
        out.append(fmu.get(*STATES))
    return np.array(out)


def test_dt_internal_changes_results_only_at_rk4_error_level(plant):
    reference = _manoeuvre(plant("fine", dt_internal=1e-4))
    runs = {dt: _manoeuvre(plant(f"dt{dt}", **({} if dt == 2.5e-3 else {"dt_internal": dt})))
            for dt in (5e-3, 2.5e-3, 1.25e-3)}  # 2.5 ms is the default: two sub-steps per step
    scale = np.max(np.abs(reference), axis=0)
    assert np.all(scale[9:] > 4e-3)  # the rates really move (rad/s)
    err = {dt: np.max(np.abs(run - reference), axis=0) for dt, run in runs.items()}
    # The default sub-step stays within 1e-3 of each signal's range (largest: q, 4e-4, right
    # after the step start of tau_q; the rate modes k_r/I ~ 150-290 1/s are fast) ...
    assert np.all(err[2.5e-3] <= 1e-3 * scale), err[2.5e-3] / scale
    # ... and each halving of the sub-step shrinks the difference by about 2^4 = 16, i.e. it is
    # RK4's truncation error and nothing else (measured 19-32: lambda h up to 1.5 is not yet fully
    # asymptotic, so the higher-order terms add to the ratio).
    for coarse, fine in ((5e-3, 2.5e-3), (2.5e-3, 1.25e-3)):
        ratio = err[coarse] / err[fine]
        assert np.all((ratio > 12) & (ratio < 40)), (coarse, ratio)


def test_state_derivative_at_a_generic_state_matches_eqs_1_to_7(built_fmus, fmu_instances):
    """The whole right-hand side at a generic state, through the FMU: the slope of one tiny step
    (Richardson-extrapolated from steps h and 2h: 2 D(h) - D(2h) = x' + O(h^2)) against
    docs/model.md's equations written with numpy -- J1 = Rz Ry Rx, J2 as a matrix,
    f = -I^-1 (nu x I nu), g1 = Omega [-q/Ix, p/Iy, 0], g2 = -nu/I, h(t) = sin(w t) [h_p h_q h_r],
    Omega from the mixer inverse by hand. Start time 0.9 s, so the disturbance is not zero."""
    P = dict(m=M, g=G, k_t=0.05, k_r=K_R, l=L, d=D, I_R=0.010209, Ix=IX, Iy=IY, Iz=IZ, k_f=1.0,
             delta=0.2, h_p=1.0, h_q=0.8, h_r=0.6, h_omega=1.3)
    s0 = np.array([0.1, -0.2, 1.5, 0.3, -0.1, 0.2, 0.2, -0.3, 0.5, 0.5, -0.3, 0.4])
    u = dict(thrust=0.7, tau_p=1e-4, tau_q=-2e-4, tau_r=3e-4)
    t0 = 0.9
    start_values = {**P, **{f"{n}0": v for n, v in zip(STATES, s0)}, **u}

    def slope(h):
        fmu = fmu_instances(built_fmus["QuadrotorPlant"], f"slope_{h}", start_time=t0, **start_values)
        fmu.slave.doStep(t0, h)  # one RK4 sub-step (h < dt_internal)
        return (np.array(fmu.get(*STATES)) - s0) / h

    h = 1e-6
    measured = 2 * slope(h) - slope(2 * h)

    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = s0
    f = np.linalg.solve(_mixer(P["l"], P["d"]), [u["thrust"], u["tau_p"], u["tau_q"], u["tau_r"]])
    assert np.all(f > 0)
    Omega = float(SPIN @ np.sqrt(f / P["k_f"]))
    vel = np.array([vx, vy, vz])
    acc = -P["g"] * np.array([0, 0, 1.0]) + u["thrust"] / P["m"] * J1(phi, theta, psi)[:, 2] - P["k_t"] / P["m"] * vel
    I = np.array([P["Ix"], P["Iy"], P["Iz"]])
    w = np.array([p, q, r])
    wdot = (-np.cross(w, I * w) / I + P["I_R"] * Omega * np.array([-q / I[0], p / I[1], 0.0]) - P["k_r"] * w / I
            + math.sin(P["h_omega"] * t0) * P["delta"] * np.array([P["h_p"], P["h_q"], P["h_r"]])
            + np.array([u["tau_p"], u["tau_q"], u["tau_r"]]) / I)
    expected = np.concatenate([vel, acc, J2(phi, theta) @ w, wdot])
    # The O(h^2) remainder is largest on the fast rates (modes k_r/I ~ 290 1/s): measured 3.6e-6
    # on p' = 137 rad/s2; round-off ~1e-9. 1e-7 relative plus 1e-6 absolute is safe and still
    # catches any wrong term (the smallest, the disturbance on r', is 0.11 rad/s2).
    np.testing.assert_allclose(measured, expected, rtol=1e-7, atol=1e-6)


def test_disturbance_uses_absolute_time(built_fmus, fmu_instances):
    """Starting the experiment at t0 = pi/2 (sin = 1): from rest the roll rate starts at slope
    delta, not at 0 as it would from t = 0 (controllers evaluate h(t) at the same absolute t)."""
    t0, h = math.pi / 2, 1e-6
    fmu = fmu_instances(built_fmus["QuadrotorPlant"], "late_start", start_time=t0, delta=0.2, h_q=0.0, h_r=0.0)
    fmu.slave.doStep(t0, h)
    # p(h) = delta h (1 - k h/2 + ...), k = k_r/Ix = 292 1/s: 1.5e-4 below delta h.
    assert fmu.get("p")[0] == pytest.approx(0.2 * h, rel=3e-4)


def test_accelerometer_outputs_are_the_body_specific_force(plant):
    """Hovering level: (0, 0, g). Tilted at rest with drag: J1^T ((u/m) J1 e3 - (k_t/m) v) at the
    end of the step, from the definitions (numpy), with the thrust of that step."""
    fmu = plant("hover_acc", m=M, g=G, delta=0.0, thrust=M * G)
    run(fmu, 0.0, STEP, 10)
    assert fmu.get("acc_x", "acc_y", "acc_z") == pytest.approx([0.0, 0.0, G], abs=1e-15)

    k_t, thrust = 0.05, 0.7
    fmu = plant("tilted_acc", m=M, g=G, delta=0.0, k_t=k_t, phi0=0.2, theta0=-0.1, psi0=0.5, vx0=1.0, vz0=-0.5,
                thrust=thrust)
    run(fmu, 0.0, STEP, 3)
    got = values(fmu, *STATES, "acc_x", "acc_y", "acc_z")
    R = J1(got["phi"], got["theta"], got["psi"])
    v = np.array([got["vx"], got["vy"], got["vz"]])
    expected = R.T @ (thrust / M * R @ np.array([0.0, 0.0, 1.0]) - k_t / M * v)
    np.testing.assert_allclose([got["acc_x"], got["acc_y"], got["acc_z"]], expected, rtol=1e-13, atol=1e-15)
