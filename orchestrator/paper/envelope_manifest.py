"""The fault envelope's manifest (scenarios/flight/report_faults.toml): read, validate, resolve.

One reader, every problem reported with the file and key (``FILE: levels.values: expected ...``).
Scenario names are templates with ``{scheme}`` and ``{files}`` (an option set's file suffix),
relative to the manifest's folder.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .manifest_reader import ManifestReader, read_crash_flags

KIND = "flight-faults"


@dataclass(frozen=True)
class OptionSet:
    name: str
    label: str
    files: str  # the scenario templates' {files}
    fixed: dict  # overrides every flight of the set flies


@dataclass(frozen=True)
class Family:
    """Cases flown from one scenario template: ``key`` at each of ``values`` (linked ``also``
    keys copy it), with ``fixed`` overrides; a profile has no key (one case)."""

    name: str  # "levels" | "rotor" | "profile"
    scenario: str
    key: str | None
    values: list[float]
    also: list[str]
    fixed: dict
    label: str = ""


@dataclass
class EnvelopeManifest:
    path: Path
    title: str
    schemes: list[str]
    seed_key: str
    crash_flag: str
    fitness: str
    workers: int
    timeout: float
    flies: float  # % of seeds
    confidence: float
    first_seed: int
    seed_count: int
    extra_seeds: int
    between: tuple[float, float]  # %
    families: list[Family]
    drag_key: str
    drag: list[float]
    option_sets: list[OptionSet]
    crash_flags: dict[int, str]
    stop_time: float | None = None

    @property
    def folder(self) -> Path:
        return self.path.parent

    def seeds(self, stage: int) -> list[int]:
        """The seeds of stage 1 (every cell) or stage 2 (the cells between the bounds)."""
        first = self.first_seed if stage == 1 else self.first_seed + self.seed_count
        return list(range(first, first + (self.seed_count if stage == 1 else self.extra_seeds)))

    def scenario(self, template: str, scheme: str, files: str) -> Path:
        return (self.folder / template.format(scheme=scheme, files=files)).resolve()

    def option_set(self, name: str) -> OptionSet:
        return next(o for o in self.option_sets if o.name == name)


def is_envelope_manifest(doc: dict) -> bool:
    return doc.get("kind") == KIND


def load_envelope_manifest(path: Path | str, *, seeds: int | None = None) -> EnvelopeManifest:
    """Read and check the manifest; ``seeds`` caps the seed counts of both stages. Raises
    InputError listing every problem, each with the file and key."""
    path = Path(path).resolve()
    r, doc = ManifestReader.open(path, KIND, "a fault-envelope manifest")
    pos = lambda x: x > 0  # noqa: E731
    sd, ad, dr = (r.get(doc, k, "", dict, {}, expected=f"a [{k}] table") for k in ("seeds", "adaptive", "drag"))
    between = r.get(ad, "between", "adaptive", list, [5.0, 95.0], expected="[lo, hi] in % with 0 <= lo < hi <= 100",
                    check=lambda x: len(x) == 2 and all(isinstance(e, int | float) and not isinstance(e, bool) for e in x)
                    and 0 <= x[0] < x[1] <= 100)
    m = EnvelopeManifest(
        path=path, title=r.get(doc, "title", "", str, "Faults in flight"),
        schemes=r.schemes(doc), **r.runs(doc),
        fitness=r.get(doc, "fitness", "", str, "position_fitness", expected="a metric group name of the scenarios"),
        flies=float(r.get(doc, "flies", "", int | float, 95.0, check=lambda x: 0 < x <= 100, expected="a share in % (0, 100]")),
        confidence=float(r.get(doc, "confidence", "", int | float, 0.95, check=lambda x: 0 < x < 1, expected="a number in (0, 1)")),
        first_seed=r.get(sd, "first", "seeds", int, 1), seed_count=r.get(sd, "count", "seeds", int, 1, check=pos, expected="a whole number >= 1"),
        extra_seeds=r.get(ad, "extra", "adaptive", int, 0, check=lambda x: x >= 0, expected="a whole number >= 0"),
        between=(float(between[0]), float(between[1])), families=_families(r, doc),
        drag_key=r.get(dr, "key", "drag", str, "", expected="'component.variable'", check=lambda x: "." in x),
        drag=r.numbers(dr, "values", "drag"), option_sets=_option_sets(r, doc), crash_flags=read_crash_flags(r, doc),
    )
    if seeds is not None:
        if seeds < 1:
            r.errors.append(f"--seeds: expected a whole number >= 1, got {seeds}")
        else:
            m.seed_count, m.extra_seeds = seeds, min(m.extra_seeds, seeds)
    _check_scenarios(r, m)
    r.raise_if_any("fault-envelope manifest")
    return m


def _overrides(r: ManifestReader, table: dict, key: str, where: str) -> dict:
    return r.get(table, key, where, dict, {}, required=False, expected="a table of overrides {\"comp.var\" = value}",
                 check=lambda x: all(isinstance(v, int | float | str | bool) for v in x.values()))


def _families(r: ManifestReader, doc: dict) -> list[Family]:
    out = []
    lv = r.get(doc, "levels", "", dict, {}, expected="a [levels] table")
    keys = r.get(lv, "keys", "levels", list, [], expected="a non-empty list of override keys (the first swept, the rest linked)",
                 check=lambda x: bool(x) and all(isinstance(k, str) and k for k in x))
    out.append(Family("levels", r.get(lv, "scenario", "levels", str, ""), keys[0] if keys else None,
                      _shares(r, lv, "levels"), keys[1:], _overrides(r, lv, "set", "levels")))
    for name in ("rotor",):
        t = r.get(doc, name, "", dict, {}, required=False)
        if t:
            out.append(Family(name, r.get(t, "scenario", name, str, ""), r.get(t, "key", name, str, ""), _shares(r, t, name), [],
                              _overrides(r, t, "set", name)))
    pf = r.get(doc, "profile", "", dict, {}, required=False)
    if pf:
        out.append(Family("profile", r.get(pf, "scenario", "profile", str, ""), None, [], [], _overrides(r, pf, "set", "profile"),
                          r.get(pf, "label", "profile", str, "the fault profile")))
    return out


def _shares(r: ManifestReader, table: dict, where: str) -> list[float]:
    """Effectiveness shares in (0, 1], listed from the highest down (the envelope's order)."""
    v = r.numbers(table, "values", where)
    if any(not 0 < x <= 1 for x in v) or v != sorted(v, reverse=True):
        r.errors.append(f"{r.path}: {where}.values: expected effectiveness shares in (0, 1], highest first, got {v}")
    return v


def _option_sets(r: ManifestReader, doc: dict) -> list[OptionSet]:
    out = []
    for j, o in enumerate(r.get(doc, "option_sets", "", list, [], expected="[[option_sets]] tables",
                                check=lambda x: bool(x) and all(isinstance(e, dict) for e in x))):
        where = f"option_sets[{j}]"
        out.append(OptionSet(r.get(o, "name", where, str, f"set{j}", check=lambda x: x.isidentifier(), expected="a word (letters, digits, _)"),
                             r.get(o, "label", where, str, ""), r.get(o, "files", where, str, ""), _overrides(r, o, "set", where)))
    if len({o.name for o in out}) != len(out):
        r.errors.append(f"{r.path}: option_sets: two sets share a name: {[o.name for o in out]}")
    return out


def _check_scenarios(r: ManifestReader, m: EnvelopeManifest) -> None:
    for f in m.families:
        if not f.scenario:
            continue
        if "{scheme}" not in f.scenario:
            r.errors.append(f"{r.path}: {f.name}.scenario: expected a file name with {{scheme}}, got {f.scenario!r}")
            continue
        for o in m.option_sets:
            for scheme in m.schemes:
                p = m.scenario(f.scenario, scheme, o.files)
                if not p.is_file():
                    r.errors.append(f"{r.path}: {f.name}.scenario: scenario {p} (scheme '{scheme}', option set '{o.name}') not found")
