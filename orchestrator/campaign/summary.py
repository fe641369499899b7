"""The text printed at the end of a campaign: counts by status, speed, and each plotted metric's envelope."""
from __future__ import annotations

from .progress import STATUS_ORDER


def _in(row: dict, metric: str, within) -> bool:
    v = row.get(metric)
    return row["status"] == "complete" and isinstance(v, (int, float)) and within[0] <= v <= within[1]


def _one_line(message, width: int = 240) -> str:
    text = " ".join(str(message or "").split())
    return text if len(text) <= width else text[: width - 3] + "..."


def summary(result) -> str:
    c, rows = result.campaign, result.rows
    counts = result.counts()
    statuses = sorted(counts, key=lambda s: STATUS_ORDER.index(s) if s in STATUS_ORDER else 99)
    sim = sum(r.get("simulated_time_s") or 0.0 for r in rows)
    lines = [
        f"campaign   {c.name}  ({c.path})",
        f"runs       {len(rows)}: " + ", ".join(f"{counts[s]} {s}" for s in statuses)
        + (f" ({len(rows) - result.ran} from an earlier invocation)" if result.ran < len(rows) else ""),
        f"wall time  {result.wall_time_s:.1f} s (start-up {result.start_up_s:.1f} s)"
        + (f"; {result.ran / result.wall_time_s:.2f} runs/s" if result.ran and result.wall_time_s > 0 else ""),
        f"simulated  {sim:.6g} s in total",
    ]
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    for p in c.plots:
        if p.within is None:
            continue
        parts = []
        for s in scen:
            mine = [r for r in rows if r["scenario"] == s]
            ok = sum(_in(r, p.metric, p.within) for r in mine)
            parts.append(f"{s} {ok}/{len(mine)}")
        lines.append(f"within     {p.metric} in [{p.within[0]:g}, {p.within[1]:g}]: " + ", ".join(parts))
    bad = [r for r in rows if r["status"] in ("failed", "crashed", "timeout")]
    for r in bad[:5]:
        lines.append(f"  {r['status']:8s} run {r['run_id']} ({r['scenario']}): {_one_line(r['message'])}")
    if len(bad) > 5:
        lines.append(f"  ... and {len(bad) - 5} more (see the table's 'message' column)")
    lines.append(f"table      {result.tables[0]} and {result.tables[1].name}")
    if result.plots:
        lines.append(f"plots      {', '.join(str(p) for p in result.plots)}")
    return "\n".join(lines)
