"""The campaigns of the reports that fly noise seeds (``flight``, ``flight-faults``): each design
written as a campaign file (docs/campaigns.md), run by the campaign engine, read back as rows.

The reports of this package share one shape, imports going one way only:
manifest -> campaigns (this module) -> data -> statistics -> figures, document -> the report.
This module knows no report: it takes designs and gives rows.
"""
from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import api
from ..campaign import table
from ..errors import InputError
from ..fmi.model_description import read_model_description


@dataclass(frozen=True)
class Design:
    """One campaign: its scenarios (scheme, template, file) times its grid, with ``fixed``
    overrides for every run (the campaign file's ``[set]``) and ``link``ed keys."""

    scenarios: list[tuple[str, str, Path]]
    grid: dict[str, list]
    fixed: dict = field(default_factory=dict)
    link: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return len(self.scenarios) * math.prod(len(v) for v in self.grid.values())


@dataclass
class CampaignRows:
    name: str
    file: Path
    rows: list[dict]
    wall_s: float | None  # when it ran (with --reuse: as the earlier report measured it, if it did)
    scheme_of: dict[str, tuple[str, str]]  # scenario name -> (scheme, scenario template)
    reused: bool = False
    fixed: dict = field(default_factory=dict)  # the [set] overrides every row flew


@dataclass(frozen=True)
class Runner:
    """How a report runs its campaigns: where, with what, and what it says."""

    runs_dir: Path
    prefix: str  # file and folder names: <prefix>_<campaign name>
    source: Path  # the manifest, named in each campaign file's first line
    setting: str  # the report's --setting, named there too
    workers: int
    timeout: float
    stop_time: float | None
    reuse: bool = False
    builder: object = None
    fmu_dir: object = None
    log: object = print
    show_progress: bool = True


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    return "[" + ", ".join(toml_value(x) for x in v) + "]"


def write_campaign_file(path: Path, name: str, d: Design, run: Runner) -> Path:
    """A campaign file (docs/campaigns.md) for the engine: the scenarios by absolute path."""
    lines = [f"# written by uavcosim report --setting {run.setting} from {run.source}", f"name = {toml_value(name)}",
             f"scenarios = {toml_value([str(s) for _, _, s in d.scenarios])}", f"timeout = {run.timeout!r}", 'keep = "none"']
    if run.stop_time is not None:
        lines.append(f"stop_time = {run.stop_time!r}")
    for section, values in (("set", d.fixed), ("grid", d.grid), ("link", d.link)):
        if values:
            lines.append(f"[{section}]")
            lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in values.items()]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run_designs(designs: dict[str, Design], run: Runner) -> dict[str, CampaignRows]:
    """Every design through the campaign engine (or, with ``run.reuse``, the rows a previous
    report left in ``run.runs_dir``), in order."""
    from ..campaign.engine import run_campaign

    out = {}
    timing = run.runs_dir.parent / "timing.json"  # the earlier report's phases, for --reuse
    earlier = json.loads(timing.read_text()) if run.reuse and timing.is_file() else {}
    for name, d in designs.items():
        scheme_of = {api.load_scenario(p).name: (scheme, t) for scheme, t, p in d.scenarios}
        file, folder = run.runs_dir / f"{run.prefix}_{name}.toml", run.runs_dir / f"{run.prefix}_{name}"
        t0 = time.perf_counter()
        if run.reuse:
            rows = sorted(table.read_journal(folder).values(), key=lambda r: r["run_id"])
            if len(rows) != d.size:
                raise InputError(f"{folder}: {len(rows)} rows, expected {d.size}; run the report without --reuse")
        else:
            if folder.exists():
                shutil.rmtree(folder)  # a fresh report: never mix rows of an older tree or design
            write_campaign_file(file, f"{run.prefix}_{name}", d, run)
            run.log(f"{run.setting}: campaign {name}: {d.size} flights ({len(d.scenarios)} scenarios x {d.size // len(d.scenarios)} points)")
            rows = run_campaign(file, folder, workers=run.workers, fmu_dir=run.fmu_dir, show_progress=run.show_progress,
                                make_plots=False, builder=run.builder).rows
        out[name] = CampaignRows(name, file, rows, earlier.get(f"campaign {name}") if run.reuse else time.perf_counter() - t0,
                                 scheme_of, reused=run.reuse, fixed=dict(d.fixed))
    return out


def rows_of(c: CampaignRows, scheme: str, template: str | None = None) -> list[dict]:
    return [r for r in c.rows if c.scheme_of.get(r["scenario"], ("", ""))[0] == scheme
            and (template is None or c.scheme_of[r["scenario"]][1] == template)]


def same(a, b) -> bool:
    """Equal, NaN equal to NaN (a metric with no value is NaN in a row and in metrics.json)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def scenario_parameter(scenario: Path, key: str, fmu_dir=None) -> tuple[object, str]:
    """(value, where from) of ``comp.var`` in ``scenario``: as the scenario sets it ("scenario"),
    else the FMU's start value ("FMU default"); (None, why) if neither."""
    sc = api.load_scenario(scenario)
    comp, _, var = key.partition(".")
    spec = sc.components.get(comp)
    if spec is None:
        return None, f"no component '{comp}'"
    values = spec.start_values()
    if var in values:
        return values[var], "scenario"
    name = spec.variables.get(var, var)
    try:
        md = read_model_description(spec.resolve_fmu(fmu_dir))
    except InputError as exc:  # the report still says what it could not read
        return None, f"FMU not readable: {exc}"
    v = next((v for v in md.modelVariables if v.name == name), None)
    return (None, f"no variable '{name}' in {spec.fmu}") if v is None else (v.start, "FMU default")


def set_options(row_or_values: dict, keys) -> str:
    """``--set KEY=VALUE`` for each of ``keys`` in ``row_or_values`` (integers without a point)."""
    return " ".join(f"--set {k}={v}" if isinstance(v, int) and not isinstance(v, bool) else f"--set {k}={v!r}"
                    for k, v in ((k, row_or_values[k]) for k in keys if k in row_or_values))


def relative(p: Path) -> Path:
    """``p`` relative to the working folder when it is inside it (as a user types it)."""
    try:
        return p.relative_to(Path.cwd())
    except ValueError:
        return p
