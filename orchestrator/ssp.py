"""SSP 1.0 packages: write a scenario's system as an ``.ssp``, and read an ``.ssp`` back as a Scenario.

Writer (:func:`export_ssp`, ``uavcosim export-ssp``): ``SystemStructure.ssd`` plus every
component's FMU under ``resources/<instance>.fmu``. What is in the SSD:

* ``version="1.0"`` and the literal prefixes ``ssd:``/``ssc:``/``ssv:``/``osp:`` (libcosim and
  Ecos look the elements up by prefixed name, not by namespace);
* one ``ssd:Component`` per instance with a ``ssd:Connector`` for every variable that is
  connected or given a value (kind = FMI causality, ``ssc:Real unit=...`` where the unit is
  known, ``ssc:Integer`` ...), and one inline ``ssv:ParameterSet`` per component, all named
  :data:`PARAMETER_SET` (Ecos applies sets only by one name shared by all components, given at
  ``init(parameter_set=...)``);
* ``ssd:Connections``; ``ssd:Units`` for every unit used (base-unit exponents from the FMUs);
* ``ssd:DefaultExperiment`` start/stop with the OSP annotation
  ``osp:FixedStepAlgorithm baseStepSize`` (libcosim crashes without a base step) and
  ``osp:StepSizeHint`` on multi-rate components.

Faults do not exist in SSP: each scenario fault on a connection becomes an instance of our
FaultBlock FMU (bare name ``FaultBlock``, resolved in the FMU directory like any built
component; the orchestrator never imports ``uavcosim_fmus``) spliced into that connection.
FaultBlock is y = k(t)·u + b(t) over up to four events, so ``gain`` and ``bias`` faults (window or
schedule) are exported; other types are refused with a message. Note that under Jacobi coupling
the spliced block is one more feedthrough stage: one more macro step of delay on that signal.

What the SSD does not carry: the coupling algorithm (external engines step Jacobi-style; a read-back
scenario defaults to Gauss-Seidel like a scenario file), record/metrics/plots, role names (the SSD
uses FMU variable names), ``tolerance`` and ``divergence_bound``.

Reader (:func:`load_ssp` / :func:`parse_ssp`, used by ``uavcosim run``/``validate`` for ``*.ssp``):
parsed with ``xml.etree`` (fmpy's ``read_ssd`` validates against the SSP schema and does not read the
OSP annotations we need). The package is extracted once into a content-addressed directory under
the system temp dir. Parameters come from every ``ssd:ParameterBinding`` (inline or ``source=``
an ``.ssv`` file in the package), the macro step from ``osp:FixedStepAlgorithm`` (else
``DefaultExperiment`` has none: the scenario default 5 ms, with a warning), component steps from
``osp:StepSizeHint``. The result is an ordinary :class:`~uavcosim.scenario.Scenario`, which
:mod:`uavcosim.system` then checks against the FMUs as usual.
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET
from xml.sax.saxutils import quoteattr

from .errors import InputError
from .scenario import (
    DEFAULT_DIVERGENCE_BOUND,
    DEFAULT_STEP,
    ComponentSpec,
    Connection,
    FaultSpec,
    MetricsSpec,
    Problem,
    RecordSpec,
    Scenario,
    VarRef,
    errors_of,
    raise_if_errors,
    resolve_fmu_dir,
)

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
PARAMETER_SET = "initial"
FAULT_BLOCK = "FaultBlock"
FAULT_BLOCK_EVENTS = 4
FAULT_BLOCK_UNIT = "N.m"
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter")
XML_TYPES = ("Real", "Integer", "Boolean", "String")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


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
            return float(p.get("k", 1.0)), 0.0
        return 1.0, float(p.get("b", 0.0))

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


def _unit_of(v) -> str | None:
    if v.unit:
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) if dt is not None else None


def export_ssp(sc: Scenario, out: Path | str, fmu_dir: Path | str | None = None) -> ExportReport:
    """Write ``sc`` as an SSP 1.0 package at ``out`` (a ``.ssp`` zip). Raises InputError."""
    from .system import load_system, read_md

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
            fb_md = read_md(fb_path)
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
            unit = _unit_of(v) if v.type == "Real" else None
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
                unit = _unit_of(v) if v.type == "Real" else None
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


def _q(tag: str) -> str:
    p, local = tag.split(":")
    return f"{{{NS[p]}}}{local}"


def _extract(path: Path) -> Path:
    """Unpack the package into ``<tmp>/uavcosim-ssp/<sha256 of the file>/`` (reused if there)."""
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    root = Path(tempfile.gettempdir()) / "uavcosim-ssp" / digest
    if (root / SSD_NAME).is_file():
        return root
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{digest}.", dir=root.parent))
    try:
        with zipfile.ZipFile(path) as z:
            for n in z.namelist():
                target = (tmp / n).resolve()
                if not str(target).startswith(str(tmp.resolve())):
                    raise InputError(f"{path}: archive member '{n}' points outside the package")
            z.extractall(tmp)
        try:
            os.replace(tmp, root)
        except OSError:  # extracted concurrently by another process
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return root


def _parse_value(el: ET.Element, where: str, problems: list[Problem]) -> Any:
    for t in XML_TYPES + ("Enumeration",):
        v = el.find(_q(f"ssv:{t}"))
        if v is None:
            continue
        raw = v.get("value")
        if raw is None:
            problems.append(Problem("error", f"{where}: ssv:{t} has no value"))
            return None
        try:
            if t == "Real":
                return float(raw)
            if t == "Integer":
                return int(raw)
            if t == "Boolean":
                if raw not in ("true", "false", "1", "0"):
                    raise ValueError(raw)
                return raw in ("true", "1")
            if t == "String":
                return raw
            problems.append(Problem("error", f"{where}: Enumeration parameters are not supported"))
            return None
        except ValueError:
            problems.append(Problem("error", f"{where}: cannot read {t} value {raw!r}"))
            return None
    problems.append(Problem("error", f"{where}: expected ssv:Real, ssv:Integer, ssv:Boolean or ssv:String"))
    return None


def _parameter_sets(binding: ET.Element, root: Path, where: str, problems: list[Problem]) -> list[ET.Element]:
    src = binding.get("source")
    if src:
        if src.startswith("#") or "://" in src:
            problems.append(Problem("error", f"{where}: ParameterBinding source {src!r}: only files inside the package are supported"))
            return []
        f = root / src
        if not f.is_file():
            problems.append(Problem("error", f"{where}: ParameterBinding source '{src}' is not in the package"))
            return []
        try:
            tree = ET.parse(f).getroot()
        except ET.ParseError as exc:
            problems.append(Problem("error", f"{where}: {src}: not well-formed XML: {exc}"))
            return []
        return [tree] if tree.tag == _q("ssv:ParameterSet") else tree.findall(_q("ssv:ParameterSet"))
    vals = binding.find(_q("ssd:ParameterValues"))
    return [] if vals is None else vals.findall(_q("ssv:ParameterSet"))


def _osp(el: ET.Element, tag: str) -> ET.Element | None:
    anns = el.find(_q("ssd:Annotations"))
    if anns is None:
        return None
    for a in anns.findall(_q("ssc:Annotation")):
        found = a.find(f".//{_q(tag)}")
        if found is not None:
            return found
    return None


def _float_attr(el: ET.Element, name: str, where: str, problems: list[Problem]) -> float | None:
    raw = el.get(name)
    if raw is None:
        return None
    try:
        v = float(raw)
    except ValueError:
        problems.append(Problem("error", f"{where}: {name}={raw!r} is not a number"))
        return None
    if not math.isfinite(v):
        problems.append(Problem("error", f"{where}: {name}={raw!r} is not finite"))
        return None
    return v


def parse_ssp(path: Path | str) -> tuple[Scenario | None, list[Problem]]:
    """Read an SSP 1.0 package into a Scenario; return (scenario or None, problems)."""
    path = Path(path).resolve()
    problems: list[Problem] = []
    if not path.is_file():
        raise InputError(f"{path}: SSP file does not exist")
    if not zipfile.is_zipfile(path):
        raise InputError(f"{path}: not an SSP package (an SSP is a ZIP archive with {SSD_NAME})")
    with zipfile.ZipFile(path) as z:
        if SSD_NAME not in z.namelist():
            raise InputError(f"{path}: not an SSP package: the archive has no {SSD_NAME}")
    root = _extract(path)
    where = f"{path}: {SSD_NAME}"
    try:
        ssd = ET.parse(root / SSD_NAME).getroot()
    except ET.ParseError as exc:
        raise InputError(f"{where}: not well-formed XML: {exc}") from None
    if ssd.tag != _q("ssd:SystemStructureDescription"):
        raise InputError(f"{where}: the root element is {ssd.tag}, expected ssd:SystemStructureDescription")
    if ssd.get("version") not in ("1.0", None):
        problems.append(Problem("warning", f"{where}: SSD version {ssd.get('version')!r}; read as SSP 1.0"))
    system = ssd.find(_q("ssd:System"))
    if system is None:
        raise InputError(f"{where}: no ssd:System element")
    name = system.get("name") or ssd.get("name") or path.stem

    t0, tf, h = 0.0, None, None
    de = ssd.find(_q("ssd:DefaultExperiment"))
    if de is not None:
        t0 = _float_attr(de, "startTime", f"{where}: DefaultExperiment", problems) or 0.0
        tf = _float_attr(de, "stopTime", f"{where}: DefaultExperiment", problems)
        algo = _osp(de, "osp:FixedStepAlgorithm")
        if algo is not None:
            h = _float_attr(algo, "baseStepSize", f"{where}: osp:FixedStepAlgorithm", problems)
    if tf is None:
        problems.append(Problem("error", f"{where}: ssd:DefaultExperiment has no stopTime; the scenario needs a stop time"))
    if h is None:
        h = DEFAULT_STEP
        problems.append(Problem("warning", f"{where}: no osp:FixedStepAlgorithm baseStepSize in DefaultExperiment; using the default macro step {h:g} s"))
    elif not h > 0:
        problems.append(Problem("error", f"{where}: baseStepSize must be > 0, got {h:g}"))

    elements = system.find(_q("ssd:Elements"))
    components: dict[str, ComponentSpec] = {}
    for el in [] if elements is None else list(elements):
        cname = el.get("name") or ""
        cw = f"{where}: Component '{cname}'"
        if el.tag == _q("ssd:System"):
            problems.append(Problem("error", f"{where}: nested system '{cname}': only flat systems are supported"))
            continue
        if el.tag != _q("ssd:Component"):
            problems.append(Problem("error", f"{where}: element {el.tag.split('}')[-1]} '{cname}' is not supported (only ssd:Component)"))
            continue
        if not cname or "." in cname:
            problems.append(Problem("error", f"{cw}: instance names must be non-empty and contain no '.'"))
            continue
        if cname in components:
            problems.append(Problem("error", f"{cw}: defined twice"))
            continue
        ctype = el.get("type", FMU_TYPE)
        if ctype != FMU_TYPE:
            problems.append(Problem("error", f"{cw}: type '{ctype}' is not supported (only {FMU_TYPE})"))
            continue
        src = el.get("source") or ""
        if "://" in src:
            problems.append(Problem("error", f"{cw}: source '{src}': only FMUs inside the package are supported"))
            continue
        fmu = (root / src).resolve()
        if not fmu.is_file():
            problems.append(Problem("error", f"{cw}: source '{src}' is not in the package"))
            continue
        params: dict[str, Any] = {}
        set_names: set[str] = set()
        bindings = el.find(_q("ssd:ParameterBindings"))
        for b in [] if bindings is None else bindings.findall(_q("ssd:ParameterBinding")):
            prefix = b.get("prefix") or ""
            for ps in _parameter_sets(b, root, cw, problems):
                set_names.add(ps.get("name") or "")
                plist = ps.find(_q("ssv:Parameters"))
                for p in [] if plist is None else plist.findall(_q("ssv:Parameter")):
                    pname = p.get("name") or ""
                    if prefix and pname.startswith(prefix):
                        pname = pname[len(prefix):]
                    value = _parse_value(p, f"{cw}: parameter '{pname}'", problems)
                    if value is not None:
                        params[pname] = value
        if len(set_names) > 1:
            problems.append(Problem("warning", f"{cw}: several parameter sets ({', '.join(sorted(set_names))}); all are applied, in file order"))
        step = None
        hint = _osp(el, "osp:StepSizeHint")
        if hint is not None:
            step = _float_attr(hint, "value", f"{cw}: osp:StepSizeHint", problems)
        components[cname] = ComponentSpec(
            name=cname, fmu=src, fmu_path=fmu, builtin=None, parameters=params, step=step, source=path,
        )
    if not components:
        problems.append(Problem("error", f"{where}: the system has no components"))

    connections: list[Connection] = []
    conns = system.find(_q("ssd:Connections"))
    for i, c in enumerate([] if conns is None else conns.findall(_q("ssd:Connection"))):
        a, av, b, bv = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        if not a or not b:
            problems.append(Problem("error", f"{where}: connection {i} ({av} -> {bv}) uses a system-level connector; only component-to-component connections are supported"))
            continue
        if not av or not bv:
            problems.append(Problem("error", f"{where}: connection {i} lacks startConnector/endConnector"))
            continue
        if c.find(_q("ssc:LinearTransformation")) is not None or c.find(_q("ssc:BooleanMappingTransformation")) is not None:
            problems.append(Problem("error", f"{where}: connection {i} ({a}.{av} -> {b}.{bv}) has a transformation; not supported"))
            continue
        for comp in (a, b):
            if comp not in components:
                problems.append(Problem("error", f"{where}: connection {i} names unknown component '{comp}'"))
        src, dst = VarRef(a, av), VarRef(b, bv)
        connections.append(Connection(src, dst, i, f"{src} -> {dst}"))

    if errors_of(problems) or tf is None:
        return None, problems
    sc = Scenario(
        path=path, name=name, description=system.get("description") or "", start_time=t0, stop_time=tf, step=h,
        coupling="gauss-seidel", order=None, divergence_bound=DEFAULT_DIVERGENCE_BOUND, tolerance=None,
        components=components, connections=connections, faults=[], record=RecordSpec(), metrics=MetricsSpec(),
        plots=[], files=[path], provenance={},
    )
    return sc, problems


def load_ssp(path: Path | str) -> Scenario:
    """:func:`parse_ssp`, raising InputError listing every error."""
    sc, problems = parse_ssp(path)
    raise_if_errors(problems, f"{path}: invalid SSP")
    assert sc is not None
    return sc
