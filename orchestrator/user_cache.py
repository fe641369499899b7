"""The per-user cache folder of uavcosim: what is built or measured once and found again from any
folder (built FMUs, validation's probe results).

``UAVCOSIM_CACHE_DIR`` if set, else the platform's user cache folder (``platformdirs``:
``~/.cache/uavcosim`` on Linux, ``~/Library/Caches/uavcosim`` on macOS, ``%LOCALAPPDATA%`` on
Windows). Each user of the cache takes a subfolder of its own (:func:`cache_subdir`) and keys its
entries by content, so concurrent runs and different checkouts or installs can share one cache.
"""
from __future__ import annotations

import os
from pathlib import Path

ENV = "UAVCOSIM_CACHE_DIR"


def user_cache_dir() -> Path:
    """The cache's root folder (not created here)."""
    named = os.environ.get(ENV)
    if named:
        return Path(named).expanduser()
    import platformdirs  # imported only when a cache is used

    return Path(platformdirs.user_cache_dir("uavcosim", appauthor=False))


def cache_subdir(name: str) -> Path:
    """``<cache>/<name>``, created if missing (e.g. ``fmus``, ``probes``)."""
    d = user_cache_dir() / name
    d.mkdir(parents=True, exist_ok=True)
    return d
