"""The live page: a Bokeh server on 127.0.0.1 in a thread of its own, one figure per panel of
the scenario's ``[[plots]]``, streamed from a :class:`~uavcosim.live.feed.LiveFeed`.

Why Bokeh: it ships BokehJS inside its Python package and its server serves it itself (Dask's
dashboard is built on it), so the page needs nothing from outside the machine; the resources are
forced to ``server`` mode here, whatever ``BOKEH_RESOURCES`` says, so no CDN address can reach
the page. Why a thread with its own IOLoop: the run's loop must only append to the feed; every
session's periodic callback (:data:`PUSH_MS`) drains the new points in one ``stream`` per figure
group, a few times a second, so the browser's work and the websocket traffic never touch the loop.
"""
from __future__ import annotations

import asyncio
import threading

from ..errors import InputError
from ..plots import axis_label
from .feed import LiveFeed

PUSH_MS = 250  # a new batch of points four times a second
HOST = "127.0.0.1"
PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]


def _key(name: str) -> str:
    """A data-source column for a variable (Bokeh field names: no dots or brackets)."""
    return "v_" + "".join(ch if ch.isalnum() else "_" for ch in name)


def _free_port() -> int:
    """A port free on 127.0.0.1 now (for ``--live 0``; the websocket origin must name it)."""
    import socket

    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


class LivePage:
    """Serves the live view of ``feed`` at ``http://127.0.0.1:PORT/`` until :meth:`stop`.

    ``plots``: the scenario's PlotSpecs; ``units``: variable -> unit (for the y-axis labels);
    ``title``: the page's heading. ``port`` 0 picks a free port (:attr:`url` tells which)."""

    def __init__(self, feed: LiveFeed, plots, units: dict[str, str | None], title: str, port: int):
        self.feed, self.plots, self.units, self.title = feed, list(plots), units, title
        self.port = port
        self._loop = None
        self._server = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self._sessions: dict[object, object] = {}  # open sessions: document -> its push

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def start(self) -> str:
        """Start serving; returns the page's address. InputError if the port cannot be bound."""
        self._thread = threading.Thread(target=self._serve, name="uavcosim-live", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._error is not None:
            raise InputError(f"--live {self.port}: cannot serve the live view on {HOST}:{self.port}: {self._error}")
        if not self._ready.is_set():
            raise InputError(f"--live {self.port}: the live view's server did not start within 30 s")
        return self.url

    def _serve(self) -> None:
        from bokeh.application import Application
        from bokeh.application.handlers.function import FunctionHandler
        from bokeh.server.server import Server
        from bokeh.settings import settings
        from tornado.ioloop import IOLoop

        try:
            asyncio.set_event_loop(asyncio.new_event_loop())
            settings.resources.set_value("server")  # BokehJS from this server's /static: never a CDN
            self._loop = IOLoop.current()
            if not self.port:
                self.port = _free_port()
            origins = [f"{HOST}:{self.port}", f"localhost:{self.port}"]  # the page's own address only
            self._server = Server({"/": Application(FunctionHandler(self._document))}, io_loop=self._loop,
                                  address=HOST, port=self.port, allow_websocket_origin=origins)
            self._server.start()
            self.port = self._server.port
        except BaseException as exc:  # noqa: BLE001 - handed to start() in the main thread
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        self._loop.start()

    def flush(self, timeout: float = 10.0) -> None:
        """One last push to every open page, now (the end of the run and its status), and back
        when its messages are written; a blind sleep would not do on a loaded machine."""
        for _round in range(2):  # the second round runs after the first one's websocket writes
            done = []
            for doc, push in list(self._sessions.items()):
                ev = threading.Event()
                done.append(ev)
                doc.add_next_tick_callback(lambda push=push, ev=ev: (push(), ev.set()))  # Bokeh's thread-safe door
            for ev in done:
                ev.wait(timeout)

    def stop(self) -> None:
        if self._loop is None or self._thread is None:
            return
        self.flush()
        loop, server = self._loop, self._server

        def _stop():
            server.stop()
            loop.stop()

        loop.add_callback(_stop)
        self._thread.join(10)
        self._loop = None

    # ------------------------------------------------------------------ one browser session

    def _document(self, doc) -> None:
        from bokeh.layouts import column
        from bokeh.models import ColumnDataSource, Div, Legend, Range1d, Span
        from bokeh.plotting import figure

        feed = self.feed
        keys = {name: _key(name) for name in feed.names}
        source = ColumnDataSource({"t": [], **{k: [] for k in keys.values()}}, name="live")  # named: a test reads it
        status = Div(text=self._status_text(feed), styles={"font-family": "monospace"}, name="status")
        x_range = Range1d(feed.t0, feed.t_stop)  # the whole flight, so the lines advance across the page
        items, figures = [Div(text=f"<h2>{self.title}</h2>"), status], []
        for spec in self.plots:
            items.append(Div(text=f"<h3>{spec.title}</h3>"))
            for panel in spec.panels:
                fig = figure(height=200, width=900, x_range=x_range, x_axis_label="time [s]",
                             y_axis_label=axis_label(panel, self.units), tools="pan,wheel_zoom,box_zoom,reset,save")
                entries = []
                for i, var in enumerate(panel):
                    line = fig.line("t", keys[var], source=source, color=PALETTE[i % len(PALETTE)], line_width=1.5)
                    entries.append((var, [line]))
                    if var in spec.true_values:
                        v = spec.true_values[var]
                        true = fig.line([feed.t0, feed.t_stop], [v, v], color="black", line_dash="dashed", line_width=1)
                        entries.append((f"{var} (true)", [true]))
                fig.add_layout(Legend(items=entries, location="top_left"), "right")  # beside the data, never on it
                figures.append(fig)
                items.append(fig)
        doc.add_root(column(*items))
        doc.title = f"uavcosim live: {self.title}"
        state = {"i": 0, "events": 0}

        def push() -> None:
            block, state["i"] = feed.since(state["i"])
            if len(block):
                source.stream({"t": block[:, 0], **{keys[n]: block[:, 1 + j] for j, n in enumerate(feed.names)}},
                              rollover=feed.capacity)
            times = feed.fault_times()
            for t in times[state["events"]:]:  # fault events as marks, when they happen
                for fig in figures:
                    fig.add_layout(Span(location=t, dimension="height", line_color="red", line_dash="dotted", line_width=1.5))
            state["events"] = len(times)
            status.text = self._status_text(feed)

        doc.add_periodic_callback(push, PUSH_MS)
        self._sessions[doc] = push
        doc.on_session_destroyed(lambda _ctx, doc=doc: self._sessions.pop(doc, None))

    @staticmethod
    def _status_text(feed: LiveFeed) -> str:
        t = feed.ring[(feed.n - 1) % feed.capacity, 0] if feed.n else feed.t0
        events = len(feed.fault_times())
        return (f"{feed.status}: t = {t:.3f} s of {feed.t_stop:g} s; {feed.n} points; "
                f"{events} fault event{'s' if events != 1 else ''} (red dotted lines)")
