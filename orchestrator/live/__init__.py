"""The live view of a run (``uavcosim run --live [PORT]``): :mod:`.feed` is the observer the loop
feeds (numpy only, no web code), :mod:`.page` the Bokeh server that shows it on 127.0.0.1
(docs/live.md, "Live view in the browser"). :func:`open_live_view` puts them together."""
from __future__ import annotations

from pathlib import Path

from ..run_outputs import LIVE_PAGE
from .feed import LiveFeed

__all__ = ["LINGER_S", "STATIC_PAGE", "LiveFeed", "LiveView", "open_live_view"]


# After the run the server keeps serving until every open page has shown the end: a page may lag
# the run by many seconds (a starved browser redraws slowly, and reads its socket as slowly), and
# the end of the run is the one thing a page must not miss. It stops as soon as they have, or when
# a page has shown nothing new for LINGER_S seconds (frozen, or gone without closing).
LINGER_S = 30.0
STATIC_PAGE = LIVE_PAGE  # the page as it ended, a standalone file in the run's folder (a later run removes it)


class LiveView:
    """A served page and the feed to pass as ``observer`` to :func:`uavcosim.api.run_scenario`."""

    def __init__(self, feed: LiveFeed, page):
        self.feed, self.page = feed, page

    @property
    def url(self) -> str:
        return self.page.url

    def finished(self, ending: str) -> None:
        """The run is over, ``ending`` says how (one line: ``run_outputs.ending``); the page says
        so at its next update, and the server keeps serving until :meth:`close`."""
        self.feed.status, self.feed.ending = "run over", ending

    def save(self, out_dir) -> Path:
        """Write the page as it ended (every point, the end of the run) to ``out_dir/live.html``:
        readable after the server has stopped, with no server at all (BokehJS inline)."""
        path = Path(out_dir) / STATIC_PAGE
        path.write_text(self.page.static_html(), encoding="utf-8")
        return path

    def close(self, wait: float = 0.0) -> bool:
        """Stop serving, after the open pages had their last batch (the end of the run, its
        status) and showed it (a page that shows nothing new for ``wait`` s is given up); True if they did."""
        return self.page.stop(wait)


def open_live_view(system, port: int) -> LiveView:
    """Serve the live view of ``system``'s ``[[plots]]`` on 127.0.0.1:``port`` (0: a free one).
    InputError if the scenario has no plots or the port cannot be bound."""
    from ..errors import InputError
    from .page import LivePage

    sc = system.scenario
    if not sc.plots:
        raise InputError(f"{sc.path}: --live shows the scenario's [[plots]], and it has none "
                         "(docs/scenario-format.md, `[[plots]]`)")
    names = [v for p in sc.plots for panel in p.panels for v in panel]
    units = {v: system.var(v)[1].unit for v in names}
    feed = LiveFeed(names)
    page = LivePage(feed, sc.plots, units, f"{sc.name} ({sc.path.name})", port)
    page.start()
    return LiveView(feed, page)
