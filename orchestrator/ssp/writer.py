"""Write a scenario's system as an SSP 1.0 package (see :mod:`uavcosim.ssp` for what is carried over)."""
from __future__ import annotations

import os
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from ..engine.initial_values import consistent_inputs
from ..errors import InputError
from ..fmi.model_description import read_model_description, unit_of
from ..fmu_home import resolve_fmu_dir
from ..model import FAULT_TYPES, FaultSpec, Scenario
from .common import (
    _ZIP_DATE,
    CONNECTOR_KINDS,
    FAULT_BLOCK,
    FAULT_BLOCK_EVENTS,
    FAULT_BLOCK_UNIT,
    FMU_TYPE,
    NS,
    OMS_ANNOTATION,
    OSP_ANNOTATION,
    PARAMETER_SET,
    SSD_NAME,
    XML_TYPES,
    q,
)
from .engine_notes import ecos_mistimed, engine_notes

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
    notes: list[str] = field(default_factory=list)  # what the engines will do differently (engine_notes.py)
    ecos_mistimed: list[float] = field(default_factory=list)  # discontinuities Ecos' time puts on another step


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
    fmi3 = [cm for cm in system.components.values() if str(cm.md.fmiVersion).startswith("3.")]
    if fmi3:  # refused, not written: a package no SSP 1.0 importer we know could run
        cm = fmi3[0]
        raise InputError(f"{sc.where('components', cm.name, 'fmu')}: {cm.path.name} is an FMI 3.0 FMU; an SSP 1.0 package "
                         "describes FMI 2.0 components (its connector types have no Float32 or Int8..UInt64, and the importers "
                         "we export for, libcosim and Ecos, load FMI 2.0 only), so export-ssp does not include it. "
                         "Run the scenario itself with `uavcosim run`")
    # connected inputs start where our initialisation put them: an engine that propagates nothing
    # at initialisation then starts the same system state as ours (docs/external-tools.md)
    inputs = consistent_inputs(system)
    comps: dict[str, _Comp] = {}
    for name, cm in system.components.items():
        values = {cm.lookup(role).name: value for role, value in cm.spec.start_values().items()}
        values.update(inputs[name])
        comps[name] = _Comp(name, cm.path, cm.md, values, cm.step if cm.ratio > 1 else None)
    links, fault_blocks = _links(sc, system, comps, Path(resolve_fmu_dir(fmu_dir)) / f"{FAULT_BLOCK}.fmu")
    for a, av, b, bv in links:
        comps[a].connectors[av] = None
        comps[b].connectors[bv] = None
    for comp in comps.values():
        for var in comp.values:
            comp.connectors[var] = None
    ssd = _ssd(sc, comps, links)
    _write_package(out, ssd, comps)
    return ExportReport(out, list(comps), fault_blocks, len(links), engine_notes(sc, comps, fault_blocks),
                        ecos_mistimed(sc, comps, fault_blocks))


def _links(sc: Scenario, system, comps: dict[str, _Comp], fb_path: Path) -> tuple[list[tuple[str, str, str, str]], dict[str, str]]:
    """The SSD's connections (FMU names), with a FaultBlock instance spliced in for each fault;
    adds the blocks to ``comps``. Returns (links, fault-block instance -> fault name)."""
    faults_on: dict[int, list[FaultSpec]] = {}  # by the connection they sit on, in declaration order
    for f in sc.faults:
        cd, vd = system.var(f.dst)
        conn = next(c for c in sc.connections if c.dst.component == cd.name and system.var(c.dst)[1] is vd)
        faults_on.setdefault(conn.index, []).append(f)
    links: list[tuple[str, str, str, str]] = []
    fb_md = None
    taken = set(comps)
    fault_blocks: dict[str, str] = {}
    for c in sc.connections:
        cs, vs = system.var(c.src)
        cd, vd = system.var(c.dst)
        chain = faults_on.get(c.index, [])
        if chain and fb_md is None:
            if not fb_path.is_file():
                raise InputError(f"{fb_path}: the FaultBlock FMU is needed to export faults; run `uavcosim build` (or pass --fmu-dir)")
            fb_md = read_model_description(fb_path)
        prev = (cs.name, vs.name)
        for f in chain:
            where = sc.where("faults", f.index)
            params = fault_block_parameters(f, where)  # refuses types it cannot represent
            unit = vd.unit or vs.unit
            if unit is not None and unit != FAULT_BLOCK_UNIT:
                raise InputError(f"{where}: fault '{f.name}' sits on a signal in '{unit}'; the FaultBlock FMU is declared in "
                                 f"'{FAULT_BLOCK_UNIT}' (torques), so the SSP would connect mismatched units")
            if vd.type != "Real":
                raise InputError(f"{where}: faults act on Real signals; '{f.dst}' is {vd.type}")
            inst = _instance_name(f.name, taken)
            fault_blocks[inst] = f.name
            # the block runs at the consumer's rate, like the orchestrator's fault on that connection
            # its input starts like the consumer's (faults are not applied at initialisation)
            params["u"] = comps[cd.name].values[vd.name]
            comps[inst] = _Comp(inst, fb_path, fb_md, params, comps[cd.name].step)
            links.append((prev[0], prev[1], inst, "u"))
            prev = (inst, "y")
        links.append((prev[0], prev[1], cd.name, vd.name))
    return links, fault_blocks


def _el(parent: ET.Element | None, tag: str, **attrs: str) -> ET.Element:
    """An element ``ssd:Component`` etc. (attributes in the given order)."""
    el = ET.Element(q(tag), attrs) if parent is None else ET.SubElement(parent, q(tag), attrs)
    return el


def _ssd(sc: Scenario, comps: dict[str, _Comp], links) -> bytes:
    """SystemStructure.ssd: ElementTree with the literal ``ssd:``/``ssc:``/``ssv:``/``osp:``
    prefixes that libcosim and Ecos look elements up by."""
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    unit_defs: dict[str, Any] = {}  # units used, with base-unit exponents from the FMUs' UnitDefinitions
    for comp in comps.values():
        for u in comp.md.unitDefinitions or []:
            unit_defs.setdefault(u.name, u)
    used_units: dict[str, None] = {}
    root = _el(None, "ssd:SystemStructureDescription", name=sc.name, version="1.0", generationTool="uavcosim export-ssp")
    system = _el(root, "ssd:System", name=sc.name, **({"description": sc.description} if sc.description else {}))
    elements = _el(system, "ssd:Elements")
    for comp in comps.values():
        _component(sc, elements, comp, unit_defs, used_units)
    conns = _el(system, "ssd:Connections")
    for a, av, b, bv in links:
        _el(conns, "ssd:Connection", startElement=a, startConnector=av, endElement=b, endConnector=bv)
    # OMSimulator refuses a system without its master ("[NewSystem] internal error"): its fixed-step
    # master "oms-ma" at the macro step (and the scenario's tolerance, if it has one)
    sim_info = _el(_el(_el(_el(system, "ssd:Annotations"), "ssc:Annotation", type=OMS_ANNOTATION), "oms:Annotations"),
                   "oms:SimulationInformation")
    _el(sim_info, "oms:FixedStepMaster", description="oms-ma", stepSize=_fmt_real(sc.step),
        **({} if sc.tolerance is None else {"relativeTolerance": _fmt_real(sc.tolerance)}))
    if used_units:
        units = _el(root, "ssd:Units")
        for name in used_units:
            _unit(units, name, unit_defs[name].baseUnit)
    de = _el(root, "ssd:DefaultExperiment", startTime=_fmt_real(sc.start_time), stopTime=_fmt_real(sc.stop_time))
    ann = _el(_el(de, "ssd:Annotations"), "ssc:Annotation", type=OSP_ANNOTATION)
    _el(_el(ann, "osp:Algorithm"), "osp:FixedStepAlgorithm", baseStepSize=_fmt_real(sc.step))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _component(sc: Scenario, elements: ET.Element, comp: _Comp, unit_defs: dict, used_units: dict) -> None:
    mvars = _md_vars(comp.md)
    el = _el(elements, "ssd:Component", name=comp.name, type=FMU_TYPE, source=f"resources/{comp.name}.fmu")
    connectors = _el(el, "ssd:Connectors")
    for var in comp.connectors:
        v = mvars[var]
        if v.causality not in CONNECTOR_KINDS:
            raise InputError(f"{sc.where('components', comp.name)}: '{var}' has causality '{v.causality}'; an SSP connector "
                             f"must be an input, output or parameter")
        if v.type not in XML_TYPES:
            raise InputError(f"{sc.where('components', comp.name)}: '{var}' is of type {v.type}; only Real, Integer, "
                             f"Boolean and String connectors are exported")
        unit = _known_unit(v, unit_defs)
        if unit:
            used_units[unit] = None
        _el(_el(connectors, "ssd:Connector", name=var, kind=v.causality), f"ssc:{v.type}", **({"unit": unit} if unit else {}))
    if comp.values:
        binding = _el(_el(el, "ssd:ParameterBindings"), "ssd:ParameterBinding")
        pset = _el(_el(binding, "ssd:ParameterValues"), "ssv:ParameterSet", version="1.0", name=PARAMETER_SET)
        params = _el(pset, "ssv:Parameters")
        for var, value in comp.values.items():
            v = mvars[var]
            unit = _known_unit(v, unit_defs)
            _el(_el(params, "ssv:Parameter", name=var), f"ssv:{v.type}", value=_xml_value(v.type, value),
                **({"unit": unit} if unit else {}))
    if comp.step is not None:
        ann = _el(_el(el, "ssd:Annotations"), "ssc:Annotation", type=OSP_ANNOTATION)
        _el(ann, "osp:StepSizeHint", value=_fmt_real(comp.step))


def _known_unit(v, unit_defs: dict) -> str | None:
    """A Real variable's unit if the FMUs define it (an SSD unit needs its base units)."""
    unit = unit_of(v) if v.type == "Real" else None
    return unit if unit and unit in unit_defs else None


def _unit(units: ET.Element, name: str, bu) -> None:
    attrs: dict[str, str] = {}
    if bu is not None:
        for b in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
            e = getattr(bu, b, 0) or 0
            if e:
                attrs[b] = str(int(e))
        if getattr(bu, "factor", 1.0) not in (None, 1.0):
            attrs["factor"] = _fmt_real(bu.factor)
        if getattr(bu, "offset", 0.0) not in (None, 0.0):
            attrs["offset"] = _fmt_real(bu.offset)
    _el(_el(units, "ssc:Unit", name=name), "ssc:BaseUnit", **attrs)


def _write_package(out: Path, ssd: bytes, comps: dict[str, _Comp]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    try:
        # fixed member dates: the same system gives the same bytes (and reuses one extraction when read)
        with zipfile.ZipFile(tmp, "w") as z:
            z.writestr(zipfile.ZipInfo(SSD_NAME, _ZIP_DATE), ssd, compress_type=zipfile.ZIP_DEFLATED)
            for comp in comps.values():
                z.writestr(zipfile.ZipInfo(f"resources/{comp.name}.fmu", _ZIP_DATE), comp.fmu.read_bytes(),
                           compress_type=zipfile.ZIP_STORED)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
# --------------------------------------------------------------------------------------------
# reader
