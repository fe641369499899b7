"""Shared helpers of the e2e tests, in a uniquely named module: ``from conftest import`` is
ambiguous once several test folders with a conftest.py are collected in one session."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def uavcosim(*args, cwd=ROOT, timeout=600):
    """Run the CLI in a fresh process, as a user would; returns the CompletedProcess."""
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "uavcosim.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)
