"""The progress line: done/total, counts by status, and an estimate from this invocation's own rate."""
from __future__ import annotations

import io

from uavcosim.campaign.progress import CampaignProgress


def test_line_counts_statuses_and_estimates_from_this_invocation_only():
    out = io.StringIO()
    p = CampaignProgress("camp", 10, already=["complete", "complete", "failed"], stream=out)
    assert "eta -" in p.line()  # nothing ran yet in this invocation: no rate to extrapolate
    p.t0 -= 2.0  # pretend two seconds have passed
    for s in ("complete", "crashed"):
        p.update(s)
    line = p.line()
    assert "5/10" in line and "complete 3  failed 1  crashed 1" in line
    assert "eta 5 s" in line and "60 runs/min" in line  # 2 runs in 2 s, 5 left
    assert out.getvalue().count("\n") >= 1  # not a TTY: whole lines
