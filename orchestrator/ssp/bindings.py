"""SSP 1.0 parameter bindings as the reader applies them: parameter sets (inline or ``.ssv``), the
binding's ``prefix``, ``.ssm`` parameter mappings with their transformations, and value units.

What the standard says (SystemStructureDescription.xsd, ``ParameterBinding``), and what we do:

* the prefix is prepended to every name of the set *before* mapping and name resolution;
* a mapping entry maps a (prefixed) source name to a target name, with an optional
  ``LinearTransformation`` (value * factor + offset), ``BooleanMappingTransformation`` or
  ``IntegerMappingTransformation`` (a value without a MapEntry is refused: the standard gives it
  no meaning); parameters no entry names keep their own name; an Enumeration transformation is
  refused (we read no Enumeration values);
* names that match no variable "are ignored" (the standard): the reader names them in a warning;
* later bindings of one element override earlier ones; bindings of a system override those of its
  components (see reader.py);
* a Real value's ``unit`` references a unit of the enclosing file's ``Units``: converted to the
  target variable's unit through both units' base-unit factor/offset (refused if either is not
  defined or their dimensions differ), unless the mapping entry says ``suppressUnitConversion``.

Everything else a binding may carry (another MIME type, ``sourceBase="component"``, a URL, a
Binary or Enumeration value) is refused with an error naming the element and file.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

from ..problems import Problem
from .common import q

SET_TYPE = "application/x-ssp-parameter-set"
MAPPING_TYPE = "application/x-ssp-parameter-mapping"
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class UnitDef:
    exponents: tuple[int, ...]
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class BoundValue:
    """One value a binding gives: ``name`` relative to the binding's element, after prefix and mapping."""

    name: str
    value: Any
    unit: str | None  # the value's unit (None: in the target's unit)
    units: dict[str, UnitDef]  # the unit definitions of the file the value came from
    origin: str  # file and parameter, for messages


def unit_defs(units_el: ET.Element | None, where: str, problems: list[Problem]) -> dict[str, UnitDef]:
    """``ssc:Unit`` definitions of a ``Units`` element: name -> base-unit exponents, factor, offset."""
    out: dict[str, UnitDef] = {}
    for u in [] if units_el is None else units_el.findall(q("ssc:Unit")):
        bu = u.find(q("ssc:BaseUnit"))
        name = u.get("name") or ""
        try:
            attrs = {} if bu is None else bu.attrib
            out[name] = UnitDef(tuple(int(attrs.get(b, 0)) for b in BASE_UNITS), float(attrs.get("factor", 1.0)),
                                float(attrs.get("offset", 0.0)))
        except ValueError:
            problems.append(Problem("error", f"{where}: ssc:Unit '{name}': its BaseUnit attributes are not numbers"))
    return out


def convert(bv: BoundValue, target: str, target_unit: str | None, target_units: dict[str, UnitDef],
            problems: list[Problem]) -> Any:
    """The value in the target variable's unit (None after an error)."""
    if bv.unit is None or target_unit is None or bv.unit == target_unit or not isinstance(bv.value, float):
        return bv.value
    src, dst = bv.units.get(bv.unit), target_units.get(target_unit)
    if src is None or dst is None:
        missing = bv.unit if src is None else target_unit
        problems.append(Problem("error", f"{bv.origin}: value in '{bv.unit}' for '{target}' (in '{target_unit}'): unit "
                                         f"'{missing}' has no ssc:Unit definition, so it cannot be converted (SSP 1.0: a "
                                         f"value's unit must reference a unit defined in its file)"))
        return None
    if src.exponents != dst.exponents:
        problems.append(Problem("error", f"{bv.origin}: value in '{bv.unit}' cannot be converted to '{target_unit}' of "
                                         f"'{target}': their base units differ"))
        return None
    return ((bv.value * src.factor + src.offset) - dst.offset) / dst.factor


def parse_value(el: ET.Element, where: str, problems: list[Problem]) -> tuple[Any, str | None]:
    """An ``ssv:Parameter``'s (value, unit); (None, None) after an error."""
    for t in ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary"):
        v = el.find(q(f"ssv:{t}"))
        if v is None:
            continue
        raw = v.get("value")
        if t in ("Enumeration", "Binary"):
            problems.append(Problem("error", f"{where}: ssv:{t} values are not supported (Real, Integer, Boolean, String)"))
            return None, None
        if raw is None:
            problems.append(Problem("error", f"{where}: ssv:{t} has no value"))
            return None, None
        try:
            if t == "Real":
                return float(raw), v.get("unit")
            if t == "Integer":
                return int(raw), None
            if t == "Boolean":
                if raw not in ("true", "false", "1", "0"):
                    raise ValueError(raw)
                return raw in ("true", "1"), None
            return raw, None
        except ValueError:
            problems.append(Problem("error", f"{where}: cannot read {t} value {raw!r}"))
            return None, None
    problems.append(Problem("error", f"{where}: expected ssv:Real, ssv:Integer, ssv:Boolean or ssv:String"))
    return None, None


def _load(root: Path, src: str, what: str, where: str, problems: list[Problem]) -> tuple[ET.Element | None, str]:
    if "://" in src or src.startswith("#"):
        problems.append(Problem("error", f"{where}: {what} source {src!r}: only files inside the package are supported"))
        return None, src
    f = root / src
    if not f.is_file():
        problems.append(Problem("error", f"{where}: {what} source '{src}' is not in the package"))
        return None, src
    try:
        return ET.parse(f).getroot(), src
    except ET.ParseError as exc:
        problems.append(Problem("error", f"{where}: {src}: not well-formed XML: {exc}"))
        return None, src


def _content(el: ET.Element, inline_tag: str, inline_parent: str | None, kind: str, default_type: str, root: Path,
             where: str, problems: list[Problem]) -> tuple[ET.Element | None, str]:
    """The set/mapping a binding element refers to: its ``source`` file, or inline; (element, file label)."""
    ew = f"{where}: {el.tag.split('}')[-1]}"
    if el.get("type", default_type) != default_type:
        problems.append(Problem("error", f"{ew}: type '{el.get('type')}' is not supported (only {default_type})"))
        return None, ""
    if el.get("sourceBase", "SSD") != "SSD":
        problems.append(Problem("error", f"{ew}: sourceBase='{el.get('sourceBase')}' (a file inside the component) is not supported"))
        return None, ""
    holder = el if inline_parent is None else el.find(q(inline_parent))
    inline = None if holder is None else holder.find(q(inline_tag))
    src = el.get("source")
    if src and inline is not None:
        problems.append(Problem("error", f"{ew}: both a source and inline content (the standard allows one)"))
        return None, ""
    if not src:
        return inline, where
    tree, label = _load(root, src, kind, where, problems)
    if tree is not None and tree.tag != q(inline_tag):
        problems.append(Problem("error", f"{where}: {src}: the root element is {tree.tag.split('}')[-1]}, expected {inline_tag}"))
        return None, label
    return tree, f"{where.split(': ')[0]}: {src}"


def _transform(entry: ET.Element, value: Any, where: str, problems: list[Problem]) -> Any:
    lin = entry.find(q("ssc:LinearTransformation"))
    if lin is not None:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            problems.append(Problem("error", f"{where}: LinearTransformation of a non-numeric value {value!r}"))
            return None
        return float(value) * float(lin.get("factor", 1.0)) + float(lin.get("offset", 0.0))
    for tag, cast in (("ssc:BooleanMappingTransformation", lambda s: s in ("true", "1")), ("ssc:IntegerMappingTransformation", int)):
        m = entry.find(q(tag))
        if m is not None:
            table = {cast(e.get("source")): cast(e.get("target")) for e in m.findall(q("ssc:MapEntry"))}
            if value not in table:
                problems.append(Problem("error", f"{where}: {tag.split(':')[1]} has no MapEntry for {value!r}"))
                return None
            return table[value]
    if entry.find(q("ssc:EnumerationMappingTransformation")) is not None:
        problems.append(Problem("error", f"{where}: EnumerationMappingTransformation is not supported (no Enumeration values)"))
        return None
    return value


def binding_values(holder: ET.Element, root: Path, where: str, problems: list[Problem]) -> list[BoundValue]:
    """Every value the ``ssd:ParameterBindings`` of ``holder`` (a system or component) give, in
    document order (later ones win), names relative to ``holder``."""
    out: list[BoundValue] = []
    bindings = holder.find(q("ssd:ParameterBindings"))
    for i, b in enumerate([] if bindings is None else bindings.findall(q("ssd:ParameterBinding"))):
        bw = f"{where}: ParameterBinding {i + 1}"
        pset, set_file = _content(b, "ssv:ParameterSet", "ssd:ParameterValues", "ParameterBinding", SET_TYPE, root, bw, problems)
        if pset is None:
            continue
        mapping_el = b.find(q("ssd:ParameterMapping"))
        entries: list[ET.Element] = []
        map_file = ""
        if mapping_el is not None:
            mapping, map_file = _content(mapping_el, "ssm:ParameterMapping", None, "ParameterMapping", MAPPING_TYPE, root, bw, problems)
            entries = [] if mapping is None else mapping.findall(q("ssm:MappingEntry"))
        units = unit_defs(pset.find(q("ssv:Units")), set_file, problems)
        prefix = b.get("prefix") or ""
        by_source: dict[str, list[ET.Element]] = {}
        for e in entries:
            by_source.setdefault(e.get("source") or "", []).append(e)
        used: set[str] = set()
        plist = pset.find(q("ssv:Parameters"))
        for p in [] if plist is None else plist.findall(q("ssv:Parameter")):
            name = prefix + (p.get("name") or "")
            pw = f"{set_file}: parameter '{p.get('name')}'"
            value, unit = parse_value(p, pw, problems)
            if value is None:
                continue
            for e in by_source.get(name) or [None]:
                if e is None:
                    out.append(BoundValue(name, value, unit, units, pw))
                    continue
                used.add(name)
                ew = f"{map_file}: MappingEntry {name!r} -> {e.get('target')!r}"
                v = _transform(e, value, ew, problems)
                if v is not None:
                    suppress = e.get("suppressUnitConversion") in ("true", "1")
                    out.append(BoundValue(e.get("target") or "", v, None if suppress else unit, units, ew))
        idle = [s for s in by_source if s not in used]
        if idle:
            n = sum(len(by_source[s]) for s in idle)
            shown = ", ".join(repr(s) for s in idle[:3]) + (" ..." if len(idle) > 3 else "")
            problems.append(Problem("warning", f"{map_file}: {n} MappingEntry element(s) name a source no parameter of "
                                               f"the set has ({shown}); they map nothing"))
    return out
