"""Errors that reach the user as a message, never as a traceback."""


class UavcosimError(Exception):
    """Base class: the CLI prints ``str(error)`` and exits with ``exit_code``."""

    exit_code = 1


class InputError(UavcosimError):
    """Bad input (scenario, parameter, FMU, command-line value). The message names the file,
    the key or variable and what was expected."""

    exit_code = 2


class RunError(UavcosimError):
    """A run that started but could not finish (an FMU returned an error, the state diverged).
    Whatever was computed up to the failure has been written and is marked incomplete."""

    exit_code = 1
