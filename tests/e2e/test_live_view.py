"""``uavcosim run --live``: the page, opened in headless Chromium while a run goes, shows data that
advances, equals the recorded results, marks nothing from outside 127.0.0.1 (docs/live.md).

The run is the paper's fine-step NAS experiment (0.025 ms, 40 000 macro steps per simulated
second, recorded every 1 ms), 30 s long: longer than any machine this project runs on needs for
two screenshots seconds apart while it flies, so no pacing of its own; the test ends it with
SIGINT once it has seen enough (an interrupted run keeps every row: the page's points are
compared with them). On a loaded 2-core machine the headless browser is the slow part (it
redraws twelve figures per batch in software): the timeouts are generous for that.
"""
import csv
import io
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _chromium import Browser
from _e2e import ROOT
from PIL import Image

SCENARIO = ROOT / "scenarios" / "paper" / "nas_nominal_fine.toml"
SOURCE = "Bokeh.documents[0].get_model_by_name('live').data"


def _start_run(out: Path):
    scenario = out.parent / "live_fine.toml"
    scenario.write_text(f'extends = "{SCENARIO}"\nname = "live_fine"\n[record]\ninterval = 0.001\n')
    log = open(out.parent / "run.stderr", "w+")
    proc = subprocess.Popen([sys.executable, "-m", "uavcosim.cli", "run", scenario, "--live", "0", "--out", out,
                             "--no-plots", "--quiet"],
                            cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=log, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        log.seek(0)
        for line in log.read().splitlines():
            if "live view at " in line:
                return proc, line.split("live view at ")[1].strip(), log
        assert proc.poll() is None, f"the run ended before serving the live view:\n{log.read()}"
        time.sleep(0.2)
    raise AssertionError("no live view address within 120 s")


def _changed_pixels(a: bytes, b: bytes) -> int:
    x = np.asarray(Image.open(io.BytesIO(a)).convert("RGB"), dtype=np.int16)
    y = np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=np.int16)
    assert x.shape == y.shape
    return int((np.abs(x - y).sum(axis=2) > 30).sum())


def test_the_live_page_advances_while_the_run_goes_and_loads_nothing_from_outside(tmp_path):
    out = tmp_path / "live"
    proc, url, log = _start_run(out)
    try:
        assert url.startswith("http://127.0.0.1:"), url
        with Browser() as browser:
            browser.open(url)
            browser.wait_for(f"Bokeh.documents.length > 0 && {SOURCE}.t.length > 0", timeout=180)
            t1 = browser.evaluate(f"Math.max(...{SOURCE}.t)")
            shot1 = browser.screenshot(tmp_path / "live1.png")
            time.sleep(3.0)  # then until the page has more (a starved browser draws a batch in seconds)
            t2 = browser.wait_for(f"(t => t > {t1 + 0.05} && t)(Math.max(...{SOURCE}.t))", timeout=180)
            shot2 = browser.screenshot(tmp_path / "live2.png")
            assert proc.poll() is None, "the run ended before the second screenshot: nothing shows that the page advances"
            assert t2 > t1 + 0.05, f"the plotted time did not advance: {t1} s, then {t2} s"
            changed = _changed_pixels(shot1, shot2)
            assert changed > 500, f"only {changed} pixels differ between the screenshots 3 s apart"
            proc.send_signal(signal.SIGINT)
            assert proc.wait(120) == 130, log.read()
            # both columns in one evaluation: the page's last batch may arrive between two
            t_live, x_live = map(np.array, browser.evaluate(f"[Array.from({SOURCE}.t), Array.from({SOURCE}.v_plant_x)]"))
            browser.call("Runtime.evaluate", expression="1")  # reads the request events still queued
            requests = list(browser.requests)
    finally:
        if proc.poll() is None:
            proc.kill()
    # every request the page made went to the live view's own server (page, BokehJS, websocket)
    assert requests and all(r.startswith(url.rstrip("/")) or r.startswith(("data:", "about:")) for r in requests), requests
    # the live points are the recorded rows at the same times, decimated, the last one included
    with open(out / "results.csv") as f:
        header = next(csv.reader(f))
    it, ix = header.index("time"), header.index("plant.x")
    rec = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, usecols=(it, ix))
    rows = np.searchsorted(rec[:, 0], t_live)
    assert np.array_equal(rec[rows, 0], t_live) and np.array_equal(rec[rows, 1], x_live)
    assert np.allclose(np.diff(t_live), 0.02)  # 50 points per simulated second
    assert t_live[-1] >= t2  # (a starved headless browser lags the run: the page's end is not the run's)


FLIGHT_CRASH = ROOT / "scenarios" / "flight" / "nas_fault10.toml"  # FlightSafety ends it (a crash flag) mid-flight


def test_the_end_of_a_run_reaches_the_page_without_a_terminal_and_stays_readable(tmp_path):
    """stdin not a terminal (a script, CI): the open page receives the final rows and how the run
    ended (terminated, by which flag, at which time), and OUT/live.html keeps that page after the
    server is gone. The run is paced at x0.5 so that the browser is on the page before its end;
    the test then waits for the command to end by itself (the server stays for its open pages)."""
    out = tmp_path / "crash"
    with Browser() as browser:  # started first: on a loaded machine Chromium takes many seconds to come up
        log = open(tmp_path / "run.stderr", "w+")
        proc = subprocess.Popen([sys.executable, "-m", "uavcosim.cli", "run", FLIGHT_CRASH, "--live", "0", "--realtime", "0.5",
                                 "--out", out, "--no-plots"], cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=log, text=True)
        try:
            url = None
            while url is None:
                log.seek(0)
                url = next((line.split("live view at ")[1].strip() for line in log.read().splitlines() if "live view at " in line), None)
                assert url is not None or proc.poll() is None, log.read()
                time.sleep(0.2)
            browser.open(url)
            browser.wait_for(f"Bokeh.documents.length > 0 && {SOURCE}.t.length > 0", timeout=180)
            stdout, _ = proc.communicate(timeout=600)
            status = browser.wait_for("(s => s.includes('run over') && s)(Bokeh.documents[0].get_model_by_name('status').text)",
                                      timeout=180)
            t_live, z_live = map(np.array, browser.evaluate(f"[Array.from({SOURCE}.t), Array.from({SOURCE}.v_plant_z)]"))
        finally:
            if proc.poll() is None:
                proc.kill()
    assert proc.returncode == 0, log.read()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "terminated"
    t_end = metrics["simulated_time_s"]
    # the page's end: how the run ended, by which flag, and the final row
    assert "terminated: component &#x27;safety&#x27;" in status and "crash flag" in status, status
    assert f"t = {t_end:.3f} s of 30 s" in status
    with open(out / "results.csv") as f:
        header = next(csv.reader(f))
    rec = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, usecols=(header.index("time"), header.index("plant.z")))
    assert t_live[-1] == rec[-1, 0] == t_end and z_live[-1] == rec[-1, 1]
    # the summary says it on stdout, the crash's reason last, and the final row holds the raised flag
    assert "FMU log" in stdout.splitlines()[-1] and "crash flag" in stdout.splitlines()[-1], stdout[-2000:]
    (flag_line,) = [line for line in stdout.splitlines() if "final safety.crash_flag" in line]
    assert float(flag_line.split()[-1]) > 0, flag_line
    # the page as it ended, readable with no server: the whole flight up to the crash, and its end
    page = (out / "live.html").read_text()
    assert "crash flag" in page and f"t = {t_end:.3f} s of 30 s" in page and "cdn.bokeh.org" not in page


def test_on_a_terminal_the_reason_is_printed_before_the_prompt(tmp_path):
    """stdin a terminal (a pty here): the summary, ending with the FMU's reason, and the outcome
    line come before the live view's 'press Enter' prompt, not after it."""
    import os
    import pty
    import select

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "uavcosim.cli", "run", FLIGHT_CRASH, "--live", "0", "--out", tmp_path / "o",
                             "--no-plots"], cwd=ROOT, stdin=slave, stdout=slave, stderr=slave)
    os.close(slave)
    text, deadline = "", time.monotonic() + 600
    try:
        while "press Enter" not in text:
            assert time.monotonic() < deadline and proc.poll() is None, text[-3000:]
            if select.select([master], [], [], 1.0)[0]:
                text += os.read(master, 65536).decode(errors="replace")
        os.write(master, b"\n")
        assert proc.wait(120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    before = text[:text.index("press Enter")]
    assert "FMU log    [WARNING] FlightSafety instance 'safety': crash flag" in before, before[-3000:]
    assert "results up to t = " in before and "the live view's final page: " in before
