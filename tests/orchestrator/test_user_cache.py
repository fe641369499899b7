"""The per-user cache folder: UAVCOSIM_CACHE_DIR wins, else the platform's user cache."""
from __future__ import annotations

from uavcosim.user_cache import ENV, cache_subdir, user_cache_dir


def test_the_environment_variable_names_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV, str(tmp_path / "c"))
    assert user_cache_dir() == tmp_path / "c"
    assert cache_subdir("probes") == tmp_path / "c" / "probes" and (tmp_path / "c" / "probes").is_dir()


def test_without_it_the_platforms_user_cache_folder(monkeypatch, tmp_path):
    monkeypatch.delenv(ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert user_cache_dir() == tmp_path / "uavcosim"
