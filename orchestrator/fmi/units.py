"""The one unit policy: FMI / Modelica unit strings ("N.m", "m/s2", "kg.m2", "1/s", "m.s-2")
compared by dimension and factor, preferring an FMU's own UnitDefinitions. Used for connections
(:mod:`uavcosim.system`) and role contracts (:mod:`uavcosim.roles`) alike.

Hand-written on purpose: fmus/ must stay standard-library only, and pint does not read ``m.s-2``.
"""
from __future__ import annotations

import math
import re

_DIMS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _d(**exp) -> tuple[int, ...]:
    return tuple(exp.get(k, 0) for k in _DIMS)


# symbol -> (factor to SI, exponents of kg m s A K mol cd rad)
_SYMBOLS: dict[str, tuple[float, tuple[int, ...]]] = {
    "1": (1.0, _d()),
    "kg": (1.0, _d(kg=1)), "g": (1e-3, _d(kg=1)),
    "m": (1.0, _d(m=1)), "km": (1e3, _d(m=1)), "cm": (1e-2, _d(m=1)), "mm": (1e-3, _d(m=1)),
    "s": (1.0, _d(s=1)), "ms": (1e-3, _d(s=1)), "min": (60.0, _d(s=1)), "h": (3600.0, _d(s=1)),
    "A": (1.0, _d(A=1)), "K": (1.0, _d(K=1)), "mol": (1.0, _d(mol=1)), "cd": (1.0, _d(cd=1)),
    "rad": (1.0, _d(rad=1)), "deg": (math.pi / 180.0, _d(rad=1)),
    "rev": (2.0 * math.pi, _d(rad=1)), "rpm": (2.0 * math.pi / 60.0, _d(rad=1, s=-1)),
    "Hz": (1.0, _d(s=-1)),
    "N": (1.0, _d(kg=1, m=1, s=-2)), "J": (1.0, _d(kg=1, m=2, s=-2)), "W": (1.0, _d(kg=1, m=2, s=-3)),
    "Pa": (1.0, _d(kg=1, m=-1, s=-2)), "V": (1.0, _d(kg=1, m=2, s=-3, A=-1)),
}
_FACTOR = re.compile(r"([A-Za-z]+|1)(-?\d+)?")


def parse_unit(unit: str) -> tuple[float, tuple[int, ...]] | None:
    """(factor to SI, base exponents) of a unit string, or None if not understood."""
    parts = unit.strip().split("/")
    if not unit.strip() or any(not p for p in parts):
        return None
    factor, dims = 1.0, [0] * len(_DIMS)
    for k, part in enumerate(parts):
        sign = 1 if k == 0 else -1
        for tok in part.split("."):
            mt = _FACTOR.fullmatch(tok)
            if not mt or mt.group(1) not in _SYMBOLS:
                return None
            f, d = _SYMBOLS[mt.group(1)]
            e = sign * int(mt.group(2) or 1)
            factor *= f**e
            dims = [a + b * e for a, b in zip(dims, d)]
    return factor, tuple(dims)


def fmu_unit_base(model_description, unit: str) -> tuple[float, tuple[int, ...]] | None:
    """Prefer the FMU's own UnitDefinitions/BaseUnit for its unit, else parse the name."""
    for u in getattr(model_description, "unitDefinitions", None) or []:
        if u.name == unit and u.baseUnit is not None:
            b = u.baseUnit
            if b.offset:
                return None  # affine units (degC, ...) are never equivalent to a role unit
            return float(b.factor), tuple(int(getattr(b, k)) for k in _DIMS)
    return parse_unit(unit)


def compare_units(have: str, want: str, model_description=None) -> str | None:
    """None if ``have`` is ``want`` (or equivalent with factor 1); else a reason string."""
    if have == want:
        return None
    a = fmu_unit_base(model_description, have) if model_description is not None else parse_unit(have)
    b = parse_unit(want)
    if a is None or b is None:
        return f"unit {have!r} is not {want!r} (cannot be compared)"
    if a[1] != b[1]:
        return f"unit {have!r} is not {want!r} (different dimension)"
    if not math.isclose(a[0], b[0], rel_tol=1e-12):
        return f"unit {have!r} is not {want!r} (a value in {have} is {a[0] / b[0]:.6g} {want})"
    return None
