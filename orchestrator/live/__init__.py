"""The live view of a run (``uavcosim run --live [PORT]``): :mod:`.feed` is the observer the loop
feeds (numpy only, no web code), :mod:`.page` the Bokeh server that shows it on 127.0.0.1
(docs/live.md, "Live view in the browser"). :func:`open_live_view` puts them together."""
from __future__ import annotations

from .feed import LiveFeed

__all__ = ["LiveFeed", "LiveView", "open_live_view"]


class LiveView:
    """A served page and the feed to pass as ``observer`` to :func:`uavcosim.api.run_scenario`."""

    def __init__(self, feed: LiveFeed, page):
        self.feed, self.page = feed, page

    @property
    def url(self) -> str:
        return self.page.url

    def finished(self, status: str) -> None:
        """The run is over (the page says so at its next update; the server keeps serving)."""
        self.feed.status = f"run over ({status})"

    def close(self) -> None:
        """Stop serving, after the open pages had their last batch (the end of the run, its status)."""
        self.page.stop()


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
