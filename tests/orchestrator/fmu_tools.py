"""Build the test FMUs (pythonfmu classes in fixtures/) and patch their model descriptions.

pythonfmu writes ModelStructure/Outputs without `dependencies` (FMI default: every output depends
on every input) and no units; tests need non-feedthrough components and declared units, so the
built modelDescription.xml is rewritten in place.
"""
from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

FIXTURES = Path(__file__).parent / "fixtures"


def build(name: str, dest: Path, **options) -> Path:
    from pythonfmu import FmuBuilder

    return Path(FmuBuilder.build_FMU(FIXTURES / f"{name}.py", dest=dest, **options))


def patch(fmu: Path, out: Path, *, no_dependencies: bool = False, units: dict[str, str] | None = None,
          model_name: str | None = None) -> Path:
    """Copy ``fmu`` to ``out`` with ``dependencies=""`` on every output and/or units on variables."""
    with zipfile.ZipFile(fmu) as zin:
        items = [(i, zin.read(i.filename)) for i in zin.infolist()]
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for info, data in items:
            if info.filename == "modelDescription.xml":
                xml = data.decode("utf-8")
                if no_dependencies:
                    xml = re.sub(r'<Unknown index="(\d+)"\s*/>', r'<Unknown index="\1" dependencies="" />', xml)
                for var, unit in (units or {}).items():
                    pat = re.compile(r'(<ScalarVariable[^>]*name="' + re.escape(var) + r'"[^>]*>\s*<Real)')
                    xml, n = pat.subn(r'\1 unit="' + unit + '"', xml)
                    assert n == 1, f"variable {var} not found in {fmu}"
                data = xml.encode("utf-8")
            zout.writestr(info, data)
    return out


def build_all(dest: Path) -> dict[str, Path]:
    """Every test FMU, by the name the tests use."""
    raw = dest / "raw"
    raw.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    src = build("Source", raw)
    out["Source"] = patch(src, dest / "Source.fmu", no_dependencies=True)
    cpy = build("Copy", raw)
    shutil.copy(cpy, dest / "Copy.fmu")
    out["Copy"] = dest / "Copy.fmu"
    out["CopyNm"] = patch(cpy, dest / "units" / "Copy.fmu", units={"u": "N.m", "y": "N.m"})
    out["CopyN"] = patch(cpy, dest / "units_n" / "Copy.fmu", units={"u": "N", "y": "N"})
    integ = build("Integrator", raw)
    out["Integrator"] = patch(integ, dest / "Integrator.fmu", no_dependencies=True)
    ib = build("IntBool", raw)
    shutil.copy(ib, dest / "IntBool.fmu")
    out["IntBool"] = dest / "IntBool.fmu"
    cl = build("CallLog", raw)
    shutil.copy(cl, dest / "CallLog.fmu")
    out["CallLog"] = dest / "CallLog.fmu"
    fixed = build("FixedStep", raw, canHandleVariableCommunicationStepSize=False)
    shutil.copy(fixed, dest / "FixedStep.fmu")
    out["FixedStep"] = dest / "FixedStep.fmu"
    return out
