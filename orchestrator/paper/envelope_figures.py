"""The fault envelope's figures: crash share (with its Wilson interval) and fitness against the
effectiveness level, one panel per option set (columns) and rotational drag (rows), NAS and CAS
in each."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .envelope_stats import CellStats
from .report import COLORS, _plt


def figure_envelope(stats: dict[tuple[str, float], dict[str, dict[float, CellStats]]], levels: list[float], sets: list[tuple[str, str]],
                    drags: list[float], quantity: str, path: Path, *, drag_key: str, threshold: float, confidence: float) -> None:
    """``stats[(option set, drag)][scheme][level]``; ``quantity`` "crash" (share with its
    interval, and the flying threshold) or "fitness" (mean and 5-95 % band of the flights that flew)."""
    plt = _plt()
    fig, axes = plt.subplots(len(drags), len(sets), figsize=(3.6 * len(sets) + 1.0, 2.9 * len(drags) + 1.4),
                             sharex=True, sharey=True, squeeze=False)
    x = np.array([100.0 * v for v in levels])
    for i, drag in enumerate(drags):
        for j, (name, label) in enumerate(sets):
            ax = axes[i, j]
            for k, (scheme, by_level) in enumerate(stats.get((name, drag), {}).items()):
                color = COLORS.get(scheme, "tab:green")
                xs = x + 0.8 * (k - 0.5)  # the schemes side by side, so that neither's interval hides the other's
                cells = [by_level.get(v) for v in levels]
                if quantity == "crash":
                    y = np.array([np.nan if c is None or not c.n else c.share for c in cells])
                    lo = np.array([np.nan if c is None or not c.n else c.lo for c in cells])
                    hi = np.array([np.nan if c is None or not c.n else c.hi for c in cells])
                    ax.errorbar(xs, y, yerr=[y - lo, hi - y], marker="o", color=color, capsize=3, label=f"{scheme.upper()} crash share")
                else:
                    y = np.array([np.nan if c is None or not c.fitness.n else c.fitness.mean for c in cells])
                    lo = np.array([np.nan if c is None or not c.fitness.n else c.fitness.p5 for c in cells])
                    hi = np.array([np.nan if c is None or not c.fitness.n else c.fitness.p95 for c in cells])
                    ax.plot(x, y, marker="o", color=color, label=f"{scheme.upper()} mean fitness")
                    ax.fill_between(x, lo, hi, color=color, alpha=0.15, label=f"{scheme.upper()} 5-95 % range")
            if quantity == "crash":
                ax.axhline(100.0 - threshold, color="k", linestyle=":", linewidth=0.8, label=f"flies: at most {100 - threshold:g} % crash")
                ax.set_ylim(-5, 105)
            ax.grid(True, alpha=0.3)
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel(("crash share [%]" if quantity == "crash" else "Table 6 average [%]") + f"\n{drag_key} = {drag:g} N m s", fontsize=9)
            if i == len(drags) - 1:
                ax.set_xlabel("effectiveness from 2 s [%]")
    axes[0, 0].invert_xaxis()  # shared by every panel: the envelope read from no fault down
    legend = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle("Fault envelope: " + (f"crash share ({100 * confidence:g} % Wilson interval)" if quantity == "crash" else "fitness of the flights that flew"))
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)
