"""The interface of an FMU, read from its modelDescription.xml: the rows of docs/interfaces.md and
each FMU's own ``documentation/index.html``, which adds a plot of a reference run of that FMU.

Build-time only (fmpy, numpy, matplotlib); never bundled into an FMU.
"""
from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from pathlib import Path

COLUMNS = ("name", "causality", "variability", "type", "unit", "start", "range", "description")


def range_text(v) -> str:
    """A variable's min/max as the interface tables show it ("> 0" for the smallest positive min)."""
    low, high = v.min, v.max
    if low is None and high is None:
        return ""
    if high is None:
        return "> 0" if float(low) == math.nextafter(0.0, 1.0) else f">= {low}"
    if low is None:
        return f"<= {high}"
    return f"{low}..{high}"


def variable_rows(md) -> list[list[str]]:
    """One row of COLUMNS per model variable, in value-reference order."""
    return [[v.name, v.causality, v.variability, v.type, v.unit or "", "" if v.start is None else str(v.start),
             range_text(v), v.description or ""] for v in md.modelVariables]


def feedthrough(md) -> dict[str, list[str]]:
    """Inputs (joined, or "all inputs") -> the outputs that depend on exactly those."""
    groups: dict[str, list[str]] = {}
    for u in md.outputs:
        if u.dependencies is None:
            key = "all inputs"
        elif u.dependencies:
            key = ", ".join(d.name for d in u.dependencies)
        else:
            continue
        groups.setdefault(key, []).append(u.variable.name)
    return groups


def summary(md) -> tuple[str, str]:
    """(the component's description without the runtime note, the default-experiment line)."""
    description = (md.description or "").split(" Runtime requirement:")[0].strip()
    de, cs = md.defaultExperiment, md.coSimulation
    return description, (f"Default step {de.stepSize} s (start {de.startTime}, stop {de.stopTime}); variable "
                         f"communication step: {str(cs.canHandleVariableCommunicationStepSize).lower()}.")


# ---------------------------------------------------------------------------- reference runs
@dataclass(frozen=True)
class ReferenceRun:
    """A short standalone run of one FMU with constant inputs, plotted in its documentation."""

    stop: float
    inputs: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    plot: tuple = ()  # outputs to plot (all outputs when empty)


REFERENCE_RUNS = {
    "QuadrotorPlant": ReferenceRun(2.0, {"thrust": 0.63, "tau_p": 1e-6, "tau_r": 1e-6}, plot=("z", "vz", "phi", "p", "r")),
    "ReferenceTrajectory": ReferenceRun(30.0, plot=("x_ref", "y_ref", "z_ref", "vz_ref")),
    "PositionPD": ReferenceRun(1.0, {"x_ref": 1.0, "z_ref": 1.0}, plot=("thrust", "theta_ref")),
    "AttitudeCAS": ReferenceRun(2.0, {"phi_ref": 0.05, "p": 0.01, "Omega": 1.0},
                                plot=("tau_p", "p_ref", "k_r_hat", "delta_hat")),
    "AttitudeNAS": ReferenceRun(2.0, {"phi_ref": 0.05, "p": 0.01, "Omega": 1.0},
                                plot=("tau_p", "p_ref", "k_r_eff", "delta_eff")),
    "FaultBlock": ReferenceRun(3.0, {"u": 1.0}, {"n_events": 2, "t1": 1.0, "k1": 0.5, "t2": 2.0, "b2": 0.1}, plot=("y",)),
    # a roll torque that drives rotors 1 and 4 past cmd_max: the clip costs thrust and torque
    "MotorMixer": ReferenceRun(0.5, {"thrust": 1.0, "tau_p": 0.02},
                               plot=("cmd1", "cmd2", "thrust_out", "tau_p_out", "saturated")),
    # |x| beyond the 1.5 m geofence from the first step; the run goes on (stop_on_crash = 0)
    "FlightSafety": ReferenceRun(0.5, {"x": 1.6, "z_true": 0.5}, {"stop_on_crash": 0},
                                 plot=("crash_flag", "motor_enable", "fence_margin")),
    # hovering at 1 m, level, with a constant pitch rate and forward speed: noise, bias, flow term
    "MamboSensors": ReferenceRun(1.0, {"z": 1.0, "vx": 0.5, "q": 0.2, "acc_z": 9.8},
                                 plot=("gyro_q", "accel_z", "sonar_alt", "pressure", "flow_vx")),
    # the bias-only readings of a level hover at 1 m, the estimate starting 0.2 m low (inside the
    # sonar gate of 0.3 m): it settles at 1 m
    "StateEstimator": ReferenceRun(1.0, {"gyro_p": -0.0095, "gyro_q": 0.0075, "gyro_r": -0.0015, "accel_x": 0.09,
                                         "accel_y": 0.06, "accel_z": 9.8 * 0.99454 - 0.337, "sonar_alt": 1.0},
                                   {"z0": 0.8}, plot=("z", "vz", "alt_update")),
    "StatePassThrough": ReferenceRun(1.0, {"z_true": 1.0, "vx_true": 0.5}, plot=("z", "vx")),
}
DEFAULT_RUN = ReferenceRun(1.0)


def reference_plot(fmu: Path, identifier: str, md, out_png: Path) -> ReferenceRun:
    """Simulate ``fmu`` alone (fmpy) as REFERENCE_RUNS says and save a plot of its outputs."""
    import fmpy
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = REFERENCE_RUNS.get(identifier, DEFAULT_RUN)
    step = float(md.defaultExperiment.stepSize)
    names = list(run.plot) or [v.name for v in md.modelVariables if v.causality == "output"]
    held = {v.name: float(run.inputs.get(v.name, v.start or 0.0)) for v in md.modelVariables if v.causality == "input"}
    inputs = None
    if held:  # every input, so that fmpy does not warn about the unlisted ones
        inputs = np.array([(0.0, *held.values()), (run.stop, *held.values())],
                          dtype=[("time", float)] + [(n, float) for n in held])
    result = fmpy.simulate_fmu(str(fmu), stop_time=run.stop, step_size=step, output_interval=step,
                               start_values=dict(run.parameters), input=inputs, output=names)
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.6 * len(names) + 0.6), sharex=True, squeeze=False)
    units = {v.name: v.unit or "" for v in md.modelVariables}
    for ax, name in zip(axes[:, 0], names):
        ax.plot(result["time"], result[name], lw=1.2)
        ax.set_ylabel(f"{name}\n[{units[name]}]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{identifier}: reference run", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=80)
    plt.close(fig)
    return run


def _run_text(run: ReferenceRun, step: str) -> str:
    held = ", ".join(f"{k} = {v!r}" for k, v in run.inputs.items()) or "none (all inputs at their start values)"
    params = ", ".join(f"{k} = {v!r}" for k, v in run.parameters.items()) or "their defaults"
    return (f"Reference run: this FMU alone through fmpy, 0 to {run.stop:g} s at its default step {step} s; "
            f"inputs held constant: {held}; parameters: {params}.")


def index_html(identifier: str, md, run: ReferenceRun, plot_name: str) -> str:
    """documentation/index.html of one FMU."""
    e = html.escape
    description, experiment = summary(md)
    runtime = (md.description or "").partition(" Runtime requirement:")[2].strip()
    rows = "\n".join("<tr>" + "".join(f"<td>{'<code>' + e(c) + '</code>' if i == 0 else e(c)}</td>"
                                      for i, c in enumerate(row)) + "</tr>" for row in variable_rows(md))
    groups = feedthrough(md)
    ft = ("<ul>" + "".join(f"<li>{e(', '.join(outs))} &larr; {e(ins)}</li>" for ins, outs in groups.items())
          + "</ul>") if groups else "<p>none</p>"
    cs = md.coSimulation
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(identifier)}</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;font-size:90%}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}
th{{background:#eee}}</style></head><body>
<h1>{e(identifier)}</h1>
<p>{e(description)}</p>
<p><b>Runtime requirement:</b> {e(runtime)}</p>
<p>{e(experiment)} FMI 2.0 Co-Simulation; canGetAndSetFMUstate: {str(cs.canGetAndSetFMUstate).lower()},
canSerializeFMUstate: {str(cs.canSerializeFMUstate).lower()}. The linux64 binary's source is under
<code>sources/</code> (<code>sources/BUILD.txt</code> says how to rebuild it).</p>
<h2>Variables</h2>
<table><tr>{''.join(f'<th>{c}</th>' for c in COLUMNS)}</tr>
{rows}
</table>
<p>Range: the model description's min/max, checked at initialisation ("&gt; 0" is min = the smallest positive double).</p>
<h2>Outputs with direct feedthrough</h2>
<p>After <code>doStep(t_k, h)</code> these outputs are functions of these inputs at t_k:</p>
{ft}
<h2>Reference run</h2>
<p>{e(_run_text(run, md.defaultExperiment.stepSize))}</p>
<p><img src="{e(plot_name)}" alt="outputs of the reference run"></p>
<p><small>Generated by uavcosim_fmus.build from this FMU's modelDescription.xml and a run of this FMU.</small></p>
</body></html>
"""
