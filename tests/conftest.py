"""For the whole suite: no test writes into the real per-user cache (~/.cache/uavcosim).

Every test process, and every uavcosim process a test starts (they inherit the environment),
uses ``build/test-cache`` of this checkout instead (uavcosim.user_cache: UAVCOSIM_CACHE_DIR), one
folder shared by the xdist workers and kept between sessions like build/fmus, ignored by git.
A test of the cache's own rules sets or removes the variable itself (monkeypatch).
"""
import os
from pathlib import Path

os.environ["UAVCOSIM_CACHE_DIR"] = str(Path(__file__).resolve().parents[1] / "build" / "test-cache")
