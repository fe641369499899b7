"""Unit strings and their FMI 2.0 ``BaseUnit`` exponents.

A unit string is ``"1"`` (dimensionless) or follows the FMI/Modelica convention: factors joined by
``.``, at most one ``/`` with the denominator's factors after it, each factor a symbol from
:data:`SYMBOLS` directly followed by an optional positive integer exponent (``m/s2``,
``kg.m2``, ``N.m.s``, ``kg2.m4.s3``, ``1/s``). No prefixes (``ms``, ``km``), no ``^``, no
parentheses, no spaces: anything else is an unknown unit, and a component declaring one fails at
declaration time, so the build fails with a message naming the component, variable and unit.

:data:`UNITS` lists the units we know the components use, for reference and tests; it is not a
whitelist -- :func:`unit_exponents` decides.
"""
from __future__ import annotations

import re
from functools import lru_cache

# FMI 2.0 BaseUnit attribute names, in the order the standard lists them.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# symbol -> exponents over BASE_UNITS (rad is a base unit of its own in FMI 2.0).
SYMBOLS: dict[str, dict[str, int]] = {
    "kg": {"kg": 1},
    "m": {"m": 1},
    "s": {"s": 1},
    "A": {"A": 1},
    "K": {"K": 1},
    "mol": {"mol": 1},
    "cd": {"cd": 1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},  # pressure (MamboSensors)
}

_FACTOR = re.compile(r"([A-Za-z]+)([1-9][0-9]*)?")

# Units used by the components, with their exponents spelled out (checked against the parser).
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},         # translational drag coefficient
    "N.m.s": {"kg": 1, "m": 2, "s": -1},  # rotational drag coefficient
    "N.s2": {"kg": 1, "m": 1},            # k_f: thrust per (rad/s)^2, written without the rad
    "1/N": {"kg": -1, "m": -1, "s": 2},   # MotorMixer cmd_per_newton: motor command per newton
    "Pa": {"kg": 1, "m": -1, "s": -2},    # static pressure (MamboSensors)
    "Pa/m": {"kg": 1, "m": -2, "s": -2},  # pressure gradient with altitude
    "kg2.m4": {"kg": 2, "m": 4},          # adaptation gains (CAS/NAS)
    "kg2.m4.s": {"kg": 2, "m": 4, "s": 1},
    "kg2.m4.s2": {"kg": 2, "m": 4, "s": 2},
    "kg2.m4.s3": {"kg": 2, "m": 4, "s": 3},
}


class UnknownUnitError(ValueError):
    pass


@lru_cache(maxsize=None)
def _parse(unit: str) -> tuple[tuple[str, int], ...]:
    if unit == "1":
        return ()
    if not isinstance(unit, str) or unit.count("/") > 1:
        raise UnknownUnitError(unit)
    numerator, _, denominator = unit.partition("/")
    exps = dict.fromkeys(BASE_UNITS, 0)
    for part, sign in ((numerator, 1), (denominator, -1)):
        if sign == -1 and not _:
            break
        if sign == 1 and part == "1" and _:
            continue  # "1/s"
        for factor in part.split("."):
            match = _FACTOR.fullmatch(factor)
            if match is None or match.group(1) not in SYMBOLS:
                raise UnknownUnitError(unit)
            power = int(match.group(2) or 1)
            for base, e in SYMBOLS[match.group(1)].items():
                exps[base] += sign * power * e
    return tuple((b, exps[b]) for b in BASE_UNITS if exps[b])


def unit_exponents(unit: str) -> dict[str, int]:
    """The non-zero BaseUnit exponents of ``unit``; UnknownUnitError if it is not a valid unit."""
    return dict(_parse(unit))


def is_known_unit(unit) -> bool:
    try:
        _parse(unit)
    except (UnknownUnitError, TypeError):
        return False
    return True
