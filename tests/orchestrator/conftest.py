"""Session fixtures for the orchestrator tests: small pythonfmu FMUs built once into a tmp dir."""
from __future__ import annotations

import importlib.util
import shutil
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import fmu_tools  # noqa: E402


@pytest.fixture(scope="session")
def tfmus(tmp_path_factory) -> dict[str, Path]:
    """name -> path of the test FMUs (Source, Copy, CopyNm, CopyN, Integrator, FixedStep)."""
    return fmu_tools.build_all(tmp_path_factory.mktemp("test_fmus"))


@pytest.fixture
def write_scenario(tmp_path, tfmus):
    """write_scenario(text, name="s.toml") -> path; `{Source}` etc. in the text become FMU paths."""

    def _write(text: str, name: str = "s.toml") -> Path:
        body = textwrap.dedent(text)
        for k, v in tfmus.items():
            body = body.replace("{" + k + "}", str(v))
        p = tmp_path / name
        p.write_text(body, encoding="utf-8")
        return p

    return _write


@pytest.fixture(scope="session")
def c_fmu(tmp_path_factory) -> Path:
    """The Simulink-style C FMU (thirdparty/simulink_pd), built once per session."""
    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.fail("no C compiler (cc or gcc) on PATH: the third-party swap proof needs one (Debian: apt-get install gcc)")
    repo = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("simulink_pd_build", repo / "thirdparty/simulink_pd/build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build_c_fmu(tmp_path_factory.mktemp("cfmu"))


@pytest.fixture(scope="session")
def misbehaver(tmp_path_factory) -> Path:
    """The zoo's FMI 2.0 Misbehaver (thirdparty/testfmus: segfaults, hangs, discards, terminates or
    errs on demand), built once per session; a missing C compiler fails, never skips."""
    repo = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("orchestrator_testfmus_build", repo / "thirdparty/testfmus/build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.build_misbehaver(tmp_path_factory.mktemp("misbehaver"))
