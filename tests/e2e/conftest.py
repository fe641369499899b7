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


@pytest.fixture(scope="session")
def sampled_report(tmp_path_factory):
    """`uavcosim report --setting sampled` once per session: the six 5 ms experiments."""
    out = tmp_path_factory.mktemp("report")
    proc = uavcosim("report", "--setting", "sampled", "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out
