"""SSP 1.0 packages: write a scenario's system as an ``.ssp``, and read an ``.ssp`` back as a Scenario.

Writer (:func:`export_ssp`, ``uavcosim export-ssp``): ``SystemStructure.ssd`` plus every
component's FMU under ``resources/<instance>.fmu``. What is in the SSD:

* ``version="1.0"`` and the literal prefixes ``ssd:``/``ssc:``/``ssv:``/``osp:``/``oms:`` (libcosim,
  Ecos and OMSimulator look the elements up by prefixed name, not by namespace);
* one ``ssd:Component`` per instance with a ``ssd:Connector`` for every variable that is
  connected or given a value (kind = FMI causality, ``ssc:Real unit=...`` where the unit is
  known, ``ssc:Integer`` ...), and one inline ``ssv:ParameterSet`` per component, all named
  :data:`PARAMETER_SET` (Ecos applies sets only by one name shared by all components, given at
  ``init(parameter_set=...)``), holding the scenario's values and every connected input's start
  value as our initialisation computed it (:mod:`uavcosim.engine.initial_values`);
* OpenModelica's ``oms:FixedStepMaster`` annotation on the root system (OMSimulator refuses a
  system without it);
* ``ssd:Connections``; ``ssd:Units`` for every unit used (base-unit exponents from the FMUs);
* ``ssd:DefaultExperiment`` start/stop with the OSP annotation
  ``osp:FixedStepAlgorithm baseStepSize`` (libcosim crashes without a base step) and
  ``osp:StepSizeHint`` on multi-rate components.

Faults do not exist in SSP: each scenario fault on a connection becomes an instance of our
FaultBlock FMU (bare name ``FaultBlock``, resolved in the FMU directory like any built
component; the orchestrator never imports ``uavcosim_fmus``) spliced into that connection.
FaultBlock is y = k(t)·u + b(t) over up to four events, so ``gain`` and ``bias`` faults (window or
schedule) are exported; other types are refused with a message. Note that under Jacobi coupling
the spliced block is one more feedthrough stage: one more macro step of delay on that signal.

What the SSD does not carry: the coupling algorithm (external engines step Jacobi-style; a read-back
scenario defaults to Gauss-Seidel like a scenario file), record/metrics/plots, role names (the SSD
uses FMU variable names), ``tolerance`` and ``divergence_bound``.

:mod:`.engine_notes`: what the engines will still do differently (Jacobi coupling, step size
hints, a crash stop, Ecos' accumulated time), printed by ``export-ssp``.

Reader (:mod:`uavcosim.ssp.reader`, used by :mod:`uavcosim.load` for ``*.ssp``; parameter bindings
in :mod:`.bindings`): the package becomes a scenario document that is overridden and validated
exactly like a TOML file's; then :mod:`uavcosim.system` checks it against the FMUs as usual.
Nothing it meets is dropped silently (docs/external-tools.md, "Reading other tools' SSPs").
"""
from .common import FAULT_BLOCK, FAULT_BLOCK_EVENTS, PARAMETER_SET, SSD_NAME
from .reader import read_ssp
from .writer import ExportReport, export_ssp, fault_block_parameters

__all__ = ["FAULT_BLOCK", "FAULT_BLOCK_EVENTS", "PARAMETER_SET", "SSD_NAME", "ExportReport", "export_ssp",
           "fault_block_parameters", "read_ssp"]
