"""A run that segfaults or hangs in native code is a row (crashed / timeout); the campaign completes."""
from __future__ import annotations

import pytest

from uavcosim.campaign.engine import run_campaign


@pytest.mark.parametrize("workers", [1, 2])
def test_segfault_is_crashed_row_and_hang_is_timeout_row(write_campaign, crashy_scenario, tmp_path, workers):
    camp = write_campaign(f"""
        name = "crashy"
        scenarios = ["{crashy_scenario}"]
        timeout = 3.0
        [grid]
        "crashy.mode" = [1, 2, 0]   # with one worker the good run comes after the crash and the hang
        """)
    res = run_campaign(camp, tmp_path / "out", workers=workers, show_progress=False)
    by_mode = {r["crashy.mode"]: r for r in res.rows}
    assert by_mode[0]["status"] == "complete" and by_mode[0]["final.crashy.y"] == 1.0
    assert by_mode[1]["status"] == "crashed"
    assert "SIGSEGV" in by_mode[1]["message"]
    assert "crashy: writing through NULL at t = 0" in by_mode[1]["message"]  # the child's last output is quoted
    assert by_mode[2]["status"] == "timeout"
    assert "3 s" in by_mode[2]["message"]
    assert len(res.rows) == 3 and res.ran == 3


def test_a_child_that_died_between_runs_is_replaced_without_losing_a_row(crashy_scenario, crashy_fmu, tmp_path):
    """E.g. the thread that started it ended (PR_SET_PDEATHSIG follows the thread): no point was
    running, so the next point runs in a fresh child and is not a 'crashed' row."""
    import signal

    from uavcosim.campaign.sandbox import Sandbox

    sb = Sandbox(tmp_path / "logs")
    sb.start()
    first = sb.proc
    first.send_signal(signal.SIGKILL)
    first.wait()
    reply = sb.run({"scenario": str(crashy_scenario), "overrides": {}, "fmus": {"crashy": str(crashy_fmu)}, "keep": False}, 30)
    try:
        assert reply["status"] == "complete", reply
        assert reply["metrics"]["final.crashy.y"] == 1.0 and sb.proc is not first
    finally:
        sb.close()
