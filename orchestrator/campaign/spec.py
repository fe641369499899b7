"""Campaign files (TOML): the format, its validation, and the expansion into points.

A campaign names scenario files and a design: a cartesian ``[grid]``, ``[random]`` samples on top
of it (or instead of it), ``[set]`` values for every run and ``[link]`` keys that copy another
key's value. The format is documented in ``docs/campaigns.md``. Structural checks only: whether a
key exists in a scenario is checked by loading each point (:mod:`uavcosim.campaign.validate`).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..problems import suggest
from ..shipped import missing_hint

TOP_KEYS = ("name", "description", "scenarios", "stop_time", "step", "timeout", "keep", "set", "grid", "random", "link", "plots")
KEEP = ("none", "csv")
DISTRIBUTIONS = ("uniform", "normal", "choice")
PLOT_KEYS = ("metric", "x", "y", "title", "file", "within")
DEFAULT_TIMEOUT = 600.0  # s per run; a 30 s paper run takes about 0.5 s


@dataclass
class PlotSpec:
    metric: str
    x: str
    y: str | None
    title: str
    file: str
    within: tuple[float, float] | None  # points outside are marked


@dataclass
class Point:
    run_id: str
    scenario: int  # index into Campaign.scenarios
    values: dict[str, Any]  # swept key -> value (the row's columns)
    overrides: dict[str, Any]  # everything applied to the scenario: set, swept, linked


@dataclass
class Campaign:
    path: Path
    name: str
    description: str
    scenarios: list[Path]
    fixed: dict[str, Any]
    grid: dict[str, list]
    random: dict[str, tuple[str, list]]
    samples: int
    seed: int
    link: dict[str, str]
    timeout: float
    keep: str
    plots: list[PlotSpec] = field(default_factory=list)

    @property
    def swept(self) -> list[str]:
        return list(self.grid) + list(self.random)

    def points(self) -> list[Point]:
        """Every run, in a fixed order (scenario, then grid in key order, then sample): the run ids
        are the positions in this order, so they stay the same when the campaign is resumed."""
        import numpy as np

        grid = [dict(zip(self.grid, combo)) for combo in itertools.product(*self.grid.values())] or [{}]
        draws: list[dict[str, Any]] = [{}]
        if self.samples:
            rng = np.random.default_rng(self.seed)
            draws = [{k: _draw(rng, dist, args) for k, (dist, args) in self.random.items()} for _ in range(self.samples)]
        out: list[Point] = []
        for s in range(len(self.scenarios)):
            for g in grid:
                for d in draws:
                    values = {**g, **d}
                    overrides = {**self.fixed, **values}
                    for dst, src in self.link.items():
                        overrides[dst] = values[src]
                    out.append(Point(f"{len(out):05d}", s, values, overrides))
        return out

    def fingerprint(self, extra: bytes = b"") -> str:
        """Identifies the expanded design (and, through ``extra``, the files it runs)."""
        design = [(str(self.scenarios[p.scenario]), p.overrides) for p in self.points()]
        return hashlib.sha256(json.dumps(design, sort_keys=True, default=repr).encode() + extra).hexdigest()[:16]


def _draw(rng, dist: str, args: list) -> Any:
    if dist == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if dist == "normal":
        return float(rng.normal(args[0], args[1]))
    return args[int(rng.integers(len(args)))]  # choice


def _scalar_ok(v: Any) -> bool:
    return isinstance(v, (bool, int, float, str)) and not (isinstance(v, float) and not math.isfinite(v))


def load_campaign(path: Path | str) -> Campaign:
    """Read and structurally validate a campaign file; raise InputError listing every problem."""
    path = Path(path).resolve()
    doc = _read(path)
    errors: list[str] = []

    def err(key: str, msg: str) -> None:
        errors.append(f"{path}: {key}: {msg}")

    for k in doc:
        if k not in TOP_KEYS:
            err(k, f"unknown key '{k}'{suggest(k, TOP_KEYS)}; allowed: {', '.join(TOP_KEYS)}")
    scenarios = _scenarios(doc, path, err)
    fixed, set_tab = _fixed(doc, err)
    grid = _grid(doc, err)
    random, samples, seed = _random(doc, err)
    for k in set(grid) & set(random):
        err(f"random.\"{k}\"", "is also swept in [grid]; sweep each key in one table only")
    for k in (set(grid) | set(random)) & set(fixed):
        err(f"set.{k}" if k in set_tab else k.split(".", 1)[1], f"'{k}' is also swept; give it one value or sweep it, not both")
    swept = list(grid) + list(random)
    link = _link(doc, swept, fixed, err)
    timeout = doc.get("timeout", DEFAULT_TIMEOUT)
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
        err("timeout", f"expected a number of seconds > 0, got {timeout!r}")
        timeout = DEFAULT_TIMEOUT
    keep = doc.get("keep", "none")
    if keep not in KEEP:
        err("keep", f"expected one of {', '.join(repr(k) for k in KEEP)}, got {keep!r}{suggest(str(keep), KEEP)}")
        keep = "none"
    plots = _plots(doc, swept, err)
    name = doc.get("name", path.stem)
    if not isinstance(name, str) or not name:
        err("name", f"expected a string, got {name!r}")
        name = path.stem
    if errors:
        if len(errors) == 1:
            raise InputError(errors[0])
        raise InputError(f"{path}: invalid campaign ({len(errors)} problems):\n" + "\n".join(f"  - {e}" for e in errors))
    return Campaign(path, name, str(doc.get("description", "")), scenarios, fixed, grid, random, samples, seed,
                    link, float(timeout), keep, plots)


def _read(path: Path) -> dict:
    if not path.is_file():
        raise InputError(f"{path}: campaign file does not exist{missing_hint(path)}")
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None


def _scenarios(doc: dict, path: Path, err) -> list[Path]:
    scen_raw = doc.get("scenarios")
    scenarios: list[Path] = []
    if not (isinstance(scen_raw, list) and scen_raw and all(isinstance(s, str) for s in scen_raw)):
        err("scenarios", f"expected a non-empty list of scenario file names, got {scen_raw!r}")
        return scenarios
    for j, s in enumerate(scen_raw):
        p = (path.parent / s).resolve()
        if not p.is_file():
            err(f"scenarios[{j}]", f"scenario file '{p}' does not exist")
        scenarios.append(p)
    if len(set(scenarios)) != len(scenarios):
        err("scenarios", "names the same scenario file more than once")
    return scenarios


def _fixed(doc: dict, err) -> tuple[dict[str, Any], dict]:
    """(key -> value for every run, the [set] table as written)."""
    fixed: dict[str, Any] = {}
    for k in ("stop_time", "step"):
        if k in doc:
            v = doc[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                err(k, f"expected a number > 0 (s), got {v!r}")
            else:
                fixed[f"simulation.{k}"] = float(v)
    set_tab = _table(doc, "set", "a table of key = value", err)
    for k, v in set_tab.items():
        if not _scalar_ok(v):
            err(f"set.{k}", f"expected a number, boolean or string, got {v!r}")
        fixed[k] = v
    return fixed, set_tab


def _table(doc: dict, name: str, expected: str, err) -> dict:
    """The campaign file's table ``name`` ({} if absent); anything else is an error naming it."""
    tab = doc.get(name, {})
    if not isinstance(tab, dict):
        err(name, f"expected {expected}, got {tab!r}")
        return {}
    return tab


def _grid(doc: dict, err) -> dict[str, list]:
    grid: dict[str, list] = {}
    grid_tab = _table(doc, "grid", "a table of key = [values]", err)
    for k, v in grid_tab.items():
        if not (isinstance(v, list) and v and all(_scalar_ok(x) for x in v)):
            err(f"grid.\"{k}\"", f"expected a non-empty list of numbers, booleans or strings, got {v!r}")
        elif len(set(map(repr, v))) != len(v):
            err(f"grid.\"{k}\"", f"lists a value more than once: {v!r}")
        else:
            grid[k] = list(v)
    return grid


def _random(doc: dict, err) -> tuple[dict[str, tuple[str, list]], int, int]:
    """(key -> (distribution, arguments), samples, seed) of the [random] table."""
    random: dict[str, tuple[str, list]] = {}
    rnd = _table(doc, "random", "a table", err)
    if not rnd:
        return random, 0, 0
    samples, seed = rnd.get("samples"), rnd.get("seed", 0)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        err("random.samples", f"expected a whole number >= 1, got {samples!r}")
        samples = 0
    if isinstance(seed, bool) or not isinstance(seed, int):
        err("random.seed", f"expected an integer, got {seed!r}")
        seed = 0
    for k, v in rnd.items():
        if k not in ("samples", "seed"):
            dist = _distribution(f"random.\"{k}\"", v, err)
            if dist is not None:
                random[k] = dist
    if samples and not random:
        err("random", "samples given but no key with a distribution")
    return random, samples, seed


def _distribution(key: str, v: Any, err) -> tuple[str, list] | None:
    if not (isinstance(v, dict) and len(v) == 1):
        err(key, f"expected one distribution, e.g. {{ uniform = [lo, hi] }}, {{ normal = [mean, sd] }} or {{ choice = [a, b, ...] }}; got {v!r}")
        return None
    (dist, args), = v.items()
    if dist not in DISTRIBUTIONS:
        err(key, f"unknown distribution '{dist}'{suggest(dist, DISTRIBUTIONS)}; expected one of {', '.join(DISTRIBUTIONS)}")
    elif dist == "choice":
        if isinstance(args, list) and args and all(_scalar_ok(x) for x in args):
            return dist, args
        err(key, f"choice: expected a non-empty list of values, got {args!r}")
    elif not (isinstance(args, list) and len(args) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in args)):
        err(key, f"{dist}: expected two numbers, got {args!r}")
    elif dist == "uniform" and not args[0] < args[1]:
        err(key, f"uniform: expected [lo, hi] with lo < hi, got {args!r}")
    elif dist == "normal" and not args[1] > 0:
        err(key, f"normal: expected [mean, sd] with sd > 0, got {args!r}")
    else:
        return dist, [float(x) for x in args]
    return None


def _link(doc: dict, swept: list[str], fixed: dict[str, Any], err) -> dict[str, str]:
    link: dict[str, str] = {}
    link_tab = _table(doc, "link", 'a table of key = "swept key"', err)
    for k, v in link_tab.items():
        if not isinstance(v, str) or v not in swept:
            err(f"link.\"{k}\"", f"expected the name of a swept key{suggest(str(v), swept)}; swept: {', '.join(swept) or '(none)'}")
        elif k in swept or k in fixed:
            err(f"link.\"{k}\"", "is also swept or set; a linked key takes its value from another key only")
        else:
            link[k] = v
    return link


def _plots(doc: dict, swept: list[str], err) -> list[PlotSpec]:
    plots: list[PlotSpec] = []
    plots_raw = doc.get("plots", [])
    if not (isinstance(plots_raw, list) and all(isinstance(p, dict) for p in plots_raw)):
        err("plots", "expected [[plots]] tables")
        plots_raw = []
    for j, p in enumerate(plots_raw):
        key = f"plots[{j}]"
        for k in p:
            if k not in PLOT_KEYS:
                err(f"{key}.{k}", f"unknown key '{k}'{suggest(k, PLOT_KEYS)}; allowed: {', '.join(PLOT_KEYS)}")
        metric, x, y = p.get("metric"), p.get("x"), p.get("y")
        if not isinstance(metric, str):
            err(f"{key}.metric", f"expected a metric column name such as 'rate_fitness.p', got {metric!r}")
        for axis, v in (("x", x), ("y", y)):
            if (v is not None or axis == "x") and v not in swept:
                err(f"{key}.{axis}", f"expected a swept key{suggest(str(v), swept)}; swept: {', '.join(swept) or '(none)'}")
        if x is not None and x == y:
            err(f"{key}.y", "x and y must be different keys")
        within = p.get("within")
        if within is not None and not (isinstance(within, list) and len(within) == 2
                                       and all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in within) and within[0] <= within[1]):
            err(f"{key}.within", f"expected [lo, hi] with lo <= hi, got {within!r}")
            within = None
        title = p.get("title", f"{metric}" if isinstance(metric, str) else "")
        file = p.get("file", f"{j + 1:02d}_{str(metric).replace('.', '_')}.png")
        if isinstance(metric, str) and x in swept and (y is None or y in swept):
            plots.append(PlotSpec(metric, x, y, str(title), str(file), tuple(within) if within else None))
    return plots
