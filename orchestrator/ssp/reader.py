"""Read an SSP 1.0 package into a scenario document (then validated like a TOML file's).

Parsed with ``xml.etree`` (fmpy's ``read_ssd`` validates against the SSP schema and does not read
the tool annotations we need). The package is extracted once into a content-addressed directory
under the system temp dir. Nothing the reader meets is dropped without a word: every element of
the SSD is applied, or refused with an error naming it and the file, or (display-only geometry,
tool annotations we do not read) named in a warning. Applied:

* the ``DefaultExperiment`` (start, stop), the macro step from ``osp:FixedStepAlgorithm
  baseStepSize``, else OpenModelica's ``oms:FixedStepMaster stepSize`` on the root system, else
  the scenario default 5 ms (with a warning); component steps from ``osp:StepSizeHint``;
* parameter bindings of the root system and of every component (bindings.py: sets, prefix,
  mappings, transformations, units); a system's bindings override its components' (SSP 1.0);
* each component's ``Connectors``, checked against its FMU (name, kind = causality, type, unit);
* connections, whose connectors' units must agree (we convert no signal), unless the connection
  says ``suppressUnitConversion``.

Refused: sub-systems, system-level connectors, signal dictionaries, connection transformations,
non-FMU or model-exchange components.
"""
from __future__ import annotations

import hashlib
import math
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from ..errors import InputError
from ..model import DEFAULT_STEP
from ..problems import Problem, errors_of
from .bindings import UnitDef, binding_values, convert, unit_defs
from .common import FMU_TYPE, OMS_ANNOTATION, OSP_ANNOTATION, SSD_NAME, XML_TYPES, q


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


def _local(el: ET.Element) -> str:
    return el.tag.split("}")[-1]


_DISPLAY = ("ElementGeometry", "ConnectorGeometry", "SystemGeometry", "GraphicalElements", "ConnectionGeometry")


class _Reading:
    """What one read collects: problems, the annotations read, the display-only elements met."""

    def __init__(self, where: str):
        self.where = where
        self.problems: list[Problem] = []
        self.read_annotations: set[int] = set()
        self.display: dict[str, int] = {}

    def error(self, text: str) -> None:
        self.problems.append(Problem("error", text))

    def children(self, el: ET.Element, allowed: tuple[str, ...], what: str) -> None:
        """Refuse any child element this reader does not handle; count display-only ones."""
        for c in el:
            name = _local(c)
            if name in _DISPLAY:
                self.display[name] = self.display.get(name, 0) + 1
            elif name not in allowed:
                self.error(f"{self.where}: {what}: element {name} is not supported")

    def annotation(self, el: ET.Element, ann_type: str, tag: str) -> ET.Element | None:
        """``tag`` inside an ``ssc:Annotation`` of ``type`` under ``el``; marks that annotation read."""
        anns = el.find(q("ssd:Annotations"))
        for a in [] if anns is None else anns.findall(q("ssc:Annotation")):
            found = a.find(f".//{q(tag)}") if a.get("type") == ann_type else None
            if found is not None:
                self.read_annotations.add(id(a))
                return found
        return None

    def finish(self, ssd: ET.Element) -> None:
        """Warnings: the tool annotations not read, the display-only elements."""
        unread: dict[str, list[str]] = {}
        for holder in ssd.iter():
            anns = holder.find(q("ssd:Annotations")) if holder.tag != q("ssc:Annotation") else None
            for a in [] if anns is None else anns.findall(q("ssc:Annotation")):
                if id(a) not in self.read_annotations:
                    what = ", ".join(sorted({_local(c) for c in a.iter() if c is not a and _local(c) != "Annotations"})) or "empty"
                    unread.setdefault(a.get("type") or "(no type)", []).append(
                        f"{_local(holder)} '{holder.get('name')}' ({what})" if holder.get("name") else f"{_local(holder)} ({what})")
        for t, places in unread.items():
            shown = "; ".join(places[:3]) + (f"; and {len(places) - 3} more" if len(places) > 3 else "")
            self.problems.append(Problem("warning", f"{self.where}: tool annotation '{t}' not read (its settings do not "
                                                    f"apply here): {shown}"))
        if self.display:
            shown = ", ".join(f"{n} x{c}" for n, c in self.display.items())
            self.problems.append(Problem("warning", f"{self.where}: display-only elements, nothing to simulate: {shown}"))


def read_ssp(path: Path | str) -> tuple[dict | None, list[Problem]]:
    """Read an SSP 1.0 package as a scenario document; return (document or None, problems).

    The document has ``name``, ``description``, ``[simulation]`` (start, stop, step),
    ``[components.NAME]`` (``fmu`` = the extracted FMU's absolute path, ``parameters``, ``step``)
    and ``connections``; the coupling is the scenario default (Gauss-Seidel)."""
    path = Path(path).resolve()
    ssd, root = _open_package(path)
    r = _Reading(f"{path}: {SSD_NAME}")
    if ssd.get("version") not in ("1.0", None):
        r.problems.append(Problem("warning", f"{r.where}: SSD version {ssd.get('version')!r}; read as SSP 1.0"))
    r.children(ssd, ("System", "Enumerations", "Units", "DefaultExperiment", "Annotations"), "SystemStructureDescription")
    system = ssd.find(q("ssd:System"))
    if system is None:
        raise InputError(f"{r.where}: no ssd:System element")
    r.children(system, ("Connectors", "ParameterBindings", "Elements", "Connections", "Annotations"), f"System '{system.get('name')}'")
    for sc in system.findall(f"{q('ssd:Connectors')}/{q('ssd:Connector')}"):
        r.error(f"{r.where}: System '{system.get('name')}': system-level connector '{sc.get('name')}' is not supported "
                "(only component connectors; expose the component's variable directly)")
    ssd_units = unit_defs(ssd.find(q("ssd:Units")), r.where, r.problems)
    simulation = _experiment(ssd, system, r)
    components, mds = _components(system, root, ssd_units, r)
    _apply_system_bindings(system, root, components, mds, ssd_units, r)
    connections = _connections(system, components, mds, r)
    r.finish(ssd)
    if errors_of(r.problems) or "stop_time" not in simulation:
        return None, r.problems
    doc = {"name": system.get("name") or ssd.get("name") or path.stem, "description": system.get("description") or "",
           "simulation": simulation, "components": components, "connections": connections}
    return doc, r.problems


def _open_package(path: Path) -> tuple[ET.Element, Path]:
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
    if ssd.tag != q("ssd:SystemStructureDescription"):
        raise InputError(f"{where}: the root element is {ssd.tag}, expected ssd:SystemStructureDescription")
    return ssd, root


def _experiment(ssd: ET.Element, system: ET.Element, r: _Reading) -> dict[str, float]:
    t0, tf, h = 0.0, None, None
    de = ssd.find(q("ssd:DefaultExperiment"))
    where = r.where
    if de is not None:
        t0 = _float_attr(de, "startTime", f"{where}: DefaultExperiment", r.problems) or 0.0
        tf = _float_attr(de, "stopTime", f"{where}: DefaultExperiment", r.problems)
        algo = r.annotation(de, OSP_ANNOTATION, "osp:FixedStepAlgorithm")
        if algo is not None:
            h = _float_attr(algo, "baseStepSize", f"{where}: osp:FixedStepAlgorithm", r.problems)
    master = r.annotation(system, OMS_ANNOTATION, "oms:FixedStepMaster")
    h_oms = _float_attr(master, "stepSize", f"{where}: oms:FixedStepMaster", r.problems) if master is not None else None
    if h is None:
        h = h_oms
    elif h_oms is not None and h_oms != h:
        r.problems.append(Problem("warning", f"{where}: oms:FixedStepMaster stepSize {h_oms:g} s differs from "
                                             f"osp:FixedStepAlgorithm baseStepSize {h:g} s; using {h:g} s"))
    if tf is None:
        r.error(f"{where}: ssd:DefaultExperiment has no stopTime; the scenario needs a stop time")
    if h is None:
        h = DEFAULT_STEP
        r.problems.append(Problem("warning", f"{where}: no osp:FixedStepAlgorithm baseStepSize in DefaultExperiment and no "
                                             f"oms:FixedStepMaster stepSize on the system; using the default macro step {h:g} s"))
    elif not h > 0:
        r.error(f"{where}: the macro step must be > 0, got {h:g}")
    out = {"start_time": t0, "step": h}
    if tf is not None:
        out["stop_time"] = tf
    tol = _float_attr(master, "relativeTolerance", f"{where}: oms:FixedStepMaster", r.problems) if master is not None else None
    if tol is not None:
        out["tolerance"] = tol  # what the FMUs get at fmi2SetupExperiment, as in OMSimulator
    return out


def _components(system: ET.Element, root: Path, ssd_units: dict[str, UnitDef], r: _Reading) -> tuple[dict[str, dict], dict]:
    """The components (as scenario tables, with their own bindings applied) and their model descriptions."""
    elements = system.find(q("ssd:Elements"))
    components: dict[str, dict] = {}
    mds: dict[str, Any] = {}
    for el in [] if elements is None else list(elements):
        cname = el.get("name") or ""
        cw = f"{r.where}: Component '{cname}'"
        if el.tag == q("ssd:System"):
            r.error(f"{r.where}: sub-system '{cname}': only flat systems are supported")
        elif el.tag != q("ssd:Component"):
            r.error(f"{r.where}: element {_local(el)} '{cname}' is not supported (only ssd:Component)")
        elif not cname or "." in cname:
            r.error(f"{cw}: instance names must be non-empty and contain no '.'")
        elif cname in components:
            r.error(f"{cw}: defined twice")
        else:
            found = _component(el, root, cw, r)
            if found is not None:
                components[cname], mds[cname] = found
                _check_connectors(el, mds[cname], ssd_units, cw, r)
                values = binding_values(el, root, cw, r.problems)
                _apply(values, cname, components[cname], mds[cname], ssd_units, cw, r)
    if not components:
        r.error(f"{r.where}: the system has no components")
    return components, mds


def _component(el: ET.Element, root: Path, cw: str, r: _Reading) -> tuple[dict, Any] | None:
    from ..fmi.model_description import read_model_description

    r.children(el, ("Connectors", "ParameterBindings", "Annotations"), cw.removeprefix(f"{r.where}: "))
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        r.error(f"{cw}: type '{ctype}' is not supported (only {FMU_TYPE})")
        return None
    if el.get("implementation", "any") not in ("any", "CoSimulation"):
        r.error(f"{cw}: implementation '{el.get('implementation')}' is not supported (co-simulation FMUs only)")
        return None
    src = el.get("source") or ""
    if "://" in src:
        r.error(f"{cw}: source '{src}': only FMUs inside the package are supported")
        return None
    fmu = (root / src).resolve()
    if not fmu.is_file():
        r.error(f"{cw}: source '{src}' is not in the package")
        return None
    try:
        md = read_model_description(str(fmu))
    except Exception as exc:  # noqa: BLE001 -- any unreadable FMU becomes a message naming it
        r.error(f"{cw}: source '{src}': cannot read its modelDescription.xml: {exc}")
        return None
    comp: dict[str, Any] = {"fmu": str(fmu), "parameters": {}}
    hint = r.annotation(el, OSP_ANNOTATION, "osp:StepSizeHint")
    step = _float_attr(hint, "value", f"{cw}: osp:StepSizeHint", r.problems) if hint is not None else None
    if step is not None:
        comp["step"] = step
    return comp, md


def _variables(md) -> dict[str, Any]:
    return {v.name: v for v in md.modelVariables}


def _fmu_units(md, ssd_units: dict[str, UnitDef]) -> dict[str, UnitDef]:
    """Unit definitions for an FMU's variables: the FMU's own, else the SSD's."""
    out = dict(ssd_units)
    for u in md.unitDefinitions or []:
        bu = u.baseUnit
        if bu is not None:
            out[u.name] = UnitDef(tuple(int(getattr(bu, b, 0) or 0) for b in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")),
                                  float(getattr(bu, "factor", 1.0) or 1.0), float(getattr(bu, "offset", 0.0) or 0.0))
    return out


def _check_connectors(el: ET.Element, md, ssd_units: dict, cw: str, r: _Reading) -> None:
    """A component's connectors declare its FMU's interface: each must match the FMU variable."""
    from ..fmi.model_description import unit_of

    variables = _variables(md)
    conns = el.find(q("ssd:Connectors"))
    for c in [] if conns is None else conns.findall(q("ssd:Connector")):
        name, kind = c.get("name") or "", c.get("kind")
        v = variables.get(name)
        cwn = f"{cw}: Connector '{name}'"
        r.children(c, ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary", "Annotations"), cwn.removeprefix(f"{r.where}: "))
        if v is None:
            r.error(f"{cwn}: its FMU has no variable of that name")
            continue
        if kind and kind != v.causality:
            r.error(f"{cwn}: kind '{kind}' but the FMU variable's causality is '{v.causality}'")
        typed = next((t for t in c if _local(t) in XML_TYPES + ("Enumeration", "Binary")), None)
        if typed is not None and _local(typed) != v.type:
            r.error(f"{cwn}: declared ssc:{_local(typed)} but the FMU variable is {v.type}")
        unit = typed.get("unit") if typed is not None else None
        if unit and unit_of(v) and unit != unit_of(v):
            r.error(f"{cwn}: unit '{unit}' but the FMU variable's unit is '{unit_of(v)}' (a connector with another unit "
                    "asks for a conversion we do not make)")


def _apply(values, cname: str, comp: dict, md, ssd_units: dict, where: str, r: _Reading, *, unknown: list | None = None) -> None:
    """Bound values (names = FMU variables of ``cname``) into the component's parameters, in order."""
    from ..fmi.model_description import unit_of

    variables = _variables(md)
    units = _fmu_units(md, ssd_units)
    missing = [] if unknown is None else unknown
    for bv in values:
        v = variables.get(bv.name)
        if v is None:
            missing.append(bv.name)
            continue
        value = convert(bv, f"{cname}.{bv.name}", unit_of(v), units, r.problems)
        if value is not None:
            comp["parameters"][bv.name] = value
    if unknown is None and missing:
        _warn_unmatched(missing, where, r)


def _warn_unmatched(names: list[str], where: str, r: _Reading) -> None:
    shown = ", ".join(repr(n) for n in names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    r.problems.append(Problem("warning", f"{where}: {len(names)} bound parameter name(s) match no variable and are "
                                         f"ignored, as SSP 1.0 says: {shown}"))


def _apply_system_bindings(system: ET.Element, root: Path, components: dict, mds: dict, ssd_units: dict, r: _Reading) -> None:
    """The root system's bindings: names are ``component.variable``; they override the components' own."""
    sw = f"{r.where}: System '{system.get('name')}'"
    by_comp: dict[str, list] = {}
    unknown: list[str] = []
    for bv in binding_values(system, root, sw, r.problems):
        cname, _, var = bv.name.partition(".")
        if cname in components and var:
            bv.name = var
            by_comp.setdefault(cname, []).append(bv)
        else:
            unknown.append(bv.name)
    for cname, values in by_comp.items():
        missing: list[str] = []
        _apply(values, cname, components[cname], mds[cname], ssd_units, sw, r, unknown=missing)
        unknown += [f"{cname}.{m}" for m in missing]
    if unknown:
        _warn_unmatched(unknown, sw, r)


def _connections(system: ET.Element, components: dict, mds: dict, r: _Reading) -> list[str]:
    from ..fmi.model_description import unit_of

    connections: list[str] = []
    conns = system.find(q("ssd:Connections"))
    where = r.where
    for i, c in enumerate([] if conns is None else conns.findall(q("ssd:Connection"))):
        a, av, b, bv = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        label = f"connection {i + 1} ({a}.{av} -> {b}.{bv})"
        r.children(c, ("Annotations",), label)
        if not a or not b:
            r.error(f"{where}: connection {i + 1} ({av} -> {bv}) uses a system-level connector; only component-to-component connections are supported")
            continue
        if not av or not bv:
            r.error(f"{where}: connection {i + 1} lacks startConnector/endConnector")
            continue
        for t in ("LinearTransformation", "BooleanMappingTransformation", "IntegerMappingTransformation", "EnumerationMappingTransformation"):
            if c.find(q(f"ssc:{t}")) is not None:
                r.error(f"{where}: {label} has a {t}; transformations on connections are not supported")
        if a not in components or b not in components:
            for comp in (a, b):
                if comp not in components:
                    r.error(f"{where}: {label} names unknown component '{comp}'")
            continue
        va, vb = _variables(mds[a]).get(av), _variables(mds[b]).get(bv)
        ua, ub = (unit_of(v) if v is not None else None for v in (va, vb))
        if ua and ub and ua != ub and c.get("suppressUnitConversion") not in ("true", "1"):
            r.error(f"{where}: {label} connects '{ua}' to '{ub}': SSP asks for a unit conversion there, which we do not "
                    "make (give both the same unit, or set suppressUnitConversion=\"true\")")
        connections.append(f"{a}.{av} -> {b}.{bv}")
    return connections
