"""What an exported system does differently in the SSP engines we export for, said at export time.

With the inputs' start values in the package and FMUs that answer in Initialization Mode, libcosim,
Ecos and OMSimulator run an exported system to our Jacobi trajectory (docs/external-tools.md). What
they still cannot match is a feature one of them lacks; each note names the consequence a user of
that engine will see:

* all three step Jacobi-style (OMSimulator's ``oms-ma`` too): a Gauss-Seidel scenario's run is not
  theirs;
* a spliced FaultBlock is one more feedthrough stage under Jacobi;
* OMSimulator reads no ``osp:StepSizeHint``: a multi-rate component steps at the macro step there;
* a component that ends the run with fmi2Discard (FlightSafety's crash stop): Ecos ignores the
  status and steps on, libcosim reports a failed step, OMSimulator and ours stop there;
* Ecos and OMSimulator accumulate time in floating point (t += h; OMSimulator's master
  ``tNext = time + stepSize``): a discontinuity on the time grid (a FaultBlock event, a trajectory
  step) takes effect one macro step early or late there wherever that sum is not t0 + k h;
  :func:`ecos_mistimed` finds those times by doing the same sum (libcosim counts integer
  nanoseconds, ours the step index).
"""
from __future__ import annotations

from typing import Any

AXES = ("x", "y", "z", "psi")  # ReferenceTrajectory's moves: {axis}_move_start/_size/_duration
EVENT_TOLERANCE = 1e-9  # x h: FaultBlock's (and our orchestrator's) event tolerance



def _parameter(comp, name: str) -> Any:
    """A component's value of ``name``: exported, else its FMU's start."""
    if name in comp.values:
        return comp.values[name]
    v = next((v for v in comp.md.modelVariables if v.name == name), None)
    return None if v is None else v.start


def engine_notes(sc, comps: dict, fault_blocks: dict[str, str]) -> list[str]:
    """One line per difference the engines will show for this system (empty: none known)."""
    notes: list[str] = []
    if sc.coupling != "jacobi":
        notes.append(f"the scenario couples {sc.coupling}; libcosim, Ecos and OMSimulator step Jacobi-style (every "
                     "feedthrough stage one macro step later), so their trajectory is that of `uavcosim run OUT.ssp "
                     "--coupling jacobi`, not of this scenario's own run")
    if fault_blocks:
        notes.append(f"{len(fault_blocks)} fault(s) exported as FaultBlock instances: under Jacobi coupling (the engines') each "
                     "is one more feedthrough stage, so the faulted signal arrives one macro step later than with the "
                     "scenario's own fault")
    multi = [c.name for c in comps.values() if c.step is not None]
    if multi:
        notes.append(f"OMSimulator reads no osp:StepSizeHint: {', '.join(multi)} step(s) every macro step ({sc.step:g} s) "
                     "there instead of at their own step (libcosim and Ecos honour it)")
    stopping = [c.name for c in comps.values() if _parameter(c, "stop_on_crash") not in (None, 0, "0")]
    if stopping:
        notes.append(f"{', '.join(stopping)} end(s) the run on a crash flag (fmi2Discard): ours and OMSimulator stop "
                     "there, libcosim reports a failed step, Ecos ignores it and steps on with the motors cut")
    late = ecos_mistimed(sc, comps, fault_blocks)
    if late:
        notes.append(f"Ecos and OMSimulator accumulate time (t += h): the discontinuities at {', '.join(f'{t:g}' for t in late)} "
                     "s (fault events, trajectory steps on the time grid) take effect one macro step off there; libcosim "
                     "and ours keep t0 + k h (put such times between grid points, e.g. t - h/2, to agree everywhere)")
    return notes


def _past(limit: float, inclusive: bool = False):
    return (lambda t: t >= limit) if inclusive else (lambda t: t > limit)


def _first_step(times, after) -> int | None:
    return next((k for k, t in enumerate(times) if after(t)), None)


def ecos_mistimed(sc, comps: dict, fault_blocks: dict[str, str]) -> list[float]:
    """Times of the system's discontinuities that Ecos' accumulated time puts on another macro step
    than t_k = t0 + k h does: FaultBlock events (effective at the first t_k >= t_e - 1e-9 h) and
    ReferenceTrajectory steps (duration 0: the reference moves once t_k + h > start)."""
    h, t0, n = sc.step, sc.start_time, sc.n_steps
    ours = [t0 + k * h for k in range(n + 1)]
    ecos, t = [], t0
    for _ in range(n + 1):
        ecos.append(t)
        t += h
    out: set[float] = set()
    for inst in fault_blocks:
        p = comps[inst].values
        for i in range(1, int(p.get("n_events", 0)) + 1):
            te = float(p[f"t{i}"])
            fires = _past(te - EVENT_TOLERANCE * h, inclusive=True)
            if _first_step(ours, fires) != _first_step(ecos, fires):
                out.add(te)
    for c in comps.values():
        for a in AXES:
            start, size, dur = (_parameter(c, f"{a}_move_{k}") for k in ("start", "size", "duration"))
            if start is None or float(size or 0.0) == 0.0 or float(dur or 0.0) > 0.0:
                continue
            past = _past(float(start))  # ours steps to t_{k+1} exactly, Ecos to its t_k + h
            if _first_step(ours[1:], past) != _first_step([tk + h for tk in ecos], past):
                out.add(float(start))
    return sorted(out)
