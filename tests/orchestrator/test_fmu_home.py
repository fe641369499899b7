"""Where bare-named components are built and found: --fmu-dir, UAVCOSIM_FMU_DIR, a checkout's
build/fmus, else the per-user cache keyed by the installed component package's content."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from uavcosim import fmu_home
from uavcosim.user_cache import ENV as CACHE_ENV

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def installed(tmp_path, monkeypatch):
    """The component package as a wheel installs it (site-packages/uavcosim_fmus), a cache of
    its own, no UAVCOSIM_FMU_DIR; returns the copied package's folder."""
    package = tmp_path / "site-packages" / "uavcosim_fmus"
    shutil.copytree(REPO / "fmus", package, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(fmu_home, "component_package_dir", lambda: package)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.delenv(fmu_home.ENV, raising=False)
    fmu_home.components_key.cache_clear()
    yield package
    fmu_home.components_key.cache_clear()


def test_the_flag_wins_then_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(fmu_home.ENV, str(tmp_path / "env"))
    assert fmu_home.resolve_fmu_dir(tmp_path / "flag") == tmp_path / "flag"
    assert fmu_home.resolve_fmu_dir() == tmp_path / "env"


def test_a_checkout_keeps_its_build_fmus_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.delenv(fmu_home.ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    assert fmu_home.component_package_dir() == REPO / "fmus"  # this suite runs on the editable install
    assert fmu_home.resolve_fmu_dir() == REPO / "build" / "fmus"


def test_an_installed_package_uses_a_cache_folder_keyed_by_its_content(installed, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = fmu_home.default_fmu_dir()
    assert first.parent == tmp_path / "cache" / "fmus" and first.is_dir()
    assert len(first.name) == 16 and int(first.name, 16) >= 0
    assert fmu_home.default_fmu_dir() == first  # found again
    (installed / "core" / "plant.py").write_text((installed / "core" / "plant.py").read_text() + "\n# edited\n")
    fmu_home.components_key.cache_clear()
    assert fmu_home.default_fmu_dir() != first  # another version of the components: another folder, no overwriting
    monkeypatch.setenv(fmu_home.ENV, str(tmp_path / "mine"))
    assert fmu_home.resolve_fmu_dir() == tmp_path / "mine"


def test_only_a_source_tree_beside_pyproject_counts_as_a_checkout(tmp_path):
    (tmp_path / "fmus").mkdir()
    assert fmu_home.checkout_of(tmp_path / "fmus") is None
    (tmp_path / "pyproject.toml").write_text("")
    assert fmu_home.checkout_of(tmp_path / "fmus") == tmp_path
    assert fmu_home.checkout_of(tmp_path / "uavcosim_fmus") is None


def test_without_the_component_package_bare_names_are_looked_up_in_build_fmus(monkeypatch):
    monkeypatch.setattr(fmu_home, "component_package_dir", lambda: None)
    monkeypatch.delenv(fmu_home.ENV, raising=False)
    assert fmu_home.resolve_fmu_dir() == Path("build") / "fmus"
