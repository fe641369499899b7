"""The flight report's figures: Figs 12-15 of the paper from one flight per scheme, and the
sensitivity figure from the sweeps. Axes labelled with units, legends outside the data.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .flight_data import FlightData, sensitivity
from .flight_manifest import FlightManifest
from .report import COLORS, Series, _plt

# Figs 12-14: (file stem, title, unit, [(label, desired column, true column, estimate column)])
TRACKING_FIGURES = (
    ("fig12_rates", "Body rates (Fig 12)", "rad/s",
     [(a, f"attitude.{a}_ref", f"plant.{a}", f"estimator.{a}") for a in ("p", "q", "r")]),
    ("fig13_angles", "Euler angles (Fig 13)", "rad",
     [(a, f"position.{a}_ref", f"plant.{a}", f"estimator.{a}") for a in ("phi", "theta", "psi")]),
    ("fig14_positions", "Positions (Fig 14)", "m",
     [(a, f"trajectory.{a}_ref", f"plant.{a}", f"estimator.{a}") for a in ("x", "y", "z")]),
)


def figure_tracking(series: dict[str, Series], seeds: dict[str, int], title: str, unit: str, rows: list, path: Path) -> None:
    """One column per scheme, one row per variable: desired (dashed), true (solid), estimate (thin)."""
    plt = _plt()
    schemes = list(series)
    fig, axes = plt.subplots(len(rows), len(schemes), figsize=(5.2 * len(schemes), 2.2 * len(rows) + 1.2),
                             sharex=True, squeeze=False)
    for j, scheme in enumerate(schemes):
        s = series[scheme]
        for i, (label, desired, true, estimate) in enumerate(rows):
            ax = axes[i, j]
            if s.has(desired):
                ax.plot(s.t, s(desired), color="k", linestyle="--", linewidth=0.9, label="desired")
            if s.has(true):
                ax.plot(s.t, s(true), color=COLORS.get(scheme, "tab:green"), linewidth=1.1, label=f"{scheme.upper()} true (plant)")
            if s.has(estimate):
                ax.plot(s.t, s(estimate), color="tab:gray", linewidth=0.7, alpha=0.8, label="estimate (what the drone records)")
            ax.set_ylabel(f"{label} [{unit}]")
            ax.grid(True, alpha=0.3)
        axes[0, j].set_title(f"{scheme.upper()}, seed {seeds[scheme]}", fontsize=10)
        axes[-1, j].set_xlabel("time [s]")
    legend = {}
    for ax in axes[0]:  # one entry per label over the columns (each scheme has its colour)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    fig.legend(list(legend.values()), list(legend), loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _box_edges(gz: dict[str, tuple[float, float]]):
    """The 12 edges of the gazebo's box, as (xs, ys, zs) pairs of points."""
    (x0, x1), (y0, y1), (z0, z1) = gz["x"], gz["y"], gz["z"]
    corners = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    for a in range(8):
        for b in range(a + 1, 8):
            if sum(ca != cb for ca, cb in zip(corners[a], corners[b])) == 1:
                yield tuple(zip(corners[a], corners[b]))


def figure_path3d(series: dict[str, Series], seeds: dict[str, int], gazebo: dict, path: Path) -> None:
    """Fig 15: the true 3-D path of each scheme's flight, the reference, and the gazebo's bounds."""
    plt = _plt()
    fig = plt.figure(figsize=(8.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    for k, edge in enumerate(_box_edges(gazebo)):
        ax.plot(*edge, color="tab:olive", linewidth=0.8, alpha=0.7, label="gazebo 3 m x 3 m x 2.4 m" if k == 0 else None)
    ref_drawn = False
    for scheme, s in series.items():
        if all(s.has(f"plant.{a}") for a in "xyz"):
            ax.plot(s("plant.x"), s("plant.y"), s("plant.z"), color=COLORS.get(scheme, "tab:green"), linewidth=1.1,
                    label=f"{scheme.upper()} true path (seed {seeds[scheme]})")
        if not ref_drawn and all(s.has(f"trajectory.{a}_ref") for a in "xyz"):
            ax.plot(s("trajectory.x_ref"), s("trajectory.y_ref"), s("trajectory.z_ref"), color="k", linestyle="--",
                    linewidth=0.9, label="reference")
            ref_drawn = True
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m] (up)")
    ax.set_xlim(*gazebo["x"])
    ax.set_ylim(*gazebo["y"])
    ax.set_zlim(*gazebo["z"])
    ax.set_title("3-D path (Fig 15)")
    fig.legend(loc="lower center", ncol=2, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_sensitivity(sweeps: dict, path: Path) -> None:
    """Fitness (mean with the 5-95 % band, flights that flew) and crash share against each swept
    level, one line per scheme. ``sweeps``: {name: (x label, {scheme: [(x, Summary, % crashed or lost)]})}."""
    plt = _plt()
    fig, axes = plt.subplots(2, len(sweeps), figsize=(5.4 * len(sweeps), 6.6), squeeze=False, sharey="row")
    for j, (_, (xlabel, by_scheme)) in enumerate(sweeps.items()):
        top, bottom = axes[0, j], axes[1, j]
        for scheme, pts in by_scheme.items():
            color = COLORS.get(scheme, "tab:green")
            x = np.array([p[0] for p in pts], dtype=float)
            mean = np.array([np.nan if p[1].n == 0 else p[1].mean for p in pts])
            lo = np.array([np.nan if p[1].n == 0 else p[1].p5 for p in pts])
            hi = np.array([np.nan if p[1].n == 0 else p[1].p95 for p in pts])
            top.plot(x, mean, marker="o", color=color, label=f"{scheme.upper()} mean fitness")
            top.fill_between(x, lo, hi, color=color, alpha=0.15, label=f"{scheme.upper()} 5-95 % range")
            bottom.plot(x, [p[2] for p in pts], marker="s", color=color, label=f"{scheme.upper()} crashed or lost")
        top.set_ylabel("Table 6 average fitness [%]")
        bottom.set_ylabel("flights crashed or lost [%]")
        bottom.set_ylim(-5, 105)
        bottom.set_xlabel(xlabel)
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    handles, labels = [], []
    for ax in axes[:, 0]:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle("Sensitivity: where each scheme stops being flyable")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def make_figures(m: FlightManifest, data: FlightData, fig_dir: Path) -> list[tuple[str, Path]]:
    fig_dir.mkdir(parents=True, exist_ok=True)
    series = {s: r.series for s, r in data.replays.items() if r.series is not None}
    seeds = {s: r.seed for s, r in data.replays.items()}
    figs = []
    if series:
        for stem, title, unit, rows in TRACKING_FIGURES:
            path = fig_dir / f"{stem}.png"
            figure_tracking(series, seeds, title, unit, rows, path)
            figs.append((title, path))
        path = fig_dir / "fig15_path3d.png"
        figure_path3d(series, seeds, m.gazebo, path)
        figs.append(("3-D path with the gazebo's bounds (Fig 15)", path))
    path = fig_dir / "sensitivity.png"
    figure_sensitivity(sensitivity(m, data), path)
    figs.append((f"Sensitivity to {m.sweep_words('the ')}", path))
    return figs
