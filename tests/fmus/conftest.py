"""Fixtures for the FMU tests.

``built_fmus``: every FMU in ``uavcosim_fmus.build.COMPONENTS``, built once per session into
``build/fmus`` of the repository (or ``$UAVCOSIM_TEST_FMU_DIR``). The build cache makes this
free when nothing changed; identifier -> path.

``toy_fmus``: the toy components of ``uavcosim_test_toy.py``, built into a session tmp dir.

``load_fmu``: instantiate an FMU through fmpy with a logger that records every message.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

# The installed pythonfmu must be in sys.modules before any FMU loads: a pythonfmu FMU loaded
# first puts its own bundled copy there (without the builder's binaries).
import pythonfmu  # noqa: E402,F401

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))  # uavcosim_test_toy (bundled into the toy FMUs), _fmus_paths

from _fmi import LoadedFmu  # noqa: E402
from _fmus_paths import REPO, TOY_COMPONENTS  # noqa: E402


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


@pytest.fixture
def load_fmu():
    """load_fmu(path, instance_name, **start_values) -> LoadedFmu, in initialisation mode."""
    import fmpy
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    loaded: list[LoadedFmu] = []
    extracted: dict[Path, tuple] = {}

    def load(path, instance_name="instance", **start):
        path = Path(path)
        if path not in extracted:
            extracted[path] = (fmpy.read_model_description(str(path)), fmpy.extract(str(path)))
        md, unzipdir = extracted[path]
        fmu = LoadedFmu(None, {v.name: v.valueReference for v in md.modelVariables})

        def logger(_env, instance, status, category, message):
            fmu.messages.append((instance.decode(), status, (category or b"").decode(), message.decode()))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        fmu._callbacks = callbacks  # keep the ctypes callbacks alive
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        slave.instantiate(callbacks=callbacks, loggingOn=True)
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        fmu.slave = slave
        fmu.set(**start)
        loaded.append(fmu)
        return fmu

    yield load
    for fmu in loaded:
        try:
            fmu.slave.terminate()
        except Exception:  # noqa: BLE001 -- may already have failed; still free it
            pass
        fmu.slave.freeInstance()
