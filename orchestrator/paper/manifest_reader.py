"""Typed reading of a report manifest's TOML: every problem collected as ``FILE: key: expected ...``
(the flight report's manifest and the fault envelope's share it)."""
from __future__ import annotations

from pathlib import Path

_KIND_WORDS = {str: "a string", int: "a whole number", dict: "a table", list: "a list", bool: "true or false"}


class ManifestReader:
    """Typed getters that collect 'FILE: key: expected ...' problems and return a default."""

    def __init__(self, path: Path):
        self.path, self.errors = path, []

    def get(self, table: dict, key: str, where: str, kind, default=None, *, required=True, check=None, expected=""):
        full = f"{where}.{key}" if where else key
        if key not in table:
            if required:
                self.errors.append(f"{self.path}: {full}: missing; expected {expected or _KIND_WORDS.get(kind, 'a number')}")
            return default
        v = table[key]
        ok = isinstance(v, kind) and not (isinstance(v, bool) and kind is not bool) and (check is None or check(v))
        if not ok:
            self.errors.append(f"{self.path}: {full}: expected {expected or _KIND_WORDS.get(kind, 'a number')}, got {v!r}")
            return default
        return v

    @classmethod
    def open(cls, path: Path, kind: str, what: str) -> tuple[ManifestReader, dict]:
        """The reader of the manifest at ``path`` and its TOML, whose ``kind`` must be ``kind``."""
        from .report import load_manifest_document

        r, doc = cls(path), load_manifest_document(path)
        if doc.get("kind") != kind:
            r.errors.append(f"{path}: kind: expected \"{kind}\" ({what}), got {doc.get('kind')!r}")
        return r, doc

    def schemes(self, doc: dict) -> list[str]:
        return self.get(doc, "schemes", "", list, [], expected="a non-empty list of scheme names such as [\"nas\", \"cas\"]",
                        check=lambda x: bool(x) and all(isinstance(s, str) and s for s in x) and len(set(x)) == len(x))

    def runs(self, doc: dict) -> dict:
        """The keys every seed report has: seed_key, crash_flag, workers, timeout."""
        pos = lambda x: x > 0  # noqa: E731
        return {"seed_key": self.get(doc, "seed_key", "", str, "sensors.seed"), "crash_flag": self.get(doc, "crash_flag", "", str, ""),
                "workers": self.get(doc, "workers", "", int, 2, required=False, check=pos),
                "timeout": float(self.get(doc, "timeout", "", int | float, 120.0, required=False, check=pos)),
                "stop_time": self.get(doc, "stop_time", "", int | float, None, required=False, check=pos, expected="a number of seconds > 0")}

    def raise_if_any(self, what: str) -> None:
        """InputError with every problem (one line each), if there is any."""
        from ..errors import InputError

        if self.errors:
            raise InputError(self.errors[0] if len(self.errors) == 1 else f"{self.path}: invalid {what} ({len(self.errors)} problems):\n"
                             + "\n".join(f"  - {e}" for e in self.errors))

    def numbers(self, table: dict, key: str, where: str, *, lo: float = 0.0) -> list[float]:
        v = self.get(table, key, where, list, [], expected=f"a non-empty list of distinct numbers >= {lo:g}",
                     check=lambda x: bool(x) and all(isinstance(e, int | float) and not isinstance(e, bool) and e >= lo for e in x)
                     and len(set(x)) == len(x))
        return [float(e) for e in v]


def read_crash_flags(r: ManifestReader, doc: dict) -> dict[int, str]:
    out = {}
    for k, v in r.get(doc, "crash_flags", "", dict, {}).items():
        if not (k.lstrip("-").isdigit() and isinstance(v, str)):
            r.errors.append(f"{r.path}: crash_flags.{k}: expected <integer flag> = \"name\", got {k} = {v!r}")
        else:
            out[int(k)] = v
    return out
