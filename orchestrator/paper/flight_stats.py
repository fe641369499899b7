"""The flight report's statistics over campaign rows: pure functions, no files, no runs.

A row is one flight (a campaign row: ``status``, ``message``, the swept keys, the flattened
metrics). Its outcome is *flew* (complete), *crashed* (``terminated``: in a flight scenario only
the crash monitor ends a run; the flag that stopped it when the message or the final flag value
names it) or *lost* (any other end: diverged, failed, timeout): the statistics of Tables 6-7 are
over the flights that flew; the others are counted.
"""
from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass

import numpy as np

FLAG_RE = re.compile(r"crash flag (-?\d+)")
END_RE = re.compile(r"at t = ([-+0-9.eE]+) s")
FLAG_NOT_NAMED = "flag not named (terminated)"  # neither the message nor the final value names it


@dataclass(frozen=True)
class Summary:
    """Sample statistics of one number over flights (None when there is no value)."""

    n: int
    mean: float | None
    sd: float | None  # sample standard deviation (ddof 1); None for fewer than two values
    p5: float | None
    p95: float | None


def summarize(values) -> Summary:
    """mean, sd (ddof 1), 5 % and 95 % percentiles (linear interpolation) of the finite values."""
    v = np.array([float(x) for x in values if x is not None and math.isfinite(float(x))], dtype=float)
    if v.size == 0:
        return Summary(0, None, None, None, None)
    sd = float(np.std(v, ddof=1)) if v.size > 1 else None
    p5, p95 = (float(x) for x in np.percentile(v, [5.0, 95.0]))
    return Summary(int(v.size), float(np.mean(v)), sd, p5, p95)


def fmt_summary(s: Summary, digits: int = 2) -> str:
    """``mean ± sd [p5, p95]``, or a dash when there is no value."""
    if s.n == 0:
        return "—"
    sd = "" if s.sd is None else f" ± {s.sd:.{digits}f}"
    return f"{s.mean:.{digits}f}{sd} [{s.p5:.{digits}f}, {s.p95:.{digits}f}]"


@dataclass(frozen=True)
class Outcome:
    kind: str  # "flew" | "crashed" | "lost"
    flag: int | None  # the crash flag (crashed only)
    why: str  # the flag's name, or the status of a lost flight


def outcome(row: dict, flag_column: str, flag_names: dict[int, str]) -> Outcome:
    """What became of one flight: the flag comes from the run's message ("crash flag N (...)"),
    else from the crash monitor's final value in ``flag_column``."""
    status = row.get("status")
    if status == "complete":
        return Outcome("flew", None, "")
    if status == "terminated":
        m = FLAG_RE.search(row.get("message") or "")
        flag = int(m.group(1)) if m else _flag_value(row.get(flag_column))
        if flag:
            return Outcome("crashed", flag, flag_names.get(flag, f"flag {flag}"))
        return Outcome("crashed", None, FLAG_NOT_NAMED)
    return Outcome("lost", None, str(status))


def _flag_value(v) -> int | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return int(round(f)) if math.isfinite(f) and f != 0.0 else None


@dataclass
class Outcomes:
    n: int
    flew: int
    crashed: int
    lost: int
    by_flag: dict[str, int]  # flag name -> crashed flights
    by_status: dict[str, int]  # status -> lost flights

    @property
    def crash_share(self) -> float | None:
        """% of the flights the crash monitor ended."""
        return 100.0 * self.crashed / self.n if self.n else None

    @property
    def not_flown_share(self) -> float | None:
        """% of the flights that did not fly to the end: crashed or lost (a diverged flight is a crash too)."""
        return 100.0 * (self.crashed + self.lost) / self.n if self.n else None


def outcomes(rows: list[dict], flag_column: str, flag_names: dict[int, str]) -> Outcomes:
    kinds = [outcome(r, flag_column, flag_names) for r in rows]
    return Outcomes(len(rows), sum(o.kind == "flew" for o in kinds), sum(o.kind == "crashed" for o in kinds),
                    sum(o.kind == "lost" for o in kinds), dict(Counter(o.why for o in kinds if o.kind == "crashed")),
                    dict(Counter(o.why for o in kinds if o.kind == "lost")))


def flown(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "complete"]


def column(rows: list[dict], name: str) -> list:
    return [r.get(name) for r in rows]


def reproduced(paper: float, ours: Summary) -> bool | None:
    """The paper's value lies inside our 5-95 % range (None: no flight to compare)."""
    return None if ours.n == 0 else ours.p5 <= paper <= ours.p95


def verdict_number(paper: float, ours: Summary, unit: str = "") -> str:
    """Whether the paper's value is inside our 5-95 % range, in words."""
    ok = reproduced(paper, ours)
    if ok is None:
        return "no flight to compare"
    u = f" {unit}" if unit else ""
    if ok:
        return f"reproduced: the paper's {paper:g}{u} is inside our 5-95 % range [{ours.p5:.4g}, {ours.p95:.4g}]{u}"
    side = "above" if paper > ours.p95 else "below"
    return (f"not reproduced: the paper's {paper:g}{u} is {side} our 5-95 % range [{ours.p5:.4g}, {ours.p95:.4g}]{u} "
            f"(our mean {ours.mean:.4g}{u}, {abs(paper - ours.mean):.3g}{u} away)")


def overshoot_share(overshoots: list, band: float) -> tuple[int, int]:
    """(flights whose overshoot exceeds ``band`` %, flights with a value)."""
    vals = [float(v) for v in overshoots if v is not None and math.isfinite(float(v))]
    return sum(v > band for v in vals), len(vals)


def no_overshoot_reproduced(over: int, n: int) -> bool | None:
    """The paper's "no overshoot" holds for our flights: at most 5 % of them overshoot (None: no flight)."""
    return None if n == 0 else 100.0 * over / n <= 5.0


def verdict_no_overshoot(over: int, n: int, band: float) -> str:
    """The paper reports "no overshoot": reproduced when at most 5 % of our flights overshoot beyond ``band``."""
    ok = no_overshoot_reproduced(over, n)
    if ok is None:
        return "no flight to compare"
    share = 100.0 * over / n
    if ok:
        return f"reproduced: {over} of {n} flights overshoot by more than {band:g} % (the paper: no overshoot)"
    return f"not reproduced: {over} of {n} flights ({share:.0f} %) overshoot by more than {band:g} % (the paper: no overshoot)"


def compare(a: Summary, b: Summary, name_a: str, name_b: str, higher_is_better: bool = True) -> str:
    """Which of two distributions has the better mean, and whether the difference exceeds twice
    its standard error (sqrt(sd_a^2/n_a + sd_b^2/n_b)); in words."""
    if a.n == 0 or b.n == 0:
        return "not comparable (no flight of one scheme)"
    diff = a.mean - b.mean
    se = math.sqrt((a.sd or 0.0) ** 2 / a.n + (b.sd or 0.0) ** 2 / b.n)
    if diff == 0.0 or abs(diff) <= 2.0 * se:
        return f"{name_a} and {name_b} alike (difference {diff:+.3g}, within twice its standard error {se:.3g})"
    better = name_a if (diff > 0) == higher_is_better else name_b
    return f"{better} better ({name_a} - {name_b} = {diff:+.3g}, {abs(diff) / se if se else math.inf:.0f} standard errors)"


def representative(rows: list[dict], name: str) -> dict | None:
    """The flight whose ``name`` is closest to the median over the flights that flew (the first
    such on a tie), or None."""
    candidates = [r for r in flown(rows) if r.get(name) is not None and math.isfinite(float(r[name]))]
    if not candidates:
        return None
    med = float(np.median([float(r[name]) for r in candidates]))
    return min(candidates, key=lambda r: abs(float(r[name]) - med))


def longest(rows: list[dict]) -> dict | None:
    """The flight that lasted longest (``simulated_time_s``; the first such), or None: what the
    figures show when no flight flew to the end."""
    timed = [r for r in rows if isinstance(r.get("simulated_time_s"), int | float)]
    return max(timed, key=lambda r: r["simulated_time_s"]) if timed else None


def end_time(row: dict) -> float | None:
    """When a flight that did not fly to the end stopped (s): its last simulated time."""
    t = row.get("simulated_time_s")
    if isinstance(t, int | float):
        return float(t)
    m = END_RE.search(row.get("message") or "")
    return float(m.group(1)) if m else None
