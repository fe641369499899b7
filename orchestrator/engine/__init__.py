"""The co-simulation engine, in libcosim's split:

* :mod:`.plan`: orders, delays and the signal layout (no FMU needed);
* :mod:`.algorithm`: the fixed-step algorithm, the one FMI call sequence;
* :mod:`.manipulators`: the faults on connections;
* :mod:`.observers`: recorder (with the divergence check) and profiler;
* :mod:`.execution`: runs them for one system, start to end.
"""
from .execution import Execution, ExecutionResult
from .plan import Plan, init_order, make_plan, stepping_order, time_at

__all__ = ["Execution", "ExecutionResult", "Plan", "init_order", "make_plan", "stepping_order", "time_at"]
