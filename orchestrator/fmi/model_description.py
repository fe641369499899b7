"""The one model-description reader and its policy.

Policy (one for every command: ``run``, ``validate``, ``info``, ``check``, SSP export):

* refused (InputError): not an FMU archive (a ZIP with ``modelDescription.xml``) or extracted
  FMU directory; XML that fmpy cannot read; not FMI 2.0 or 3.0; no Co-Simulation interface;
* read, with findings: departures from the standard that do not stop us from using the FMU
  (schema details, units without UnitDefinitions, Integer variables declared continuous, ...:
  common in exported FMUs). :func:`standard_findings` lists them (fmpy's validator);
  ``uavcosim check`` reports them as warnings, nothing refuses an FMU for them.

So ``info`` and ``check`` never disagree about whether an FMU is readable.
"""
from __future__ import annotations

import time
import zipfile
from collections import OrderedDict
from pathlib import Path

from ..errors import InputError
from ..interrupts import Interrupted

# Parsed model descriptions by file identity: a campaign checks every point against the same FMUs,
# and a sandbox runs hundreds of points; reading one is ~6 ms (three ZIP opens and the XML), 25 ms
# of a point's 30 ms check with four FMUs. A replaced file has a new inode, a rewritten one a new
# size or time; a file changed within the last RACY_S is read again (file times are coarse: two
# writes of the same size a few ms apart can share one; git treats its index the same way).
_CACHE: OrderedDict[tuple, object] = OrderedDict()
CACHE_SIZE = 64
RACY_S = 2.0


def _identity(path: Path) -> tuple | None:
    """(path, device, inode, size, mtime) of the FMU file or of an extracted FMU's XML; None if
    absent or changed too recently to tell two versions apart."""
    try:
        st = (path / "modelDescription.xml" if path.is_dir() else path).stat()
    except OSError:
        return None
    if time.time_ns() - st.st_mtime_ns < RACY_S * 1e9:
        return None
    return (str(path.resolve()), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def read_model_description(path: Path | str):
    """fmpy's ``ModelDescription`` of an FMU, or InputError saying what is wrong with it.

    Read once per file version and shared by every caller: treat it as read-only."""
    path = Path(path)
    key = _identity(path)
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    md = _read(path)
    if key is not None:
        _CACHE[key] = md
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return md


def _read(path: Path):
    from fmpy import read_model_description as fmpy_read

    if path.is_dir():
        if not (path / "modelDescription.xml").is_file():
            raise InputError(f"{path}: not an FMU: the directory has no modelDescription.xml")
    elif not path.is_file():
        raise InputError(f"{path}: FMU file does not exist")
    elif not zipfile.is_zipfile(path):
        raise InputError(f"{path}: not an FMU (an FMU is a ZIP archive with a modelDescription.xml)")
    else:
        with zipfile.ZipFile(path) as z:
            if "modelDescription.xml" not in z.namelist():
                raise InputError(f"{path}: not an FMU: the archive has no modelDescription.xml")
    declared = _declared_fmi_version(path)
    if declared is not None and not declared.startswith(("2.", "3.")):  # fmpy would read it as that version and fail unclearly
        raise InputError(f"{path}: modelDescription.xml declares fmiVersion=\"{declared}\"; only FMI 2.0 and FMI 3.0 "
                         "Co-Simulation FMUs are supported")
    try:
        md = fmpy_read(str(path), validate=False)
    except Interrupted:  # a signal in start-up (interrupts.py) is the user's, not the FMU's
        raise
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions; all mean "not a usable FMU"
        why = (_bad_structure_index(path) if isinstance(exc, IndexError) else None) or str(exc)
        if declared is not None and declared.startswith("3."):  # e.g. FMI 2.0 content under a 3.0 header
            why = f"it declares fmiVersion=\"{declared}\", and as FMI 3.0 it is not valid: {type(exc).__name__}: {why}"
        raise InputError(f"{path}: cannot read modelDescription.xml: {why}") from None
    if not str(md.fmiVersion).startswith(("2.", "3.")):
        raise InputError(f"{path}: FMI version {md.fmiVersion}; only FMI 2.0 and FMI 3.0 Co-Simulation FMUs are supported")
    if md.coSimulation is None:
        raise InputError(f"{path}: the FMU does not support Co-Simulation (only Model Exchange); a Co-Simulation FMU is needed")
    for v in md.modelVariables if not is_fmi3(md) else ():  # fmpy keeps any text; later messages would blame the scenario
        for attr, allowed in (("causality", CAUSALITIES), ("variability", VARIABILITIES)):
            if getattr(v, attr) not in allowed:
                raise InputError(f"{path}: modelDescription.xml: variable '{v.name}' has {attr} '{getattr(v, attr)}', "
                                 f"not one of FMI 2.0's {', '.join(allowed)}")
    return md


def is_fmi3(md) -> bool:
    return str(md.fmiVersion).startswith("3.")


def capability_findings(md) -> list[str]:
    """FMI 3.0 capabilities the master does not use, as warnings: it instantiates without event
    mode and without early return, so an FMU that insists on either is refused when it does."""
    if not is_fmi3(md):
        return []
    cs, found = md.coSimulation, []
    if cs.hasEventMode:
        found.append('declares hasEventMode="true": uavcosim instantiates it with eventModeUsed = false and refuses '
                     "the run if the FMU then requires event mode (it fails to instantiate, or a step asks for event handling)")
    if cs.canReturnEarlyAfterIntermediateUpdate or cs.mightReturnEarlyFromDoStep:
        found.append("declares it may return early from fmi3DoStep: uavcosim instantiates it with earlyReturnAllowed = false "
                     "and fails the run if a step returns early anyway")
    return found


CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local", "independent")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")


def _xml_root(path: Path):
    import xml.etree.ElementTree as ET

    if path.is_dir():
        return ET.parse(path / "modelDescription.xml").getroot()
    with zipfile.ZipFile(path) as z, z.open("modelDescription.xml") as f:
        return ET.parse(f).getroot()


def _bad_structure_index(path: Path) -> str | None:
    """A ModelStructure index or dependency that names no variable (fmpy says "list index out of range")."""
    try:
        root = _xml_root(path)
    except Exception:  # noqa: BLE001 - unreadable: fmpy's own message stays
        return None
    if not root.get("fmiVersion", "").startswith("2."):  # FMI 3.0 variables are not ScalarVariables
        return None
    n = len(root.findall("./ModelVariables/ScalarVariable"))
    for section in root.findall("./ModelStructure/*"):
        for u in section.findall("Unknown"):
            refs = [u.get("index", "")] + (u.get("dependencies") or "").split()
            bad = next((r for r in refs if not r.isdigit() or not 1 <= int(r) <= n), None)
            if bad is not None:
                return (f"ModelStructure/{section.tag}: <Unknown index=\"{u.get('index')}\"> refers to variable {bad}, "
                        f"but there are {n} ScalarVariables (indices are 1-based)")
    return None


def _declared_fmi_version(path: Path) -> str | None:
    """The fmiVersion attribute of the root element (None if it cannot be read: fmpy reports that)."""
    import xml.etree.ElementTree as ET

    try:
        if path.is_dir():
            source = open(path / "modelDescription.xml", "rb")
        else:
            source = zipfile.ZipFile(path).open("modelDescription.xml")
        with source:
            for _event, elem in ET.iterparse(source, events=("start",)):
                return elem.get("fmiVersion")
    except (OSError, ET.ParseError, zipfile.BadZipFile, KeyError):
        return None
    return None


def unit_of(v) -> str | None:
    """A variable's unit: its own, else its declared type's, else None."""
    if getattr(v, "unit", None):
        return v.unit
    dt = getattr(v, "declaredType", None)
    return getattr(dt, "unit", None) or None


def output_feedthrough(md) -> tuple[bool, str]:
    """(feedthrough, why) from ModelStructure/Outputs: False only if every output declares dependencies=""."""
    outs = list(md.outputs or [])
    if not outs:
        return True, "no ModelStructure/Outputs (FMI default: outputs depend on all inputs)"
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    for u in outs:
        if u.dependencies is None:
            return True, f"output '{u.variable.name}' declares no dependencies (FMI default: depends on all inputs)"
        deps = [d for d in u.dependencies if d.name in inputs]
        if deps:
            return True, f"output '{u.variable.name}' depends on input '{deps[0].name}'"
    return False, 'every output declares dependencies="" on inputs'


def standard_findings(path: Path | str) -> list[str]:
    """Where the FMU departs from the FMI 2.0 standard (schema, names, ModelStructure, units), as
    fmpy's validator words it; empty for a conforming FMU. Never raises for a readable FMU."""
    from fmpy.validation import validate_fmu

    return [" ".join(str(p).split()) for p in validate_fmu(str(path))]
