"""SIGINT, SIGTERM and SIGHUP end a run as ``interrupted`` (exit 128 + the signal: 130, 143, 129).

Why deferred: a signal handled where it lands (KeyboardInterrupt) would often land inside an FMU
call, which then looks like that FMU failing, and can leave the FMU (or a Python interpreter
inside it) in a state that crashes at exit. So while FMUs are in use and while outputs are
written (:func:`deferred`) the
handler only records the signal; the engine checks :data:`STOP` at each macro-step boundary and
between start-up phases (:func:`check`) and ends the run there, keeping every row. Before any FMU
is loaded (start-up: reading, building, checking) the handler raises :class:`Interrupted` at once,
which the CLI prints as a message, not a traceback.

A second signal of the same kind ends the process at once (the handler restores the default
action); the forked results writer keeps the rows it received. While an FMU call in this process
does not return, the handler cannot run at all: the watchdog (engine/watchdog.py) hears the
signal and, after its grace period (or at once on a second signal), ends the run with its
outputs written.
"""
from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import UavcosimError

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(UavcosimError):
    """The run was ended by a signal; ``exit_code`` is 128 + the signal's number."""

    def __init__(self, signum: int, where: str = ""):
        self.signum = signum
        self.exit_code = 128 + signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}{' ' + where if where else ''}")


class _Stop:
    """The flag the loop checks: ``signum`` of the first signal (0: none); ``immediate``: raise in
    the handler (no FMU in use), saying ``where`` it came."""

    __slots__ = ("signum", "immediate", "where")

    def __init__(self):
        self.signum = 0
        self.immediate = True
        self.where = "during start-up"


STOP = _Stop()


def _handler(signum, frame) -> None:
    if not STOP.signum:
        STOP.signum = signum
    signal.signal(signum, signal.SIG_DFL)  # a second one ends the process (even inside a hanging FMU)
    if STOP.immediate:
        raise Interrupted(signum, STOP.where)


@contextmanager
def handled() -> Iterator[_Stop]:
    """Within: the three signals are handled as the module docstring says; afterwards the previous
    handlers are back. Only the main thread can install handlers; elsewhere this does nothing."""
    previous = {}
    try:
        for s in SIGNALS:
            previous[s] = signal.signal(s, _handler)
    except ValueError:  # not the main thread
        pass
    STOP.signum, STOP.immediate, STOP.where = 0, True, "during start-up"
    try:
        yield STOP
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def immediate(where: str) -> Iterator[None]:
    """Within: a signal raises at once, saying ``where`` (a command with no FMU in this process,
    e.g. a campaign's client, is not 'during start-up' once its runs go)."""
    before = STOP.immediate, STOP.where
    STOP.immediate, STOP.where = True, where
    try:
        yield
    finally:
        STOP.immediate, STOP.where = before


@contextmanager
def deferred() -> Iterator[None]:
    """Within: a signal only sets :data:`STOP`; :func:`check` (or the loop) acts on it."""
    before = STOP.immediate
    STOP.immediate = False
    try:
        yield
    finally:
        STOP.immediate = before


def installed() -> bool:
    """Are our handlers in place (:func:`handled`, the CLI)? Then a signal is the user's wish to
    end the run, which the watchdog (engine/watchdog.py) carries out when an FMU call hangs."""
    return signal.getsignal(signal.SIGTERM) is _handler


def check(where: str) -> None:
    """Raise :class:`Interrupted` if a signal has arrived (at a boundary named by ``where``)."""
    if STOP.signum:
        raise Interrupted(STOP.signum, where)
