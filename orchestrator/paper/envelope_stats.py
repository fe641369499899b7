"""The fault envelope's statistics: pure functions of counts and rows, no files, no runs.

A flight that did not fly to the end (crashed or lost) counts as a crash: the *crash share* of
a cell is that share of its seeds, with Wilson's score interval (Wilson 1927; it keeps its
coverage at shares near 0 and 1 and at 20-40 seeds, where the normal approximation does not).
The difference of two schemes' shares gets Newcombe's hybrid score interval (Newcombe 1998,
method 10), built from the two Wilson intervals. A combination *flies* a case when at least the
manifest's share (95 %) of its seeds flew to the end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

from . import flight_stats as st


def z_of(confidence: float) -> float:
    """The two-sided standard-normal quantile: 1.95996 for 0.95."""
    return NormalDist().inv_cdf(0.5 + confidence / 2.0)


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson's score interval of a share k/n, as fractions in [0, 1]; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    z = z_of(confidence)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def newcombe(k1: int, n1: int, k2: int, n2: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(d, lo, hi): the difference of two shares d = k1/n1 - k2/n2 and Newcombe's hybrid score
    interval, as fractions."""
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson(k1, n1, confidence)
    l2, u2 = wilson(k2, n2, confidence)
    d = p1 - p2
    return d, d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)


@dataclass(frozen=True)
class CellStats:
    n: int
    crashed: int  # crashed or lost: did not fly to the end
    lo: float  # % (Wilson)
    hi: float  # %
    fitness: st.Summary  # Table 6 average over the flights that flew
    flags: dict[str, int]  # crash flag name (or lost status) -> flights
    crash_time: st.Summary  # s, over the flights that did not fly to the end

    @property
    def share(self) -> float | None:
        return 100.0 * self.crashed / self.n if self.n else None

    def flies(self, threshold: float) -> bool:
        """At least ``threshold`` % of the seeds flew to the end."""
        return self.n > 0 and 100.0 * (self.n - self.crashed) / self.n >= threshold


def cell_stats(rows: list[dict], flag_column: str, flag_names: dict[int, str], fitness: str, confidence: float = 0.95) -> CellStats:
    oc = st.outcomes(rows, flag_column, flag_names)
    bad = oc.crashed + oc.lost
    lo, hi = wilson(bad, oc.n, confidence)
    ends = [st.end_time(r) for r in rows if r.get("status") != "complete"]
    return CellStats(oc.n, bad, 100.0 * lo, 100.0 * hi, st.summarize(st.column(st.flown(rows), fitness)),
                     oc.by_flag | oc.by_status, st.summarize(ends))


def lowest_flown(levels: list[float], stats: dict[float, CellStats], threshold: float) -> float | None:
    """The lowest level down to which every level flies, from the highest (``levels`` highest
    first); None when the highest does not fly. A level below a gap does not count: the envelope
    is what flies without a hole above it."""
    low = None
    for level in levels:
        s = stats.get(level)
        if s is None or not s.flies(threshold):
            break
        low = level
    return low


def fmt_share(s: CellStats) -> str:
    """``k/n = share % [lo, hi]``."""
    if s.n == 0:
        return "—"
    return f"{s.crashed}/{s.n} = {s.share:.0f} % [{s.lo:.0f}, {s.hi:.0f}]"


def fmt_pct(level: float | None) -> str:
    return "none" if level is None else f"{100 * level:g} %"


@dataclass(frozen=True)
class Split:
    """A level at which one scheme flies and the other does not."""

    level: float
    flies: str  # the scheme that flies
    fails: str
    diff: tuple[float, float, float]  # crash share of ``fails`` - of ``flies``: (d, lo, hi) in %

    @property
    def significant(self) -> bool:
        return self.diff[1] > 0.0


def splits(levels: list[float], a: dict[float, CellStats], b: dict[float, CellStats], names: tuple[str, str],
           threshold: float, confidence: float = 0.95) -> list[Split]:
    """The levels at which exactly one of two schemes flies, with the margin of their crash
    shares (Newcombe's interval of the failing scheme's share minus the flying one's)."""
    out = []
    for level in levels:
        sa, sb = a.get(level), b.get(level)
        if sa is None or sb is None or sa.n == 0 or sb.n == 0 or sa.flies(threshold) == sb.flies(threshold):
            continue
        (good, gs), (bad, bs) = ((names[0], sa), (names[1], sb)) if sa.flies(threshold) else ((names[1], sb), (names[0], sa))
        d = newcombe(bs.crashed, bs.n, gs.crashed, gs.n, confidence)
        out.append(Split(level, good, bad, tuple(100.0 * x for x in d)))
    return out


def fmt_split(s: Split) -> str:
    word = "beyond the noise" if s.significant else "within the noise (the interval includes 0)"
    return (f"{fmt_pct(s.level)}: {s.fails.upper()} crashes {s.diff[0]:.0f} % more often "
            f"[{s.diff[1]:.0f}, {s.diff[2]:.0f}], {word}")


def option_steps(lowest: list[tuple[str, float | None]]) -> list[tuple[str, float | None, float | None]]:
    """(option set, lowest level before it, with it) for each cumulative step of ``lowest``
    ((set name, its lowest flown level) in the manifest's order)."""
    return [(name, lowest[i - 1][1], low) for i, (name, low) in enumerate(lowest) if i > 0]


def lowered(before: float | None, after: float | None) -> bool:
    """The option lowered the lowest flown level (None: not even the highest flies)."""
    if after is None:
        return False
    return before is None or after < before
