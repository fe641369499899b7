"""What the campaign tests share besides fixtures: the repository's paths and the CLI in a fresh
process. A module of its own, since ``from conftest import ...`` finds another directory's
conftest when several test directories are collected together."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
CRASHY = HERE / "crashy"


def uavcosim(*args, cwd=REPO, timeout=300, env=None, **kw) -> subprocess.CompletedProcess:
    """The CLI in a fresh process, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "uavcosim.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, check=False, env={**os.environ, **(env or {})}, **kw)
