"""The consistent start values of a system: what our initialisation sets into every connected input.

Our master initialises in dependency order (:func:`~uavcosim.engine.algorithm.initialise`): each
component's connected inputs get its producers' outputs after those were initialised (an input
whose producer comes later in a cycle keeps its start value), then it leaves initialisation mode.
An engine that propagates nothing at initialisation (libcosim, Ecos) starts from the FMUs' start
values instead; :func:`consistent_inputs` gives it the values ours used, for ``export-ssp`` to write
as the inputs' start values (docs/external-tools.md, "Initial values").
"""
from __future__ import annotations

from typing import Any

from ..fmi.instance import Instance
from ..fmi.instance3 import Instance3
from ..fmi.isolated import isolated
from ..fmi.model_description import is_fmi3
from ..fmi.variable_types import kind
from ..system import System
from . import algorithm
from .manipulators import Manipulators
from .plan import make_layout, make_plan


def consistent_inputs(system: System) -> dict[str, dict[str, Any]]:
    """component -> {FMU variable name: value} of every connected input, as our initialisation set
    it for the scenario's parameters and overrides (the FMUs are instantiated, initialised at
    start_time, and freed; nothing is stepped). Faults are not applied at initialisation, so they
    do not change these values."""
    sc = system.scenario
    plan = make_plan(system)
    layout = make_layout(system, plan)
    insts: dict[str, Instance] = {}
    try:
        for name in sc.components:  # as Execution.run loads them
            cm = system.components[name]
            if sc.isolation_of(name) == "process":
                insts[name] = isolated(cm, False, timeout=sc.step_timeout)
            else:
                insts[name] = (Instance3 if is_fmi3(cm.md) else Instance)(cm, False)
        slots, sig = algorithm.bind(system, layout, insts, Manipulators(system))
        algorithm.initialise(system, plan, insts, slots, layout, sig, sc.start_time, sc.stop_time)
        out: dict[str, dict[str, Any]] = {}
        for name, cp in slots.items():
            values = out.setdefault(name, {})
            for v, d in zip(cp.in_vars, cp.in_dst):
                x = sig.item(int(d))
                values[v.name] = float(x) if kind(v.type) == "float" else (bool(x) if v.type == "Boolean" else int(x))
        return out
    finally:
        for inst in insts.values():
            inst.terminate_and_free()
