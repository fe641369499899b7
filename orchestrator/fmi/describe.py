"""An FMU's interface as text (``uavcosim info``), from the one model-description reader."""
from __future__ import annotations

import textwrap
from pathlib import Path

from .model_description import output_feedthrough, read_model_description, unit_of


def describe(path: Path, show_all: bool = False) -> str:
    md = read_model_description(path)
    cs = md.coSimulation
    lines = [
        f"{path}",
        f"  model        {md.modelName}  (FMI {md.fmiVersion}, {md.generationTool or 'unknown tool'})",
        f"  guid         {md.guid}",
    ]
    if md.description:
        wrapped = textwrap.wrap(" ".join(md.description.split()), width=96)
        lines.append("  description  " + "\n               ".join(wrapped))
    flags = [
        f"modelIdentifier={cs.modelIdentifier}",
        f"canHandleVariableCommunicationStepSize={str(cs.canHandleVariableCommunicationStepSize).lower()}",
        f"canGetAndSetFMUstate={str(cs.canGetAndSetFMUstate).lower()}",
        f"needsExecutionTool={str(cs.needsExecutionTool).lower()}",
        f"canBeInstantiatedOnlyOncePerProcess={str(cs.canBeInstantiatedOnlyOncePerProcess).lower()}",
    ]
    if str(md.fmiVersion).startswith("3."):
        flags += [f"fixedInternalStepSize={cs.fixedInternalStepSize or 'none'}",
                  f"hasEventMode={str(cs.hasEventMode).lower()} (not used: instantiated with eventModeUsed=false)",
                  f"canReturnEarlyAfterIntermediateUpdate={str(cs.canReturnEarlyAfterIntermediateUpdate).lower()} "
                  "(not used: earlyReturnAllowed=false)"]
    lines.append("  co-sim       " + "\n               ".join(flags))
    de = md.defaultExperiment
    if de is not None:
        lines.append(f"  default exp. startTime={de.startTime} stopTime={de.stopTime} stepSize={de.stepSize} tolerance={de.tolerance}")
    else:
        lines.append("  default exp. none")
    ft, why = output_feedthrough(md)
    lines.append(f"  feedthrough  {'yes' if ft else 'no'} ({why})")
    shown = [v for v in md.modelVariables if show_all or v.causality in ("input", "output", "parameter", "calculatedParameter", "independent")]
    order = {"parameter": 0, "calculatedParameter": 1, "input": 2, "output": 3, "local": 4, "independent": 5}
    shown.sort(key=lambda v: (order.get(v.causality, 9), v.valueReference))
    header = ("name", "causality", "variability", "type", "unit", "start", "vr", "description")
    rows = [header]
    for v in shown:
        dims = getattr(v, "dimensions", None)  # FMI 3.0 arrays: Float64[3] (not addressable in scenarios)
        type_ = f"{v.type}[{','.join(str(d.start or '?') for d in dims)}]" if dims else (v.type or "")
        rows.append((v.name, v.causality or "", v.variability or "", type_, unit_of(v) or "", "" if v.start is None else str(v.start),
                     str(v.valueReference), (v.description or "")[:60]))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header) - 1)]
    lines.append(f"  variables    ({len(shown)} of {len(md.modelVariables)})")
    for r in rows:
        lines.append("    " + "  ".join(c.ljust(w) for c, w in zip(r[:-1], widths)) + "  " + r[-1])
    deps = []
    for u in md.outputs or []:
        if u.dependencies is None:
            deps.append(f"{u.variable.name}: (not declared: all inputs)")
        else:
            deps.append(f"{u.variable.name}: {', '.join(d.name for d in u.dependencies) or '(none)'}")
    if deps:
        lines.append("  output dependencies")
        lines += [f"    {d}" for d in deps]
    return "\n".join(lines)
