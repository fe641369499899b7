"""The campaign engine's one door into the rest of uavcosim: load a point, check it, build, run.

Everything goes through :mod:`uavcosim.api`: a point's overrides are the API's override keys
(``comp.var``, ``simulation.KEY``, ``faults.NAME.PARAM``, ``faults.NAME.events[I].PARAM``),
applied by its one override path, so a row is exactly ``uavcosim run --set ...`` at that point.
What this module adds is campaign context: messages say which campaign file the values came
from, and a worker runs the FMU files shipped to it (``api.with_fmus``), not a build folder.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from .. import api
from ..errors import InputError
from ..model import Scenario
from ..problems import raise_if_errors


def load_point(scenario: Path | str, overrides: dict[str, Any], *, label: str = "campaign point") -> Scenario:
    """The scenario at ``scenario`` with ``overrides`` applied, structurally validated.

    Raises InputError naming the scenario file, the key and what was expected; ``label`` says
    where the overriding values came from (e.g. the campaign file)."""
    try:
        return api.load_scenario(scenario, overrides=overrides)
    except InputError as exc:
        if not exc.problems:
            raise InputError(f"{label}: {exc}") from None
        labelled = [p if label in p.message else replace(p, message=f"{label}: {p.message}") for p in exc.problems]
        raise_if_errors(labelled, f"{scenario}: invalid scenario")
        raise  # pragma: no cover - an InputError always carries an error


def check_against_fmus(sc: Scenario, fmu_dir=None, *, results_csv: bool = True) -> None:
    """The point's checks that need the FMUs' model descriptions and the plan (no instantiation);
    ``results_csv``: the run will write one (then its size is checked too)."""
    raise_if_errors(api.check_scenario(sc, fmu_dir=fmu_dir, results_csv=results_csv).problems,
                    f"{sc.path}: the point does not fit its FMUs")


def build_components(sc: Scenario, fmu_dir=None, builder: api.ComponentBuilder | None = None) -> dict[str, Path]:
    """Let ``builder`` build (or find up to date) the bare-named components; return component -> FMU file."""
    api.ensure_components(sc, fmu_dir, builder)
    return {name: c.resolve_fmu(fmu_dir).resolve() for name, c in sc.components.items()}


def run_point(scenario: Path | str, overrides: dict[str, Any], fmus: dict[str, str], out_dir: Path | str, *,
              results_csv: bool = True) -> dict[str, Any]:
    """Run one point with each component's FMU at the given local file; return metrics.json's document.

    No build, no plots, no progress output: the campaign has built and shipped the FMUs. Without
    ``results_csv`` (a campaign that keeps no run folder) the run writes none: same metrics. The
    initialisation probe is left out: prepare probed each kind of point once (a probe is a process
    per component, which would cost more than a flight's run); a refused point is a failed row."""
    sc = api.with_fmus(load_point(scenario, overrides), fmus)
    return api.run_scenario(sc, out_dir, api.RunOptions(plots=False, results_csv=results_csv, initialisation_probe=False)).metrics
