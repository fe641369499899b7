"""Write a scenario's system as an SSP 1.0 package (see :mod:`uavcosim.ssp` for what is carried over)."""
from __future__ import annotations

import os
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET
from xml.sax.saxutils import quoteattr

from ..errors import InputError
from ..fmi.model_description import read_model_description, unit_of
from ..model import FAULT_TYPES, FaultSpec, Scenario, resolve_fmu_dir
from .common import (
    _ZIP_DATE,
    CONNECTOR_KINDS,
    FAULT_BLOCK,
    FAULT_BLOCK_EVENTS,
    FAULT_BLOCK_UNIT,
    FMU_TYPE,
    NS,
    OSP_ANNOTATION,
    PARAMETER_SET,
    SSD_NAME,
    XML_TYPES,
)


# --------------------------------------------------------------------------------------------
# faults -> FaultBlock parameters


def fault_block_parameters(f: FaultSpec, where: str) -> dict[str, Any]:
    """FaultBlock parameters (k0, b0, n_events, t_i, k_i, b_i) equivalent to a gain/bias fault."""
    if f.type not in ("gain", "bias"):
        raise InputError(
            f"{where}: fault '{f.name}' is of type '{f.type}'; the FaultBlock FMU can represent only 'gain' and "
            f"'bias' faults (y = k u + b with a schedule), so this scenario cannot be exported as an SSP"
        )
    params = dict(f.params)

    def value(active: bool, p: dict) -> tuple[float, float]:
        if not active:
            return 1.0, 0.0
        if f.type == "gain":
            return float(p.get("k", FAULT_TYPES["gain"]["k"])), 0.0
        return 1.0, float(p.get("b", FAULT_TYPES["bias"]["b"]))

    events: list[tuple[float, tuple[float, float]]] = []
    if f.events:
        initial = value(False, params)
        for e in f.events:
            params.update(e.params)
            events.append((float(e.time), value(e.active, params)))
    else:
        initial = value(f.start is None, params)
        if f.start is not None:
            events.append((float(f.start), value(True, params)))
        if f.end is not None:
            events.append((float(f.end), value(False, params)))
    if len(events) > FAULT_BLOCK_EVENTS:
        raise InputError(f"{where}: fault '{f.name}' has {len(events)} events; the FaultBlock FMU takes at most {FAULT_BLOCK_EVENTS}")
    out: dict[str, Any] = {"n_events": len(events), "k0": initial[0], "b0": initial[1]}
    for i, (t, (k, b)) in enumerate(events, 1):
        out.update({f"t{i}": t, f"k{i}": k, f"b{i}": b})
    return out


def _instance_name(base: str, taken: set[str]) -> str:
    name = "fault_" + (re.sub(r"[^A-Za-z0-9_]+", "_", base).strip("_") or "block")
    candidate, n = name, 2
    while candidate in taken:
        candidate, n = f"{name}_{n}", n + 1
    taken.add(candidate)
    return candidate


# --------------------------------------------------------------------------------------------
# writer


@dataclass
class _Comp:
    name: str
    fmu: Path
    md: Any
    values: dict[str, Any]  # FMU variable name -> value
    step: float | None  # own step if it differs from the macro step
    connectors: dict[str, None] = field(default_factory=dict)  # ordered set of FMU variable names


@dataclass
class ExportReport:
    path: Path
    components: list[str]
    fault_blocks: dict[str, str]  # fault-block instance -> fault name
    connections: int


def _fmt_real(v: float) -> str:
    return repr(float(v))


def _xml_value(vtype: str, value: Any) -> str:
    if vtype == "Real":
        return _fmt_real(value)
    if vtype == "Integer":
        return str(int(value))
    if vtype == "Boolean":
        return "true" if value else "false"
    return str(value)


def _md_vars(md) -> dict[str, Any]:
    return {v.name: v for v in md.modelVariables}


def export_ssp(sc: Scenario, out: Path | str, fmu_dir: Path | str | None = None) -> ExportReport:
    """Write ``sc`` as an SSP 1.0 package at ``out`` (a ``.ssp`` zip). Raises InputError."""
    from ..system import load_system

    out = Path(out)
    if out.suffix != ".ssp":
        raise InputError(f"{out}: the output file must end in .ssp")
    system = load_system(sc, fmu_dir)
    h = sc.step

    comps: dict[str, _Comp] = {}
    for name, cm in system.components.items():
        values = {}
        for role, value in cm.spec.start_values().items():
            v = cm.lookup(role)
            values[v.name] = value
        comps[name] = _Comp(name, cm.path, cm.md, values, cm.step if cm.ratio > 1 else None)

    # faults: group by the connection they sit on, keep declaration order
    links: list[tuple[str, str, str, str]] = []  # (src comp, src var, dst comp, dst var), FMU names
    faults_on: dict[int, list[FaultSpec]] = {}
    for f in sc.faults:
        cd, vd = system.var(f.dst)
        conn = next(c for c in sc.connections if c.dst.component == cd.name and system.var(c.dst)[1] is vd)
        faults_on.setdefault(conn.index, []).append(f)
    fb_path = Path(resolve_fmu_dir(fmu_dir)) / f"{FAULT_BLOCK}.fmu"
    fb_md = None
    taken = set(comps)
    fault_blocks: dict[str, str] = {}
    for c in sc.connections:
        cs, vs = system.var(c.src)
        cd, vd = system.var(c.dst)
        chain = faults_on.get(c.index, [])
        if not chain:
            links.append((cs.name, vs.name, cd.name, vd.name))
            continue
        if fb_md is None:
            if not fb_path.is_file():
                raise InputError(f"{fb_path}: the FaultBlock FMU is needed to export faults; run `uavcosim build` (or pass --fmu-dir)")
            fb_md = read_model_description(fb_path)
        unit = vd.unit or vs.unit
        prev = (cs.name, vs.name)
        for f in chain:
            where = sc.where("faults", f.index)
            params = fault_block_parameters(f, where)  # refuses types it cannot represent
            if unit is not None and unit != FAULT_BLOCK_UNIT:
                raise InputError(f"{where}: fault '{f.name}' sits on a signal in '{unit}'; the FaultBlock FMU is declared in "
                                 f"'{FAULT_BLOCK_UNIT}' (torques), so the SSP would connect mismatched units")
            if vd.type != "Real":
                raise InputError(f"{where}: faults act on Real signals; '{f.dst}' is {vd.type}")
            inst = _instance_name(f.name, taken)
            fault_blocks[inst] = f.name
            # the block runs at the consumer's rate, like the orchestrator's fault on that connection
            comps[inst] = _Comp(inst, fb_path, fb_md, params, comps[cd.name].step)
            links.append((prev[0], prev[1], inst, "u"))
            prev = (inst, "y")
        links.append((prev[0], prev[1], cd.name, vd.name))

    for a, av, b, bv in links:
        comps[a].connectors[av] = None
        comps[b].connectors[bv] = None
    for comp in comps.values():
        for var in comp.values:
            comp.connectors[var] = None

    # units used, with base-unit exponents from the FMUs' UnitDefinitions
    unit_defs: dict[str, Any] = {}
    for comp in comps.values():
        for u in comp.md.unitDefinitions or []:
            unit_defs.setdefault(u.name, u)

    used_units: dict[str, None] = {}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    ns = " ".join(f'xmlns:{p}="{uri}"' for p, uri in NS.items())
    lines.append(f"<ssd:SystemStructureDescription {ns} name={quoteattr(sc.name)} version=\"1.0\" "
                 f"generationTool=\"uavcosim export-ssp\">")
    desc = f" description={quoteattr(sc.description)}" if sc.description else ""
    lines.append(f"  <ssd:System name={quoteattr(sc.name)}{desc}>")
    lines.append("    <ssd:Elements>")
    for comp in comps.values():
        mvars = _md_vars(comp.md)
        lines.append(f"      <ssd:Component name={quoteattr(comp.name)} type=\"{FMU_TYPE}\" source=\"resources/{comp.name}.fmu\">")
        lines.append("        <ssd:Connectors>")
        for var in comp.connectors:
            v = mvars[var]
            if v.causality not in CONNECTOR_KINDS:
                raise InputError(f"{sc.where('components', comp.name)}: '{var}' has causality '{v.causality}'; an SSP connector "
                                 f"must be an input, output or parameter")
            if v.type not in XML_TYPES:
                raise InputError(f"{sc.where('components', comp.name)}: '{var}' is of type {v.type}; only Real, Integer, "
                                 f"Boolean and String connectors are exported")
            unit = unit_of(v) if v.type == "Real" else None
            uattr = ""
            if unit and unit in unit_defs:
                uattr = f" unit={quoteattr(unit)}"
                used_units[unit] = None
            lines.append(f"          <ssd:Connector name={quoteattr(var)} kind=\"{v.causality}\"><ssc:{v.type}{uattr}/></ssd:Connector>")
        lines.append("        </ssd:Connectors>")
        if comp.values:
            lines.append("        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>")
            lines.append(f"          <ssv:ParameterSet version=\"1.0\" name=\"{PARAMETER_SET}\"><ssv:Parameters>")
            for var, value in comp.values.items():
                v = mvars[var]
                unit = unit_of(v) if v.type == "Real" else None
                uattr = f" unit={quoteattr(unit)}" if unit and unit in unit_defs else ""
                lines.append(f"            <ssv:Parameter name={quoteattr(var)}><ssv:{v.type} value={quoteattr(_xml_value(v.type, value))}{uattr}/></ssv:Parameter>")
            lines.append("          </ssv:Parameters></ssv:ParameterSet>")
            lines.append("        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
        if comp.step is not None:
            lines.append(f"        <ssd:Annotations><ssc:Annotation type=\"{OSP_ANNOTATION}\"><osp:StepSizeHint value=\"{_fmt_real(comp.step)}\"/>"
                         "</ssc:Annotation></ssd:Annotations>")
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    lines.append("    <ssd:Connections>")
    for a, av, b, bv in links:
        lines.append(f"      <ssd:Connection startElement={quoteattr(a)} startConnector={quoteattr(av)} "
                     f"endElement={quoteattr(b)} endConnector={quoteattr(bv)}/>")
    lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    if used_units:
        lines.append("  <ssd:Units>")
        for name in used_units:
            bu = unit_defs[name].baseUnit
            attrs = ""
            if bu is not None:
                for b in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                    e = getattr(bu, b, 0) or 0
                    if e:
                        attrs += f' {b}="{int(e)}"'
                if getattr(bu, "factor", 1.0) not in (None, 1.0):
                    attrs += f' factor="{_fmt_real(bu.factor)}"'
                if getattr(bu, "offset", 0.0) not in (None, 0.0):
                    attrs += f' offset="{_fmt_real(bu.offset)}"'
            lines.append(f"    <ssc:Unit name={quoteattr(name)}><ssc:BaseUnit{attrs}/></ssc:Unit>")
        lines.append("  </ssd:Units>")
    lines.append(f"  <ssd:DefaultExperiment startTime=\"{_fmt_real(sc.start_time)}\" stopTime=\"{_fmt_real(sc.stop_time)}\">")
    lines.append(f"    <ssd:Annotations><ssc:Annotation type=\"{OSP_ANNOTATION}\"><osp:Algorithm>"
                 f"<osp:FixedStepAlgorithm baseStepSize=\"{_fmt_real(h)}\"/></osp:Algorithm></ssc:Annotation></ssd:Annotations>")
    lines.append("  </ssd:DefaultExperiment>")
    lines.append("</ssd:SystemStructureDescription>")
    ssd = "\n".join(lines) + "\n"
    ET.fromstring(ssd.encode())  # well-formed, or a bug here

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    try:
        # fixed member dates: the same system gives the same bytes (and reuses one extraction in _extract)
        with zipfile.ZipFile(tmp, "w") as z:
            z.writestr(zipfile.ZipInfo(SSD_NAME, _ZIP_DATE), ssd, compress_type=zipfile.ZIP_DEFLATED)
            for comp in comps.values():
                z.writestr(zipfile.ZipInfo(f"resources/{comp.name}.fmu", _ZIP_DATE), comp.fmu.read_bytes(),
                           compress_type=zipfile.ZIP_STORED)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return ExportReport(out, list(comps), fault_blocks, len(links))


# --------------------------------------------------------------------------------------------
# reader
