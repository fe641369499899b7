"""Manipulators: the scenario's faults, set on the connections they act on.

libcosim's "manipulator" idea: something that changes a value on its way from one component to
another. The fault types themselves (pure transforms with a schedule) are in
:mod:`uavcosim.faults`; this module only instantiates them per faulted input.
"""
from __future__ import annotations

from collections.abc import Callable

from .. import faults as _faults
from ..system import System

Apply = Callable[[int, float, float], float]  # (k, t, clean value) -> value delivered


class Manipulators:
    """Every fault of a scenario, grouped by the (consumer, FMU input) it sits on."""

    def __init__(self, system: System):
        self.system = system
        self.by_input: dict[tuple[str, str], list] = {}
        for f in system.scenario.faults:
            cd, vd = system.var(f.dst)
            self.by_input.setdefault((cd.name, vd.name), []).append(f)
        self.faults: list[_faults.Fault] = []  # instantiated, in the order the inputs are wired

    def on(self, component: str, var, ratio: int) -> Apply | None:
        """The transform for one connected input (None if no fault sits on it); fresh state per call."""
        specs = self.by_input.get((component, var.name))
        if not specs:
            return None
        sc = self.system.scenario
        objs = [_faults.from_spec(f, sc.start_time, sc.step, ratio, target=f"{component}.{var.role}") for f in specs]
        self.faults += objs
        return objs[0].apply if len(objs) == 1 else _faults.FaultChain(objs).apply

    def events(self) -> list[dict]:
        """Every fault's event log, by time."""
        return sorted((e for f in self.faults for e in f.log), key=lambda e: e["time"])
