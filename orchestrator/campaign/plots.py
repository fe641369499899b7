"""Campaign figures (matplotlib, Agg): one metric over one swept key (lines) or two (heat maps).

One panel per scenario and per combination of the other swept keys. Runs that did not complete
are marked (D diverged, F failed, T timeout, C crashed); with ``within`` set, completed points
outside the bounds are hatched, so the envelope where a controller keeps the metric in bounds
can be read off directly.
"""
from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

from .spec import Campaign, PlotSpec

MARK = {"diverged": "D", "failed": "F", "timeout": "T", "crashed": "C"}
MAX_PANELS = 12


def _num(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else math.nan


def _order(v):
    """Sort key for axis values: numbers by value, then anything else (booleans, strings) by text."""
    n = _num(v)
    return (0, n, "") if not math.isnan(n) else (1, 0.0, str(v))


def _tick(v) -> str:
    n = _num(v)
    return f"{n:g}" if not math.isnan(n) else str(v)


def _label(key: str, v) -> str:
    """A short facet label: ``faults.effectiveness_q.events[0].active`` -> ``effectiveness_q.active``."""
    short = re.sub(r"\.events\[\d+\]", "", key.removeprefix("faults."))
    return f"{short} = {v}"


def _panels(campaign: Campaign, p: PlotSpec, rows: list[dict]):
    other = [k for k in campaign.swept if k not in (p.x, p.y)]
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    combos = list(itertools.product(*[list(dict.fromkeys(r.get(k) for r in rows)) for k in other])) or [()]
    return scen, other, combos


def _outside(p: PlotSpec, v: float) -> bool:
    return p.within is not None and not (p.within[0] <= v <= p.within[1])


def plot_campaign(campaign: Campaign, rows: list[dict], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    import numpy as np

    written = []
    for p in campaign.plots:
        scen, other, combos = _panels(campaign, p, rows)
        if len(scen) * len(combos) > MAX_PANELS:
            continue  # too many facets to read; the table has it all
        fig, axes = plt.subplots(len(scen), len(combos), figsize=(4.2 * len(combos) + 1.2, 3.2 * len(scen) + 0.8),
                                 squeeze=False, layout="constrained")
        xs = sorted(dict.fromkeys(r.get(p.x) for r in rows), key=_order)
        ys = sorted(dict.fromkeys(r.get(p.y) for r in rows), key=_order) if p.y else []
        vals = [_num(r.get(p.metric)) for r in rows if r["status"] == "complete"]
        finite = [v for v in vals if not math.isnan(v)]
        # robust colour range: one wild point must not wash out the map (values beyond saturate)
        vmin, vmax = (float(np.percentile(finite, 5)), float(np.percentile(finite, 95))) if finite else (0.0, 1.0)
        image = None
        for i, s in enumerate(scen):
            for j, combo in enumerate(combos):
                ax = axes[i, j]
                mine = [r for r in rows if r["scenario"] == s and all(r.get(k) == v for k, v in zip(other, combo))]
                ax.set_title("\n".join([s] + [", ".join(_label(k, v) for k, v in zip(other, combo))]), fontsize=8)
                if p.y is None:
                    pts = sorted(mine, key=lambda r: _order(r.get(p.x)))
                    at = [xs.index(r.get(p.x)) for r in pts]  # positions, so that booleans and strings work too
                    ax.plot(at, [_num(r.get(p.metric)) if r["status"] == "complete" else math.nan for r in pts],
                            "o-", markersize=3)
                    for xi, r in zip(at, pts):
                        if r["status"] in MARK:
                            ax.annotate(MARK[r["status"]], (xi, 0), xycoords=("data", "axes fraction"),
                                        color="tab:red", ha="center", va="bottom", fontweight="bold")
                    ax.set_xticks(range(len(xs)), [_tick(x) for x in xs], fontsize=7)
                    if p.within:
                        ax.axhspan(p.within[0], p.within[1], color="tab:green", alpha=0.1)
                    ax.set_xlabel(p.x, fontsize=7)
                    ax.set_ylabel(p.metric, fontsize=7)
                    ax.grid(True, alpha=0.3)
                    continue
                grid = np.full((len(ys), len(xs)), np.nan)
                for r in mine:
                    xi, yi = xs.index(r.get(p.x)), ys.index(r.get(p.y))
                    v = _num(r.get(p.metric))
                    if r["status"] == "complete":
                        grid[yi, xi] = v
                        bright = vmax > vmin and (v - vmin) / (vmax - vmin) > 0.6  # viridis is light at the top
                        ax.text(xi, yi, f"{v:.3g}", ha="center", va="center", fontsize=6, color="black" if bright else "white")
                    if r["status"] in MARK:
                        ax.text(xi, yi, MARK[r["status"]], ha="center", va="center", color="black", fontweight="bold")
                    elif r["status"] == "complete" and _outside(p, v):
                        ax.add_patch(plt.Rectangle((xi - 0.5, yi - 0.5), 1, 1, fill=False, hatch="///", edgecolor="white", linewidth=0))
                image = ax.imshow(grid, origin="lower", aspect="auto", vmin=vmin, vmax=vmax, cmap="viridis")
                ax.set_facecolor("0.85")
                ax.set_xticks(range(len(xs)), [_tick(x) for x in xs], fontsize=7)
                ax.set_yticks(range(len(ys)), [_tick(y) for y in ys], fontsize=7)
                ax.set_xlabel(p.x, fontsize=7)
                ax.set_ylabel(p.y, fontsize=7)
        if image is not None:
            fig.colorbar(image, ax=axes, shrink=0.8, label=p.metric)
        note = "" if p.within is None else f"; hatched: outside [{p.within[0]:g}, {p.within[1]:g}]"
        fig.suptitle(f"{campaign.name}: {p.title}\n(D diverged, F failed, T timeout, C crashed{note})", fontsize=9)
        path = Path(out_dir) / p.file
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written
