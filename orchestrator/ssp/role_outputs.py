"""Metrics and plots for a run of an SSP package: SSP 1.0 has no place for them, but where the
package's components fit the paper's roles (their FMUs' interfaces, checked as ``uavcosim check``
does, with their own variable names), the run computes what a scenario file of the same system
would: Eq 43 rate fitness and rate errors, position tracking, final estimates, and the figures.
What it cannot compute for want of a role it says, as a warning (docs/external-tools.md, SSP).
"""
from __future__ import annotations

from typing import Any

from ..problems import Problem

ROLES = ("trajectory", "position_controller", "attitude_controller", "plant")
_INTERFACE_KINDS = {"missing", "causality", "type", "mapping"}  # a role fits when none of these is an error
RATE_WINDOW = (15.0, 25.0)  # the paper's Eq 43 window (scenarios/paper/base.toml), used when the run covers it


def _fits(fmu: str, role: str) -> bool:
    from ..fmi.model_description import read_model_description
    from ..roles import check_fmu_against_role

    try:
        md = read_model_description(fmu)
    except Exception:  # an unreadable FMU is reported by the scenario's own checks
        return False
    return not any(p.severity == "error" and p.kind in _INTERFACE_KINDS for p in check_fmu_against_role(md, role))


def role_components(doc: dict) -> dict[str, str]:
    """role -> the first component (in the package's order) whose FMU fits it."""
    found: dict[str, str] = {}
    for name, comp in (doc.get("components") or {}).items():
        for role in ROLES:
            if role not in found and isinstance(comp, dict) and comp.get("fmu") and _fits(str(comp["fmu"]), role):
                found[role] = name
                break
    return found


def add_role_outputs(doc: dict, where: str) -> list[Problem]:
    """Put ``metrics`` and ``plots`` into the package's document from the roles its components fit;
    returns a warning that says what was made and what was skipped (and why)."""
    roles = role_components(doc)
    t, pos, att, plant = (roles.get(r) for r in ROLES)
    stop = float((doc.get("simulation") or {}).get("stop_time") or 0.0)
    metrics: dict[str, Any] = {"fitness": [], "tracking": [], "final": []}
    plots: list[dict] = []
    made, skipped = [], []
    axes = "xyz"
    if att and plant:
        pairs = {a: [f"{att}.{a}_ref", f"{plant}.{a}"] for a in "pqr"}
        fit = {"name": "rate_fitness", "pairs": pairs}
        if stop >= RATE_WINDOW[1]:
            fit["window"] = list(RATE_WINDOW)
        metrics["fitness"].append(fit)
        metrics["tracking"].append({"name": "rate_error", "pairs": pairs})
        plots.append({"title": "Body rates vs desired", "file": "rates.png", "panels": [list(p) for p in pairs.values()]})
        made.append("rate_fitness, rate_error, rates.png")
    else:
        skipped.append("rate fitness and errors (need an attitude_controller and a plant)")
    if t and plant:
        pairs = {a: [f"{t}.{a}_ref", f"{plant}.{a}"] for a in axes}
        metrics["tracking"].append({"name": "position_error", "pairs": pairs})
        plots.append({"title": "Positions", "file": "positions.png", "panels": [list(p) for p in pairs.values()]})
        made.append("position_error, positions.png")
    else:
        skipped.append("position tracking (needs a trajectory and a plant)")
    if att:
        from ..fmi.model_description import read_model_description

        names = {v.name for v in read_model_description(str(doc["components"][att]["fmu"])).modelVariables}
        est = [f"{p}_{k}" for p in ("I_R", "k_r", "delta") for k in ("hat", "eff") if f"{p}_{k}" in names]
        if est:
            metrics["final"] += [f"{att}.{e}" for e in est]
            plots.append({"title": "Parameter estimates", "file": "estimates.png",
                          "panels": [[f"{att}.{e}" for e in est if e.startswith(p)] for p in ("I_R", "k_r", "delta")
                                     if any(e.startswith(p) for e in est)]})
            made.append("final estimates, estimates.png")
        else:
            skipped.append("estimates (the attitude controller has none)")
    if plant:
        metrics["final"] += [f"{plant}.{a}" for a in axes]
    metrics = {k: v for k, v in metrics.items() if v}
    if metrics:
        doc["metrics"] = metrics
    if plots:
        doc["plots"] = plots
    fit = "; ".join(f"{r} = '{c}'" for r, c in roles.items()) or "none"
    text = (f"{where}: SSP 1.0 has no place for metrics or plots; from the roles its components fit ({fit}): "
            f"{'; '.join(made) if made else 'nothing'}")
    if skipped:
        text += f"; skipped: {'; '.join(skipped)}"
    return [Problem("warning", text)]
