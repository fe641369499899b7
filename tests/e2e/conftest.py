import sys
from pathlib import Path

import pytest

if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))

from _e2e import ROOT, uavcosim  # noqa: E402,F401  (ROOT re-exported for the fixtures below)


def report(tmp_path_factory, *settings):
    out = tmp_path_factory.mktemp("report")
    proc = uavcosim("report", *(a for s in settings for a in ("--setting", s)), "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="session")
def sampled_report(tmp_path_factory):
    """`uavcosim report --setting sampled` once per session: the six 5 ms experiments."""
    return report(tmp_path_factory, "sampled")


@pytest.fixture(scope="session")
def sampled_yaw_report(tmp_path_factory):
    """The six 5 ms experiments with the yaw move (our extension)."""
    return report(tmp_path_factory, "sampled_yaw")
