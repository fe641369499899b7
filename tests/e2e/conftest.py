import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))


def uavcosim(*args, cwd=ROOT, timeout=600):
    """Run the CLI in a fresh process, as a user would; returns the CompletedProcess."""
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "uavcosim.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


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
