"""The signal policy (uavcosim.interrupts): raised at once in start-up, deferred while FMUs are
in use, acted on at a boundary, a second signal left to the default action, handlers restored."""
from __future__ import annotations

import os
import signal

import pytest

from uavcosim import interrupts
from uavcosim.interrupts import Interrupted


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_in_start_up_a_signal_raises_at_once_with_its_exit_code(sig, code):
    before = signal.getsignal(sig)
    with pytest.raises(Interrupted) as e, interrupts.handled():
        os.kill(os.getpid(), sig)
        for _ in range(1000):  # the handler runs between bytecodes
            pass
    assert e.value.exit_code == code and str(e.value) == f"interrupted by {signal.Signals(sig).name} during start-up"
    assert signal.getsignal(sig) is before


def test_a_command_without_fmus_in_this_process_says_where_the_signal_came():
    with pytest.raises(Interrupted, match="^interrupted by SIGINT while the campaign ran$"), interrupts.handled():
        with interrupts.immediate("while the campaign ran"):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                pass
    assert interrupts.STOP.where == "during start-up"  # restored (by immediate, then reset by handled)


def test_while_fmus_are_in_use_a_signal_only_sets_the_flag_until_a_boundary():
    with interrupts.handled() as stop:
        with interrupts.deferred():
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):
                pass
            assert stop.signum == signal.SIGTERM
            assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # a second one ends the process
            with pytest.raises(Interrupted, match="interrupted by SIGTERM at the boundary"):
                interrupts.check("at the boundary")
    assert interrupts.STOP.signum == signal.SIGTERM  # the CLI reads it after the run


def test_without_handlers_nothing_is_flagged():
    with interrupts.handled():
        pass
    interrupts.STOP.signum = 0
    interrupts.check("anywhere")  # no signal: nothing raised
