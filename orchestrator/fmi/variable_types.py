"""The FMI variable types of FMI 2.0 and FMI 3.0 as the master sees them: which kind of value a
type carries (float, integer, boolean, text), the value range of integer types, and whether a
connection from one type to another is allowed. Pure data and functions (no FMU, no ctypes).

Every connected value travels through the master's one float64 signal vector, so:

* Float64 (FMI 3.0) is FMI 2.0's Real; Float32 -> Float64 is exact, Float64 -> Float32 rounds to
  the nearest float32 (IEEE 754, by the C conversion in the FMU call), stated by ``validate``;
* integers are exact up to 2**53 in the signal vector; a connection between integer types whose
  source range does not fit the destination's is allowed with a warning and every value is checked
  at run time (out of range fails the run, naming the connection and the value);
* Boolean travels as 0/1.
"""
from __future__ import annotations

FLOAT_TYPES = ("Real", "Float64", "Float32")
INTEGER_RANGES: dict[str, tuple[int, int]] = {
    "Integer": (-2**31, 2**31 - 1),  # FMI 2.0 fmi2Integer is a C int
    "Enumeration": (-2**31, 2**31 - 1),
    "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
    "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
    "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
    "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
}
BOOLEAN_TYPES = ("Boolean",)
# what the signal vector can carry (String, Binary, Clock are parameters/start values only)
NUMERIC_TYPES = FLOAT_TYPES + tuple(INTEGER_RANGES) + BOOLEAN_TYPES


def kind(type_: str) -> str:
    """float | integer | boolean | text (String, Binary) | other (Clock, ...)."""
    if type_ in FLOAT_TYPES:
        return "float"
    if type_ in INTEGER_RANGES:
        return "integer"
    if type_ in BOOLEAN_TYPES:
        return "boolean"
    return "text" if type_ in ("String", "Binary") else "other"


def declared_range(type_: str, vmin=None, vmax=None) -> tuple[int, int]:
    """An integer variable's range: its type's, narrowed by declared min/max (FMI 3.0 and 2.0 attributes)."""
    lo, hi = INTEGER_RANGES[type_]
    try:
        if vmin is not None:
            lo = max(lo, int(vmin))
        if vmax is not None:
            hi = min(hi, int(vmax))
    except ValueError:  # a malformed bound: keep the type's range
        pass
    return lo, hi


def connection_finding(src_type: str, dst_type: str, src_range=None, dst_range=None) -> tuple[str, str] | None:
    """(severity, text) about connecting an output of ``src_type`` to an input of ``dst_type``, or None.

    ``src_range``/``dst_range``: the integer ranges (:func:`declared_range`) when both are integers."""
    ks, kd = kind(src_type), kind(dst_type)
    if ks != kd or ks not in ("float", "integer", "boolean"):
        return "error", f"{src_type} cannot drive {dst_type} (the master connects float to float, integer to integer, Boolean to Boolean)"
    if ks == "float" and dst_type == "Float32" and src_type != "Float32":
        return "warning", f"{src_type} -> Float32: every value is rounded to the nearest float32 (about 7 significant digits)"
    if ks == "integer":
        (slo, shi), (dlo, dhi) = src_range or INTEGER_RANGES[src_type], dst_range or INTEGER_RANGES[dst_type]
        if slo < dlo or shi > dhi:
            return "warning", (f"{src_type} range [{slo}, {shi}] does not fit {dst_type} [{dlo}, {dhi}]: "
                               "each value is checked at run time and one out of range fails the run")
        if max(abs(slo), abs(shi)) > 2**53:
            return "warning", f"{src_type} values beyond 2**53 are not exact in the master's float64 signal vector"
    return None
