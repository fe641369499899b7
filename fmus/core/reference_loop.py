"""The closed loop of the paper, evaluated by calling the core functions directly (no FMI).

It is the oracle the co-simulation is checked against, and a quick way to study gains. The order
within a step is the Gauss-Seidel one the orchestrator uses: at t_k the trajectory and the plant's
outputs are sampled, the position controller and then the attitude controller compute their
commands, and the plant integrates over [t_k, t_k + T] with those commands held (multiplied by the
effectiveness of the torque channel, the paper's actuator fault).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from math import isfinite

from . import attitude_control as ac
from .attitude_model import disturbance_shape
from .mixer import forces_from_commands, relative_rotor_speed
from .plant import PlantParams, integrate
from .position_pd import position_pd
from .trajectory import Move, axis_reference

PAPER_MOVES = {  # axis -> moves (x, y, z in m; psi in rad); the experiment's order: z at 0 s, x at 10 s, y at 20 s
    "x": (Move(start=10.0, size=1.0, duration=4.0),),
    "y": (Move(start=20.0, size=1.0, duration=4.0),),
    "z": (Move(start=0.0, size=1.0, duration=4.0),),
}


@dataclass(kw_only=True)
class LoopConfig:
    """Everything one closed-loop run needs (SI units)."""

    vehicle: dict
    gains: dict
    scheme: str = "nas"  # "nas" | "cas"
    step: float = 0.005  # s, controller sample time = macro step
    plant_substep: float = 0.0025  # s, max RK4 sub-step (docs/model.md: accuracy)
    stop_time: float = 30.0  # s
    effectiveness: tuple = ()  # ((t_on, value), ...) on the torque channel
    moves: dict = field(default_factory=lambda: dict(PAPER_MOVES))


def effectiveness_at(t: float, schedule: tuple) -> float:
    """Torque effectiveness lambda(t) in [0, 1]: the value of the last event at or before t."""
    value = 1.0
    for t_on, v in schedule:
        if t >= t_on - 1e-12:
            value = v
    return value


def run(cfg: LoopConfig, record_every: int = 1) -> dict[str, list]:
    """Simulate and return recorded signals: name -> list of samples at t_k (k % record_every == 0)."""
    V, G = cfg.vehicle, cfg.gains
    P = PlantParams(m=V["m"], g=V["g"], k_t=V["k_t"], k_r=V["k_r"], I_R=V["I_R"], Ix=V["Ix"], Iy=V["Iy"], Iz=V["Iz"], delta=V["delta"])
    inertia = dict(Ix=V["Ix"], Iy=V["Iy"], Iz=V["Iz"])
    T = cfg.step
    alpha = ac.effective_alpha(G["alpha"], T, G["alpha_discretisation"])
    gamma = tuple(G["cas_gamma"])
    lam = tuple(G["nas_lambda"])
    Kp = (G["Kp"],) * 3
    Kd = (G["Kd"],) * 3

    state = (0.0,) * 12
    Omega = 0.0
    est = (0.0, 0.0, 0.0)
    model = (0.0, 0.0, 0.0)
    names = ("t", "x", "y", "z", "x_ref", "y_ref", "z_ref", "phi", "theta", "psi", "p", "q", "r",
             "p_ref", "q_ref", "r_ref", "thrust", "tau_p", "tau_q", "tau_r", "Omega",
             "I_R_hat", "k_r_hat", "delta_hat", "I_R_eff", "k_r_eff", "delta_eff")
    out = {n: [] for n in names}
    n_steps = round(cfg.stop_time / T)
    for k in range(n_steps + 1):
        t = k * T
        if not all(isfinite(v) for v in state) or abs(state[7]) > 1.5:  # diverged (or near the singularity)
            out["diverged_at"] = [t]
            break
        refs = {a: axis_reference(t, 0.0, cfg.moves.get(a, ())) for a in ("x", "y", "z", "psi")}
        pos, vel, att, nu2 = state[0:3], state[3:6], state[6:9], state[9:12]
        thrust, phi_r, theta_r, psi_r = position_pd(
            pos_ref=tuple(refs[a][0] for a in "xyz"), vel_ref=tuple(refs[a][1] for a in "xyz"),
            acc_ref=tuple(refs[a][2] for a in "xyz"), psi_ref=refs["psi"][0], pos=pos, vel=vel, att=att,
            m=V["m"], g=V["g"], k_t=V["k_t"], Kp=Kp, Kd=Kd)
        nu2d = ac.angle_to_rate((phi_r, theta_r, psi_r), att, G["K_eta"])
        h = disturbance_shape(t)
        if cfg.scheme == "cas":
            tau = ac.cas_torque(nu2=nu2, nu2d=nu2d, estimates=est, Omega=Omega, h=h, alpha=alpha, **inertia)
            eff = est
            rates = ac.cas_estimate_rates(nu2=nu2, nu2_model=model, Omega=Omega, h=h, gamma=gamma, **inertia)
            model = ac.reference_model_step(model, nu2d, alpha, T)
        else:
            rho = ac.nas_rho(nu2=nu2, Omega=Omega, h=h, lam=lam, **inertia)
            tau = ac.nas_torque(nu2=nu2, nu2d=nu2d, estimates=est, rho=rho, Omega=Omega, h=h, alpha=alpha, **inertia)
            eff = (est[0] - rho[0], est[1] - rho[1], est[2] - rho[2])
            rates = ac.nas_estimate_rates(nu2=nu2, nu2d=nu2d, Omega=Omega, h=h, alpha=alpha, lam=lam, **inertia)
        if k % record_every == 0:
            row = (t, *pos, refs["x"][0], refs["y"][0], refs["z"][0], *att, *nu2, *nu2d, thrust, *tau, Omega, *est, *eff)
            for n, v in zip(names, row):
                out[n].append(v)
        if k == n_steps:
            break
        est = tuple(e + T * d for e, d in zip(est, rates))
        lam_t = effectiveness_at(t, cfg.effectiveness)
        tau_applied = tuple(lam_t * x for x in tau)
        forces = forces_from_commands(thrust, *tau_applied, l=V["l"], d=V["d"])
        Omega = relative_rotor_speed(forces, k_f=V["k_f"])
        state = integrate(state, t, T, cfg.plant_substep, thrust, tau_applied, Omega, P)
    return out
