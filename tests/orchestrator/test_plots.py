"""Every run figure has a labelled y axis with units and its legend beside the data, never on it."""
import re

import matplotlib
import numpy as np

from uavcosim.model import PlotSpec
from uavcosim.plots import axis_label, make_plots


def test_axis_labels_name_the_variables_and_their_unit():
    assert axis_label(["trajectory.x_ref", "plant.x"], {"trajectory.x_ref": "m", "plant.x": "m"}) == "x_ref, x [m]"
    assert axis_label(["a.u", "b.v"], {"a.u": "m", "b.v": "rad/s"}) == "u [m], v [rad/s]"
    assert axis_label(["a.k"], {}) == "k [-]"


def test_every_panel_has_a_unit_label_and_a_legend_outside_its_data(tmp_path, monkeypatch):
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    figures = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures.append(fig), None)[1])
    t = np.linspace(0, 10, 1001)
    data = {"r.x_ref": np.ones_like(t), "p.x": 1 - np.exp(-t), "c.k_hat": np.tanh(t)}
    plots = [PlotSpec("pos", "pos.png", [["r.x_ref", "p.x"]]),
             PlotSpec("est", "est.png", [["c.k_hat"]], true_values={"c.k_hat": 1.0})]
    written = make_plots(plots, t, data.__getitem__, tmp_path, events=[{"time": 2.0}],
                         units={"r.x_ref": "m", "p.x": "m", "c.k_hat": "N.m.s"})
    assert [p.name for p in written] == ["pos.png", "est.png"] and len(figures) == 2
    for fig in figures:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            assert re.search(r"\[[^\]]+\]$", ax.get_ylabel()), ax.get_ylabel()
            legend = ax.get_legend().get_window_extent(renderer)
            assert legend.x0 >= ax.get_window_extent(renderer).x1, "the legend overlaps the axes"
        real_close(fig)
    assert [ax.get_ylabel() for f in figures for ax in f.axes] == ["x_ref, x [m]", "k_hat [N.m.s]"]
