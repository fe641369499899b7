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


class Terminated(RunError):
    """A component asked to end the simulation (FMI 3.0: ``fmi3DoStep`` returned
    ``terminateSimulation = true``): the run ends there with status ``terminated``, keeping every
    row up to that time; not a failure (exit 0). The message names the component and the time."""

    exit_code = 0
