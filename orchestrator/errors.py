"""Errors that reach the user as a message, never as a traceback."""


class UavcosimError(Exception):
    """Base class: the CLI prints ``str(error)`` and exits with ``exit_code``."""

    exit_code = 1


class InputError(UavcosimError):
    """Bad input (scenario, parameter, FMU, command-line value). The message names the file,
    the key or variable and what was expected; ``problems`` holds every finding when a
    validator raised it (:class:`~uavcosim.problems.Problem` list, else empty)."""

    exit_code = 2

    def __init__(self, message: str, problems=None):
        super().__init__(message)
        self.problems = list(problems or [])


class RunError(UavcosimError):
    """A run that started but could not finish (an FMU returned an error, the results could not
    be written). Whatever was computed up to the failure is kept and marked incomplete."""

    exit_code = 1


class ComponentDiverged(RunError):
    """A component detected a divergence itself: a failed FMI call whose logged message says so
    (the convention: the word "diverged" or "divergence" in a DISCARD/ERROR/FATAL message of
    that call, as our plant's and controllers' guards log). The run ends ``diverged``."""

    exit_code = 3

    def __init__(self, message: str, component: str, t: float):
        super().__init__(message)
        self.component, self.t = component, t


class Terminated(RunError):
    """A component ended the simulation: FMI 2.0 ``fmi2DoStep`` returned fmi2Discard and
    ``fmi2GetBooleanStatus(fmi2Terminated)`` is true, or FMI 3.0 ``fmi3DoStep`` returned
    ``terminateSimulation = true``. ``t`` is the time the component reached (FMI 2.0:
    ``fmi2LastSuccessfulTime``, else the start of that step; FMI 3.0: the end of the completed
    step). The run ends ``terminated``: every row up to the start of that macro step, then one at
    ``t`` with the component's outputs read there, or, when it stayed at t_k, its outputs read into
    the row at t_k (engine/execution.py); not a failure (exit 0).
    The message names the component."""

    exit_code = 0

    def __init__(self, message: str, component: str | None = None, t: float | None = None):
        super().__init__(message)
        self.component, self.t = component, t
