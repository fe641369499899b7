"""How a run ended, in words: its message split into what happened and the FMU's own last lines,
and the one line the live page and the summary end with. Standard library only (the CLI imports
it at start)."""
from __future__ import annotations

FMU_LOG = "FMU log (last messages):"  # how fmi/instance.py's messages introduce the FMU's own lines


def message_parts(message: str) -> tuple[str, list[str]]:
    """A run's message as (what happened, the FMU's last logged lines quoted after it, if any)."""
    head, _, log = (message or "").partition(FMU_LOG)
    return head.strip().rstrip(";").rstrip(), [line.strip() for line in log.splitlines() if line.strip()]


def ending(status: str, message: str) -> str:
    """How a run ended, in one line (the live page's end, and what a caller shows first):
    ``complete``, else the status, what happened and the FMU's last word on it, e.g. ``terminated:
    component 'safety' (FlightSafety.fmu) ended the simulation at t = 14.83 s (...): [WARNING]
    FlightSafety instance 'safety': crash flag 2 (position rate): ...``."""
    if status == "complete":
        return "complete"
    head, log = message_parts(message)
    head = " ".join(head.split())
    return f"{status}: {head}" + (f": {log[-1]}" if log else "")
