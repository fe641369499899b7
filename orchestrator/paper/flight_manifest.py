"""The flight report's manifest (scenarios/flight/report.toml): read, validate, resolve scenarios.

One reader, every problem reported with the file and key (``FILE: seeds.count: expected ...``).
Scenario names are templates with ``{scheme}``, relative to the manifest's folder.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .manifest_reader import ManifestReader, read_crash_flags

KIND = "flight"
GROUP_KEYS = ("fitness", "fitness_estimate", "step_response", "step_response_estimate")


SWEEPS = ("noise", "lag", "drag")  # [sensitivity] <name>_key, <name>, <name>_baseline; drag is optional
SWEEP_WORDS = {"noise": "noise level", "lag": "motor lag", "drag": "rotational drag"}


@dataclass(frozen=True)
class Uncertain:
    key: str  # comp.var
    what: str
    swept: str | None  # one of SWEEPS, or None


@dataclass(frozen=True)
class Sweep:
    """One sensitivity sweep: ``key`` at each of ``levels`` (the [seeds] flights fly ``baseline``)."""

    name: str  # one of SWEEPS
    key: str
    levels: list[float]
    baseline: float | None
    label: str  # the figure's x axis and the table's sweep column
    scale: float  # level -> the label's unit


@dataclass
class FlightManifest:
    path: Path
    title: str
    schemes: list[str]
    seed_key: str
    crash_flag: str  # campaign column of the crash monitor's final flag
    groups: dict[str, str]  # GROUP_KEYS -> metric group name
    overshoot_band: float  # %
    workers: int
    timeout: float
    seed_scenario: str
    first_seed: int
    seed_count: int
    case_scenarios: list[str]
    case_seeds: int
    sens_scenario: str
    sens_seeds: int
    noise_key: str
    noise: list[float]
    lag_key: str
    lag: list[float]
    noise_baseline: float | None  # the level the [seeds] flights fly: its points are theirs, not run again
    lag_baseline: float | None
    crash_flags: dict[int, str]
    gazebo: dict[str, tuple[float, float]]
    uncertain: list[Uncertain]
    paper: dict
    stop_time: float | None = None  # s; None: the scenarios' own
    drag_key: str = ""  # optional third sweep: the plant's rotational drag
    drag: list[float] = field(default_factory=list)
    drag_baseline: float | None = None

    def sweep_words(self, article: str = "") -> str:
        """The sweeps in words: "noise level and motor lag" (``article`` before each: "the ")."""
        words = [article + SWEEP_WORDS[sw.name] for sw in self.sweeps]
        return " and ".join(words) if len(words) < 3 else ", ".join(words[:-1]) + " and " + words[-1]

    @property
    def sweeps(self) -> list[Sweep]:
        out = [Sweep("noise", self.noise_key, self.noise, self.noise_baseline, f"noise multiplier ({self.noise_key}) [1]", 1.0),
               Sweep("lag", self.lag_key, self.lag, self.lag_baseline, f"motor lag ({self.lag_key}) [ms]", 1000.0)]
        if self.drag:
            out.append(Sweep("drag", self.drag_key, self.drag, self.drag_baseline, f"rotational drag ({self.drag_key}) [N m s]", 1.0))
        return out

    @property
    def folder(self) -> Path:
        return self.path.parent

    def seeds(self, count: int | None = None) -> list[int]:
        n = self.seed_count if count is None else min(count, self.seed_count)
        return list(range(self.first_seed, self.first_seed + n))

    def scenario(self, template: str, scheme: str) -> Path:
        """The scenario file of ``template`` for ``scheme`` (checked to exist when loaded)."""
        return (self.folder / template.format(scheme=scheme)).resolve()


def is_flight_manifest(doc: dict) -> bool:
    return doc.get("kind") == KIND


def load_flight_manifest(path: Path | str, *, seeds: int | None = None) -> FlightManifest:
    """Read and check the manifest; ``seeds`` caps every seed count (a smaller report). Raises
    InputError listing every problem, each with the file and key."""
    path = Path(path).resolve()
    r, doc = ManifestReader.open(path, KIND, "a flight report manifest")
    schemes = r.schemes(doc)
    groups = {k: r.get(doc, k, "", str, k, expected="a metric group name of the scenarios") for k in GROUP_KEYS}
    pos = lambda x: x > 0  # noqa: E731
    sd, sens = (r.get(doc, k, "", dict, {}, expected=f"a [{k}] table") for k in ("seeds", "sensitivity"))
    cs = r.get(doc, "cases", "", dict, {}, required=False, expected="a [cases] table")
    m = FlightManifest(
        path=path, title=r.get(doc, "title", "", str, "Flight test"), schemes=schemes, **r.runs(doc),
        groups=groups, overshoot_band=float(r.get(doc, "overshoot_band", "", int | float, 2.0, required=False, check=lambda x: x >= 0)),
        seed_scenario=r.get(sd, "scenario", "seeds", str, ""), first_seed=r.get(sd, "first", "seeds", int, 1),
        seed_count=r.get(sd, "count", "seeds", int, 1, check=pos, expected="a whole number >= 1"),
        case_scenarios=r.get(cs, "scenarios", "cases", list, [], required=False, expected="a list of scenario templates",
                             check=lambda x: all(isinstance(s, str) for s in x)),
        case_seeds=r.get(cs, "seeds", "cases", int, 0, required=bool(cs.get("scenarios")), check=pos, expected="a whole number >= 1"),
        sens_scenario=r.get(sens, "scenario", "sensitivity", str, ""),
        sens_seeds=r.get(sens, "seeds", "sensitivity", int, 1, check=pos, expected="a whole number >= 1"),
        noise_key=r.get(sens, "noise_key", "sensitivity", str, ""), noise=r.numbers(sens, "noise", "sensitivity"),
        lag_key=r.get(sens, "lag_key", "sensitivity", str, ""), lag=r.numbers(sens, "lag", "sensitivity"),
        noise_baseline=_baseline(r, sens, "noise"), lag_baseline=_baseline(r, sens, "lag"),
        drag_key=r.get(sens, "drag_key", "sensitivity", str, "", required="drag" in sens),
        drag=r.numbers(sens, "drag", "sensitivity") if "drag" in sens else [], drag_baseline=_baseline(r, sens, "drag"),
        crash_flags=read_crash_flags(r, doc), gazebo=_gazebo(r, doc), uncertain=_uncertain(r, doc),
        paper=r.get(doc, "paper", "", dict, {}, required=False),
    )
    if seeds is not None:
        if seeds < 1:
            r.errors.append(f"--seeds: expected a whole number >= 1, got {seeds}")
        else:
            m.seed_count, m.case_seeds, m.sens_seeds = seeds, min(m.case_seeds, seeds), min(m.sens_seeds, seeds)
    if m.sens_scenario != m.seed_scenario and any(sw.baseline is not None for sw in m.sweeps):
        r.errors.append(f"{path}: sensitivity: a *_baseline takes its points from the [seeds] flights, so sensitivity.scenario "
                        f"must be seeds.scenario ({m.seed_scenario!r}), got {m.sens_scenario!r}")
    if m.sens_seeds > m.seed_count:
        r.errors.append(f"{path}: sensitivity.seeds: {m.sens_seeds} is more than seeds.count = {m.seed_count} (it takes the first seeds of [seeds])")
    _check_scenarios(r, m)
    r.raise_if_any("flight report manifest")
    return m


def _baseline(r: ManifestReader, sens: dict, name: str) -> float | None:
    v = r.get(sens, f"{name}_baseline", "sensitivity", int | float, None, required=False,
              expected=f"one of sensitivity.{name}'s levels (the one the [seeds] flights fly)",
              check=lambda x: x in (sens.get(name) or []))
    return None if v is None else float(v)


def _gazebo(r: ManifestReader, doc: dict) -> dict[str, tuple[float, float]]:
    gz = r.get(doc, "gazebo", "", dict, {})
    out = {}
    for axis in "xyz":
        v = r.get(gz, axis, "gazebo", list, [0.0, 1.0], expected="[lo, hi] in m with lo < hi",
                  check=lambda x: len(x) == 2 and all(isinstance(e, int | float) and not isinstance(e, bool) for e in x) and x[0] < x[1])
        out[axis] = (float(v[0]), float(v[1]))
    return out


def _uncertain(r: ManifestReader, doc: dict) -> list[Uncertain]:
    out = []
    for j, u in enumerate(r.get(doc, "uncertain", "", list, [], required=False, expected="[[uncertain]] tables",
                                check=lambda x: all(isinstance(e, dict) for e in x))):
        where = f"uncertain[{j}]"
        key = r.get(u, "key", where, str, "", expected="'component.variable'", check=lambda x: x.count(".") >= 1)
        swept = r.get(u, "swept", where, str, None, required=False, expected=" or ".join(f'"{n}"' for n in SWEEPS),
                      check=lambda x: x in SWEEPS)
        out.append(Uncertain(key, r.get(u, "what", where, str, ""), swept))
    return out


def _check_scenarios(r: ManifestReader, m: FlightManifest) -> None:
    templates = [("seeds.scenario", m.seed_scenario), ("sensitivity.scenario", m.sens_scenario)]
    templates += [(f"cases.scenarios[{j}]", t) for j, t in enumerate(m.case_scenarios)]
    for key, template in templates:
        if not template:
            continue
        if "{scheme}" not in template:
            r.errors.append(f"{r.path}: {key}: expected a file name with {{scheme}} (one scenario per scheme), got {template!r}")
            continue
        for scheme in m.schemes:
            p = m.scenario(template, scheme)
            if not p.is_file():
                r.errors.append(f"{r.path}: {key}: scenario {p} (scheme '{scheme}') not found")
