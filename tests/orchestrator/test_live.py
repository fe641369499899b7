"""The live view's parts without a browser: the feed's decimation and ring, the page's HTML
(BokehJS from the server itself, whatever BOKEH_RESOURCES says). The page in a browser during a
run: tests/e2e/test_live_view.py."""
import re
import time
import urllib.request
from types import SimpleNamespace

import numpy as np
import pytest

from uavcosim.live.feed import LiveFeed
from uavcosim.live.page import LivePage


def _system(names, step=0.005, stop=1.0):
    """The little of a System and Layout the feed reads: columns time, then names, at sig slots 10, 11, ..."""
    sc = SimpleNamespace(path="s.toml", start_time=0.0, stop_time=stop, step=step)
    system = SimpleNamespace(scenario=sc, column=lambda n: n)
    layout = SimpleNamespace(columns=["time", *names], rec_idx=[10 + i for i in range(len(names))])
    return system, layout


def test_the_feed_keeps_fifty_points_per_simulated_second_of_the_recorded_values():
    feed = LiveFeed(["a.x", "b.y"])
    system, layout = _system(["a.x", "b.y"])
    observe = feed.bind(system, layout, [])
    sig = np.zeros(20)
    for k in range(200):  # 1 s at 5 ms
        sig[10], sig[11] = k, -k
        observe(k, k * 0.005, sig)
    block, nxt = feed.since(0)
    assert nxt == 50 and np.allclose(block[:, 0], np.arange(0, 1.0, 0.02))
    assert np.array_equal(block[:, 1], np.arange(0, 200, 4)) and np.array_equal(block[:, 2], -block[:, 1])
    assert len(feed.since(nxt)[0]) == 0


def test_a_reader_far_behind_gets_the_newest_half_of_the_ring_only():
    feed = LiveFeed(["a.x"], capacity=100)
    system, layout = _system(["a.x"])
    observe = feed.bind(system, layout, [])
    sig = np.zeros(20)
    for k in range(0, 4 * 1000, 4):
        sig[10] = k
        observe(k, k * 0.005, sig)
    block, nxt = feed.since(0)
    assert nxt == 1000 and len(block) == 50 and block[-1, 1] == 3996 and np.all(np.diff(block[:, 1]) == 4)


def test_a_plotted_variable_that_is_not_in_the_signal_vector_is_refused_by_name():
    from uavcosim.errors import InputError

    feed = LiveFeed(["a.x", "c.z"])
    system, layout = _system(["a.x"])
    with pytest.raises(InputError, match=r"'c\.z' is not a recorded numeric variable"):
        feed.bind(system, layout, [])


def test_the_page_loads_bokehjs_from_its_own_server_even_when_the_environment_asks_for_a_cdn(monkeypatch):
    monkeypatch.setenv("BOKEH_RESOURCES", "cdn")
    feed = LiveFeed(["a.x"])
    feed.bind(*_system(["a.x"]), [])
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
