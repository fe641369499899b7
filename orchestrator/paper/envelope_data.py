"""The fault envelope's data: the campaigns of both stages and their rows sorted into cells.

A *cell* is one fault case (a level, a rotor's share, the profile) x option set x scheme x
rotational drag; its rows are its flights, one per noise seed. Stage 1 flies every cell with the
manifest's seeds; stage 2 flies the next seeds in the cells whose stage-1 crash share lies
strictly between the bounds (an adaptive second stage: the seeds go where the share is uncertain).

Layer "data" of the reports' shape (manifest -> campaigns -> data -> statistics -> document).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import flight_stats as st
from .campaigns import CampaignRows, Design, Runner, relative, run_designs, set_options
from .envelope_manifest import EnvelopeManifest, Family, OptionSet


@dataclass(frozen=True)
class Group:
    """Option sets flown by one campaign: the same files; ``axis`` their one differing key (a grid
    axis), or None for a set alone (its overrides in the campaign's [set])."""

    sets: tuple[OptionSet, ...]
    axis: str | None

    @property
    def name(self) -> str:
        return "_".join(o.name for o in self.sets)

    def option_set(self, row: dict) -> OptionSet:
        return self.sets[0] if self.axis is None else next(o for o in self.sets if o.fixed[self.axis] == row.get(self.axis))


@dataclass(frozen=True)
class Cell:
    family: str
    case: float | None  # the family's swept value (an effectiveness share), None for the profile
    options: str  # option set name
    scheme: str
    drag: float


@dataclass
class EnvelopeData:
    campaigns: dict[str, CampaignRows]
    plan: dict[str, tuple[Family, Group]]  # campaign name (both stages) -> what it flies
    cells: dict[Cell, list[dict]] = field(default_factory=dict)
    phases: dict[str, float] = field(default_factory=dict)


def groups(m: EnvelopeManifest) -> list[Group]:
    """The option sets, grouped into campaigns: sets with the same files and the same single key."""
    by: dict[tuple, list[OptionSet]] = {}
    for o in m.option_sets:
        by.setdefault((o.files, tuple(sorted(o.fixed))), []).append(o)
    out = []
    for (_, keys), sets in by.items():
        if len(keys) == 1 and len(sets) > 1:
            out.append(Group(tuple(sets), keys[0]))
        else:
            out += [Group((o,), None) for o in sets]
    return out


def _design(m: EnvelopeManifest, f: Family, g: Group, schemes: list[str], values: dict[str, list], seeds: list[int]) -> Design:
    files = g.sets[0].files
    scenarios = [(s, f.scenario, m.scenario(f.scenario, s, files)) for s in schemes]
    grid = {k: v for k, v in values.items() if k} | {m.seed_key: seeds}
    fixed = dict(f.fixed) | (dict(g.sets[0].fixed) if g.axis is None else {})
    return Design(scenarios, grid, fixed, {k: f.key for k in f.also})


def stage1(m: EnvelopeManifest) -> tuple[dict[str, Design], dict[str, tuple[Family, Group]]]:
    designs, plan = {}, {}
    for f in m.families:
        for g in groups(m):
            name = f"{f.name}_{g.name}"
            values = {f.key: f.values, g.axis: [o.fixed[g.axis] for o in g.sets] if g.axis else None, m.drag_key: m.drag}
            designs[name] = _design(m, f, g, m.schemes, {k: v for k, v in values.items() if k and v}, m.seeds(1))
            plan[name] = (f, g)
    return designs, plan


def cell_of(m: EnvelopeManifest, c: CampaignRows, f: Family, g: Group, row: dict) -> Cell:
    return Cell(f.name, row.get(f.key) if f.key else None, g.option_set(row).name, c.scheme_of[row["scenario"]][0], row.get(m.drag_key))


def sort_cells(m: EnvelopeManifest, campaigns: dict[str, CampaignRows], plan: dict) -> dict[Cell, list[dict]]:
    cells: dict[Cell, list[dict]] = {}
    for name, c in campaigns.items():
        f, g = plan[name]
        for r in c.rows:
            cells.setdefault(cell_of(m, c, f, g, r), []).append(r)
    return cells


def uncertain(m: EnvelopeManifest, rows: list[dict]) -> bool:
    """Stage 1's crash share (crashed or lost) lies strictly between the adaptive bounds."""
    share = st.outcomes(rows, m.crash_flag, m.crash_flags).not_flown_share
    return share is not None and m.between[0] < share < m.between[1]


def stage2(m: EnvelopeManifest, campaigns: dict[str, CampaignRows], plan: dict) -> tuple[dict[str, Design], dict]:
    """For each stage-1 campaign with uncertain cells: one campaign over the next seeds, its
    scenarios the schemes and its grid the values those cells have (a cell outside them that the
    product also covers gets the seeds as well: more data, never less)."""
    designs, more = {}, {}
    if m.extra_seeds == 0:
        return designs, more
    for name, c in campaigns.items():
        f, g = plan[name]
        cells = sort_cells(m, {name: c}, plan)
        need = [k for k, rows in cells.items() if uncertain(m, rows)]
        if not need:
            continue
        schemes = [s for s in m.schemes if any(k.scheme == s for k in need)]
        picked = [r for k in need for r in cells[k]]
        values = {}
        for key, options in ((f.key, f.values), (g.axis, [o.fixed[g.axis] for o in g.sets] if g.axis else []), (m.drag_key, m.drag)):
            if key:
                have = {r.get(key) for r in picked}
                values[key] = [v for v in options if v in have]
        designs[f"{name}_more"] = _design(m, f, g, schemes, values, m.seeds(2))
        more[f"{name}_more"] = (f, g)
    return designs, more


def run_envelope(m: EnvelopeManifest, runs_dir: Path, *, reuse: bool, builder=None, fmu_dir=None, log=print,
                 show_progress: bool = True) -> EnvelopeData:
    """Both stages through the campaign engine (or, with ``reuse``, a previous report's rows)."""
    import time

    run = Runner(runs_dir, "faults", m.path, "flight-faults", m.workers, m.timeout, m.stop_time, reuse=reuse,
                 builder=builder, fmu_dir=fmu_dir, log=log, show_progress=show_progress)
    designs, plan = stage1(m)
    t0 = time.perf_counter()
    campaigns = run_designs(designs, run)
    t1 = time.perf_counter()
    designs2, plan2 = stage2(m, campaigns, plan)
    campaigns |= run_designs(designs2, run)
    plan |= plan2
    data = EnvelopeData(campaigns, plan, sort_cells(m, campaigns, plan))
    if not reuse:
        data.phases = {"stage 1": t1 - t0, "stage 2": time.perf_counter() - t1}
        data.phases |= {f"campaign {k}": c.wall_s for k, c in campaigns.items() if c.wall_s is not None}
    return data


def replay_command(m: EnvelopeManifest, data: EnvelopeData, campaign: str, row: dict) -> str:
    """``uavcosim run SCENARIO --set ...``: the row's flight again (the campaign's [set], its swept
    and linked keys, the seed)."""
    c = data.campaigns[campaign]
    f, g = data.plan[campaign]
    scheme = c.scheme_of[row["scenario"]][0]
    values = dict(c.fixed) | {k: row[k] for k in row if k in (f.key, g.axis, m.drag_key, m.seed_key)}
    values |= {k: row[f.key] for k in f.also if f.key in row}
    stop = f" --stop-time {m.stop_time:g}" if m.stop_time is not None else ""
    path = relative(m.scenario(f.scenario, scheme, g.sets[0].files))
    return f"uavcosim run {path} {set_options(values, list(values))}{stop}".strip()
