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
import time

import numpy as np

from ..errors import InputError
from ..plots import axis_label
from .feed import LiveFeed

PUSH_MS = 250  # a new batch of points four times a second, when the page has shown the last one
IN_FLIGHT = 2  # batches sent that the page has not shown yet, at most
ACK_TIMEOUT_S = 30.0  # a page that has not said so within this time gets the next batch anyway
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
        self._seen: dict[object, str] = {}  # open sessions: document -> the status its page showed last

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}/"

    def start(self) -> str:
        """Start serving; returns the page's address. InputError if the port cannot be bound."""
        self._thread = threading.Thread(target=self._serve, name="uavcosim-live", daemon=True)
        self._thread.start()
        self._ready.wait(30)
        if self._error is not None:
            why = str(self._error) or type(self._error).__name__  # some errors have no words of their own
            if isinstance(self._error, OSError) and self._error.strerror:
                why = self._error.strerror  # e.g. 'Address already in use'
            raise InputError(f"--live {self.port}: cannot serve the live view on {HOST}:{self.port}: {why}")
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
                doc.add_next_tick_callback(lambda push=push, ev=ev: (push(force=True), ev.set()))  # Bokeh's thread-safe door
            for ev in done:
                ev.wait(timeout)

    def stop(self, wait: float = 0.0) -> bool:
        """Stop serving after a last push to the open pages and until each has shown it, giving
        up on a page that shows nothing new for ``wait`` seconds (:meth:`wait_seen`); True if
        they all did (or none was open)."""
        if self._loop is None or self._thread is None:
            return True
        self.flush()
        seen = self.wait_seen(wait)
        loop, server = self._loop, self._server

        def _stop():
            server.stop()
            loop.stop()

        loop.add_callback(_stop)
        self._thread.join(10)
        self._loop = None
        return seen

    # ------------------------------------------------------------------ the page's figures

    def _layout(self, data: np.ndarray, fault_times: list[float]):
        """The page's Bokeh models with ``data`` (rows of time, then one value per name) and the
        fault marks at ``fault_times``: (root, source, status Div, figures)."""
        from bokeh.layouts import column
        from bokeh.models import ColumnDataSource, Div, Legend, Range1d, Span
        from bokeh.plotting import figure

        feed = self.feed
        keys = {name: _key(name) for name in feed.names}
        source = ColumnDataSource({"t": data[:, 0], **{keys[n]: data[:, 1 + j] for j, n in enumerate(feed.names)}},
                                  name="live")  # named: a test reads it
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
                for t in fault_times:
                    fig.add_layout(Span(location=t, dimension="height", line_color="red", line_dash="dotted", line_width=1.5))
                figures.append(fig)
                items.append(fig)
        return column(*items), source, status, figures, keys

    def static_html(self) -> str:
        """The page as one standalone HTML file, BokehJS inline (no server, no CDN): every point
        the feed holds and its last status, what the page says at the end of the run."""
        from bokeh.embed import file_html
        from bokeh.resources import INLINE

        feed = self.feed
        n = feed.n
        data = feed.ring[np.arange(max(0, n - feed.capacity), n) % feed.capacity]
        root, *_ = self._layout(data, feed.fault_times())
        return file_html(root, INLINE, f"uavcosim live: {self.title}")

    # ------------------------------------------------------------------ one browser session

    def _document(self, doc) -> None:
        from bokeh.models import CustomJS, Div, Span

        feed = self.feed
        root, source, status, figures, keys = self._layout(np.empty((0, 1 + len(feed.names))), [])
        # the browser's copy of the status, sent back when it changes: the server knows which
        # status each page has shown (wait_seen), so the end of a run is never cut off
        seen = Div(text="", visible=False, name="seen")
        status.js_on_change("text", CustomJS(args={"seen": seen, "status": status}, code="seen.text = status.text"))
        seen.on_change("text", lambda _attr, _old, new, doc=doc: self._seen.__setitem__(doc, new))
        root.children.append(seen)
        doc.add_root(root)
        doc.title = f"uavcosim live: {self.title}"
        state = {"i": 0, "events": 0, "sent": [], "sent_at": 0.0}

        def push(force: bool = False) -> None:
            # flow control: a new batch only while the page has shown one of the last
            # IN_FLIGHT sent (its status came back), so a slow browser (software rendering on a
            # loaded machine) never builds a backlog of seconds: it gets fewer, larger batches
            # and shows the present; one batch in flight while it draws the other keeps it busy
            now = time.monotonic()
            sent = state["sent"]
            waiting = len(sent) == IN_FLIGHT and self._seen.get(doc) not in sent
            if waiting and not force and now - state["sent_at"] < ACK_TIMEOUT_S:
                return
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
            state["sent"] = [*sent, status.text][-IN_FLIGHT:]
            state["sent_at"] = now

        doc.add_periodic_callback(push, PUSH_MS)
        self._sessions[doc] = push
        doc.on_session_destroyed(lambda _ctx, doc=doc: (self._sessions.pop(doc, None), self._seen.pop(doc, None)))

    def wait_seen(self, stall: float) -> bool:
        """Wait until every open page has shown the feed's current status (its end, after the
        points before it: a page applies the server's messages in order); True if they all did.
        A page that is slow but still showing new batches is waited for (a starved browser on a
        loaded machine drains its backlog at its own pace, and the server must not stop with the
        end still in its buffers); one that has shown nothing new for ``stall`` seconds (frozen,
        gone) is given up. A page that closes meanwhile is not waited for."""
        want = self._status_text(self.feed)
        shown, since = dict(self._seen), time.monotonic()
        while not all(self._seen.get(doc) == want for doc in list(self._sessions)):
            now = time.monotonic()
            if self._seen != shown:  # some page has shown a later batch: it is alive
                shown, since = dict(self._seen), now
            elif now - since >= stall:
                return False
            time.sleep(0.1)
        return True

    @staticmethod
    def _status_text(feed: LiveFeed) -> str:
        """The line at the top: the time reached, and at the end how the run ended (HTML)."""
        import html

        t = feed.ring[(feed.n - 1) % feed.capacity, 0] if feed.n else feed.t0
        events = len(feed.fault_times())
        text = (f"{feed.status}: t = {t:.3f} s of {feed.t_stop:g} s; {feed.n} points; "
                f"{events} fault event{'s' if events != 1 else ''} (red dotted lines)")
        return text if feed.ending is None else f"{text}<br><b>{html.escape(feed.ending)}</b>"
