"""The live view's parts without a browser: the feed's step hook (engine/ticks.py: its grid, the
final row, its place after the others), its ring, the page's HTML
(BokehJS from the server itself, whatever BOKEH_RESOURCES says). The page in a browser during a
run: tests/e2e/test_live_view.py."""
import re
import time
import urllib.request
from types import SimpleNamespace

import numpy as np
import pytest

from uavcosim.engine.ticks import Ticks
from uavcosim.live.feed import LiveFeed
from uavcosim.live.page import LivePage


def _system(names, step=0.005, stop=1.0):
    """The little of a System and Layout the feed reads: columns time, then names, at sig slots 10, 11, ..."""
    sc = SimpleNamespace(path="s.toml", start_time=0.0, stop_time=stop, step=step)
    system = SimpleNamespace(scenario=sc, column=lambda n: n)
    layout = SimpleNamespace(columns=["time", *names], rec_idx=[10 + i for i in range(len(names))])
    return system, layout


def _drive(ticks, sig, k0, n, value):
    """The loop's side of engine/ticks.py for steps k0 .. n-1 (sig[10:] = value(k) as row k is
    recorded), then the final row n as the execution ticks it; returns the steps ticked."""
    ticked, due = [], ticks.due
    for k in range(k0, n):
        sig[10:] = value(k)
        if k == due:
            ticked.append(k)
            due = ticks(k, k * 0.005)
    sig[10:] = value(n)
    ticks.last(n, n * 0.005)
    return ticked


def test_the_feed_keeps_fifty_points_per_simulated_second_and_the_final_row():
    feed = LiveFeed(["a.x", "b.y"])
    system, layout = _system(["a.x", "b.y"])
    sig = np.zeros(12)
    ticks = Ticks([feed.hook(system, layout, sig, [])], 0)
    ticked = _drive(ticks, sig, 0, 201, lambda k: (k, -k))  # 1.005 s at 5 ms: the final row is off the 20 ms grid
    assert ticked == list(range(0, 201, 4))  # the loop calls in at the kept steps only
    block, nxt = feed.since(0)
    assert nxt == 52 and np.allclose(block[:, 0], [*np.arange(0, 1.01, 0.02), 1.005])
    assert np.array_equal(block[:, 1], [*range(0, 201, 4), 201]) and np.array_equal(block[:, 2], -block[:, 1])
    assert len(feed.since(nxt)[0]) == 0


def test_a_resumed_run_keeps_the_grid_and_a_final_row_on_it_is_kept_once():
    feed = LiveFeed(["a.x"])
    system, layout = _system(["a.x"])
    sig = np.zeros(11)
    ticks = Ticks([feed.hook(system, layout, sig, [])], 7)  # resumed at step 7: the next point is step 8
    _drive(ticks, sig, 7, 20, lambda k: k)
    block, _ = feed.since(0)
    assert list(block[:, 1]) == [8, 12, 16, 20]


def test_after_pacing_and_telemetry_the_live_view_sees_each_row_once_they_have():
    calls = []

    class Every:
        block, last_row = "x", False

        def __init__(self, name, every):
            self.name, self.every = name, every

        def first(self, k0):
            return k0

        def at(self, k, t):
            calls.append((self.name, k, feed.n))
            return k + self.every

    feed = LiveFeed(["a.x"])
    system, layout = _system(["a.x"])
    sig = np.zeros(11)
    ticks = Ticks([Every("pace", 1), Every("send", 2), feed.hook(system, layout, sig, [])], 0)
    _drive(ticks, sig, 0, 6, lambda k: k)
    assert [c for c in calls if c[1] == 4] == [("pace", 4, 1), ("send", 4, 1)]  # the page's point 4 comes after
    assert list(feed.since(0)[0][:, 1]) == [0, 4, 6]


def test_a_reader_far_behind_gets_the_newest_half_of_the_ring_only():
    feed = LiveFeed(["a.x"], capacity=100)
    system, layout = _system(["a.x"])
    sig = np.zeros(11)
    ticks = Ticks([feed.hook(system, layout, sig, [])], 0)
    _drive(ticks, sig, 0, 3999, lambda k: k)
    block, nxt = feed.since(0)
    assert nxt == 1001 and len(block) == 50 and block[-1, 1] == 3999 and np.all(np.diff(block[:-1, 1]) == 4)


def test_a_plotted_variable_that_is_not_in_the_signal_vector_is_refused_by_name():
    from uavcosim.errors import InputError

    feed = LiveFeed(["a.x", "c.z"])
    system, layout = _system(["a.x"])
    with pytest.raises(InputError, match=r"'c\.z' is not a recorded numeric variable"):
        feed.hook(system, layout, np.zeros(11), [])


def test_the_page_loads_bokehjs_from_its_own_server_even_when_the_environment_asks_for_a_cdn(monkeypatch):
    monkeypatch.setenv("BOKEH_RESOURCES", "cdn")
    feed = LiveFeed(["a.x"])
    feed.hook(*_system(["a.x"]), np.zeros(11), [])
    plots = [SimpleNamespace(title="A", panels=[["a.x"]], true_values={"a.x": 1.0})]
    page = LivePage(feed, plots, {"a.x": "m"}, "test", 0)
    url = page.start()
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/", url)
        html = urllib.request.urlopen(url, timeout=30).read().decode()
        scripts = re.findall(r'<script[^>]*src="([^"]+)"', html)
        assert scripts and all(s.startswith("/static/js/bokeh") for s in scripts), scripts
        assert not re.findall(r'(?:src|href)="(?:https?:)?//', html)  # no absolute address at all
        for s in scripts:  # each is really served from here
            assert urllib.request.urlopen(url.rstrip("/") + s, timeout=30).status == 200
    finally:
        t0 = time.monotonic()
        page.stop()
        assert time.monotonic() - t0 < 5
