"""PNG figures from recorded results (matplotlib, Agg backend): one file per [[plots]] entry."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

MAX_POINTS = 50_000  # per line; a longer run is drawn with every n-th sample (a figure has ~1000 pixels)


def axis_label(variables, units: dict[str, str | None]) -> str:
    """A y-axis label for a panel: the variables' names without their component, and the unit
    (one for all when they share it): ``x_ref, x [m]``; ``-`` where the FMU declares no unit."""
    names = [v.split(".", 1)[-1] for v in variables]
    us = [units.get(v) or "-" for v in variables]
    if len(set(us)) == 1:
        return f"{', '.join(names)} [{us[0]}]"
    return ", ".join(f"{n} [{u}]" for n, u in zip(names, us))


def legend_outside(ax, fontsize: int = 8) -> None:
    """The legend to the right of the axes, never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=fontsize)


def make_plots(plots, t: np.ndarray, get: Callable[[str], np.ndarray], out_dir: Path | str, title_suffix: str = "",
               events: list[dict] | None = None, units: dict[str, str | None] | None = None) -> list[Path]:
    """Write one PNG per PlotSpec into ``out_dir``; returns the files written.

    ``events``: fault events (dicts with ``time``), drawn as thin vertical lines on every panel;
    ``units``: variable -> unit, for the y-axis labels (:func:`axis_label`)."""
    if not plots:
        return []
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    written: list[Path] = []
    for p in plots:
        n = len(p.panels)
        fig, axes = plt.subplots(n, 1, figsize=(11, 2.4 * n + 0.8), sharex=True, squeeze=False, layout="constrained")
        m = np.ones(t.shape, dtype=bool)
        if p.window:
            m = (t >= p.window[0]) & (t <= p.window[1])
        m = np.flatnonzero(m)
        if len(m) > MAX_POINTS:
            m = m[::-(-len(m) // MAX_POINTS)]
        for ax, panel in zip(axes[:, 0], p.panels):
            for var in panel:
                ax.plot(t[m], get(var)[m], label=var, linewidth=1.2)
                if var in p.true_values:
                    ax.axhline(p.true_values[var], linestyle="--", color="k", linewidth=0.9, label=f"{var} (true)")
            for n_ev, ev in enumerate(sorted({e["time"] for e in events or []})):
                if not p.window or p.window[0] <= ev <= p.window[1]:
                    ax.axvline(ev, color="tab:red", linestyle=":", linewidth=0.8, label="fault event" if n_ev == 0 else None)
            ax.grid(True, alpha=0.3)
            ax.set_ylabel(axis_label(panel, units or {}), fontsize=8)
            legend_outside(ax)
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(p.title + title_suffix)
        path = out_dir / p.file
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
