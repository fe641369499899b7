"""Read an SSP 1.0 package into a scenario document (then validated like a TOML file's).

Parsed with ``xml.etree`` (fmpy's ``read_ssd`` validates against the SSP schema and does not read
the OSP annotations we need). The package is extracted once into a content-addressed directory
under the system temp dir. Parameters come from every ``ssd:ParameterBinding`` (inline or
``source=`` an ``.ssv`` file in the package), the macro step from ``osp:FixedStepAlgorithm``
(else the scenario default 5 ms, with a warning), component steps from ``osp:StepSizeHint``.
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
from .common import FMU_TYPE, SSD_NAME, XML_TYPES, q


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
        v = el.find(q(f"ssv:{t}"))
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
        return [tree] if tree.tag == q("ssv:ParameterSet") else tree.findall(q("ssv:ParameterSet"))
    vals = binding.find(q("ssd:ParameterValues"))
    return [] if vals is None else vals.findall(q("ssv:ParameterSet"))


def _osp(el: ET.Element, tag: str) -> ET.Element | None:
    anns = el.find(q("ssd:Annotations"))
    if anns is None:
        return None
    for a in anns.findall(q("ssc:Annotation")):
        found = a.find(f".//{q(tag)}")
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


def read_ssp(path: Path | str) -> tuple[dict | None, list[Problem]]:
    """Read an SSP 1.0 package as a scenario document; return (document or None, problems).

    The document has ``name``, ``description``, ``[simulation]`` (start, stop, step),
    ``[components.NAME]`` (``fmu`` = the extracted FMU's absolute path, ``parameters``, ``step``)
    and ``connections``; the coupling is the scenario default (Gauss-Seidel)."""
    path = Path(path).resolve()
    problems: list[Problem] = []
    ssd, root = _open_package(path)
    where = f"{path}: {SSD_NAME}"
    if ssd.get("version") not in ("1.0", None):
        problems.append(Problem("warning", f"{where}: SSD version {ssd.get('version')!r}; read as SSP 1.0"))
    system = ssd.find(q("ssd:System"))
    if system is None:
        raise InputError(f"{where}: no ssd:System element")
    simulation = _experiment(ssd, where, problems)
    components = _components(system, root, where, problems)
    connections = _connections(system, components, where, problems)
    if errors_of(problems) or "stop_time" not in simulation:
        return None, problems
    doc = {"name": system.get("name") or ssd.get("name") or path.stem, "description": system.get("description") or "",
           "simulation": simulation, "components": components, "connections": connections}
    return doc, problems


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


def _experiment(ssd: ET.Element, where: str, problems: list[Problem]) -> dict[str, float]:
    t0, tf, h = 0.0, None, None
    de = ssd.find(q("ssd:DefaultExperiment"))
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
    out = {"start_time": t0, "step": h}
    if tf is not None:
        out["stop_time"] = tf
    return out


def _components(system: ET.Element, root: Path, where: str, problems: list[Problem]) -> dict[str, dict]:
    elements = system.find(q("ssd:Elements"))
    components: dict[str, dict] = {}
    for el in [] if elements is None else list(elements):
        cname = el.get("name") or ""
        cw = f"{where}: Component '{cname}'"
        if el.tag == q("ssd:System"):
            problems.append(Problem("error", f"{where}: nested system '{cname}': only flat systems are supported"))
        elif el.tag != q("ssd:Component"):
            problems.append(Problem("error", f"{where}: element {el.tag.split('}')[-1]} '{cname}' is not supported (only ssd:Component)"))
        elif not cname or "." in cname:
            problems.append(Problem("error", f"{cw}: instance names must be non-empty and contain no '.'"))
        elif cname in components:
            problems.append(Problem("error", f"{cw}: defined twice"))
        else:
            comp = _component(el, root, cw, problems)
            if comp is not None:
                components[cname] = comp
    if not components:
        problems.append(Problem("error", f"{where}: the system has no components"))
    return components


def _component(el: ET.Element, root: Path, cw: str, problems: list[Problem]) -> dict | None:
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        problems.append(Problem("error", f"{cw}: type '{ctype}' is not supported (only {FMU_TYPE})"))
        return None
    src = el.get("source") or ""
    if "://" in src:
        problems.append(Problem("error", f"{cw}: source '{src}': only FMUs inside the package are supported"))
        return None
    fmu = (root / src).resolve()
    if not fmu.is_file():
        problems.append(Problem("error", f"{cw}: source '{src}' is not in the package"))
        return None
    comp: dict[str, Any] = {"fmu": str(fmu), "parameters": _parameters(el, root, cw, problems)}
    hint = _osp(el, "osp:StepSizeHint")
    step = _float_attr(hint, "value", f"{cw}: osp:StepSizeHint", problems) if hint is not None else None
    if step is not None:
        comp["step"] = step
    return comp


def _parameters(el: ET.Element, root: Path, cw: str, problems: list[Problem]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    set_names: set[str] = set()
    bindings = el.find(q("ssd:ParameterBindings"))
    for b in [] if bindings is None else bindings.findall(q("ssd:ParameterBinding")):
        prefix = b.get("prefix") or ""
        for ps in _parameter_sets(b, root, cw, problems):
            set_names.add(ps.get("name") or "")
            plist = ps.find(q("ssv:Parameters"))
            for p in [] if plist is None else plist.findall(q("ssv:Parameter")):
                pname = p.get("name") or ""
                if prefix and pname.startswith(prefix):
                    pname = pname[len(prefix):]
                value = _parse_value(p, f"{cw}: parameter '{pname}'", problems)
                if value is not None:
                    params[pname] = value
    if len(set_names) > 1:
        problems.append(Problem("warning", f"{cw}: several parameter sets ({', '.join(sorted(set_names))}); all are applied, in file order"))
    return params


def _connections(system: ET.Element, components: dict, where: str, problems: list[Problem]) -> list[str]:
    connections: list[str] = []
    conns = system.find(q("ssd:Connections"))
    for i, c in enumerate([] if conns is None else conns.findall(q("ssd:Connection"))):
        a, av, b, bv = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        if not a or not b:
            problems.append(Problem("error", f"{where}: connection {i} ({av} -> {bv}) uses a system-level connector; only component-to-component connections are supported"))
            continue
        if not av or not bv:
            problems.append(Problem("error", f"{where}: connection {i} lacks startConnector/endConnector"))
            continue
        if c.find(q("ssc:LinearTransformation")) is not None or c.find(q("ssc:BooleanMappingTransformation")) is not None:
            problems.append(Problem("error", f"{where}: connection {i} ({a}.{av} -> {b}.{bv}) has a transformation; not supported"))
            continue
        for comp in (a, b):
            if comp not in components:
                problems.append(Problem("error", f"{where}: connection {i} names unknown component '{comp}'"))
        connections.append(f"{a}.{av} -> {b}.{bv}")
    return connections
