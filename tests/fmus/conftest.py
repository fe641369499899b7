"""Fixtures for the FMU tests.

``built_fmus``: every FMU in ``uavcosim_fmus.build.COMPONENTS``, built once per session into
``build/fmus`` of the repository (or ``$UAVCOSIM_TEST_FMU_DIR``). The build cache makes this
free when nothing changed; identifier -> path.

``toy_fmus``: the toy components of ``uavcosim_test_toy.py``, built into a session tmp dir.

``modified_pd_fmu``: a modified build of PositionPD (``uavcosim_test_modified_pd.py``).

``c_host``: tests/fmus/c_host/fmi_host.c compiled (a host in C that links no Python).

``load_fmu``: instantiate an FMU through fmpy with a logger that records every message.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# The installed pythonfmu must be in sys.modules before any plain pythonfmu FMU loads (e.g. the
# orchestrator's test fixtures): those bundle it under that name, without the builder's binaries.
# Ours carry it inside their own package.
import pythonfmu  # noqa: E402,F401

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))  # uavcosim_test_toy (bundled into the toy FMUs), _fmus_paths

from _fmi import LoadedFmu, free, instantiate  # noqa: E402
from _fmus_paths import MODIFIED_PD, REPO, TOY_COMPONENTS  # noqa: E402


@pytest.fixture(scope="session")
def built_fmus() -> dict[str, Path]:
    from uavcosim_fmus.build import BuildError, build_all

    out = Path(os.environ.get("UAVCOSIM_TEST_FMU_DIR", REPO / "build" / "fmus"))
    try:
        return build_all(out)
    except BuildError as exc:
        pytest.fail(f"building the component FMUs failed:\n{exc}", pytrace=False)


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory) -> dict[str, Path]:
    from uavcosim_fmus.build import build_components

    out = tmp_path_factory.mktemp("toy_fmus")
    return {r.identifier: r.path for r in build_components(TOY_COMPONENTS, out)}


@pytest.fixture(scope="session")
def modified_pd_fmu(tmp_path_factory) -> Path:
    """A modified build of PositionPD (uavcosim_test_modified_pd.py), same model identifier."""
    from uavcosim_fmus.build import build_components

    (result,) = build_components(MODIFIED_PD, tmp_path_factory.mktemp("modified_pd"))
    return result.path


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    from uavcosim_fmus import native

    exe = tmp_path_factory.mktemp("c_host") / "fmi_host"
    proc = subprocess.run([native.compiler(), "-O1", "-Wall", f"-I{native.fmi_include_dir()}",
                           str(HERE / "c_host" / "fmi_host.c"), "-o", str(exe), "-ldl"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    needed = subprocess.run(["readelf", "-d", str(exe)], capture_output=True, text=True).stdout
    assert "NEEDED" in needed and "python" not in needed.lower()
    return exe


@pytest.fixture
def load_fmu():
    """load_fmu(path, instance_name, **start_values) -> LoadedFmu, in initialisation mode."""
    loaded: list[LoadedFmu] = []

    def load(path, instance_name="instance", **start):
        fmu = instantiate(path, instance_name, initialize=False, **start)
        loaded.append(fmu)
        return fmu

    yield load
    for fmu in loaded:
        free(fmu)
