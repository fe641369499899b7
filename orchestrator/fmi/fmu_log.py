"""What an instance keeps of its FMU's log messages, for the messages of failed and ended runs.

Every log category is switched on at the FMU: ``fmi2SetDebugLogging(c, true, 0, NULL)``, which
FMI 2.0 (and 3.0) defines as "all categories". An FMU files its messages under categories of its
own choosing, or none: pythonfmu's "Fatal py exception encountered" (the text of an exception its
Python code raised) has a NULL category, which any list of names filters out, so asking for the
four ``logStatus*`` categories (as we did) silenced it, and even the list of every declared
category does. The level is filtered here instead: :class:`FmuLog` keeps the last messages of
any level and, apart, the last problems (WARNING, DISCARD, ERROR, FATAL), so a chatty FMU's OK
messages never push the error lines out of the failure message.
"""
from __future__ import annotations

import collections
import itertools

PROBLEM_LABELS = ("[WARNING]", "[DISCARD]", "[ERROR]", "[FATAL]")


class FmuLog:
    """The last ``maxlen`` messages (text like ``"[ERROR] ..."``) of every level, plus the last
    ``maxlen`` problems; iterates over both in the order they were logged."""

    def __init__(self, maxlen: int):
        self.maxlen = maxlen
        self._seq = itertools.count()
        self._recent: collections.deque = collections.deque(maxlen=maxlen)
        self._problems: collections.deque = collections.deque(maxlen=maxlen)

    def append(self, text: str) -> None:
        entry = (next(self._seq), text)
        self._recent.append(entry)
        if text.startswith(PROBLEM_LABELS):
            self._problems.append(entry)

    def _merged(self) -> list[tuple[int, str]]:
        return sorted(dict(itertools.chain(self._problems, self._recent)).items())

    def __iter__(self):
        return (text for _, text in self._merged())

    def __reversed__(self):
        return (text for _, text in reversed(self._merged()))

    def __len__(self) -> int:
        return len(self._merged())

    def __bool__(self) -> bool:
        return bool(self._recent)

    def __eq__(self, other) -> bool:
        return isinstance(other, FmuLog) and list(self) == list(other)

    def problems(self) -> list[str]:
        """The problems kept (at WARNING or worse), oldest first."""
        return [text for _, text in self._problems]
