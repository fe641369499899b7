"""Fixtures for the campaign tests: a misbehaving C FMU, a one-component scenario around it, and
campaign files written into a temporary folder."""
from __future__ import annotations

import os
import shutil
import subprocess
import textwrap
import zipfile
from pathlib import Path

import pytest
from campaign_helpers import CRASHY


@pytest.fixture(scope="session")
def crashy_fmu(tmp_path_factory) -> Path:
    """``Crashy.fmu`` compiled with the system C compiler against fmpy's FMI 2.0 headers."""
    import fmpy

    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        pytest.fail("no C compiler (cc/gcc): the campaign crash tests need one to build their FMU")
    out = tmp_path_factory.mktemp("crashy")
    lib = out / f"crashy{fmpy.sharedLibraryExtension}"
    inc = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run([cc, "-shared", "-fPIC", "-O1", "-std=c99", f"-I{inc}", str(CRASHY / "crashy.c"), "-o", str(lib)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    fmu = out / "Crashy.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(CRASHY / "modelDescription.xml", "modelDescription.xml")
        z.write(lib, f"binaries/{fmpy.platform}/crashy{fmpy.sharedLibraryExtension}")
    return fmu


@pytest.fixture
def crashy_scenario(tmp_path, crashy_fmu) -> Path:
    """A scenario of the one C component: 10 steps of 0.1 s, its output as the only metric."""
    p = tmp_path / "scen" / "crashy.toml"
    p.parent.mkdir()
    p.write_text(textwrap.dedent(f"""\
        name = "crashy"
        [simulation]
        stop_time = 1.0
        step = 0.1
        [components.crashy]
        fmu = "{crashy_fmu}"
        [metrics]
        final = ["crashy.y"]
        """), encoding="utf-8")
    return p


@pytest.fixture
def write_campaign(tmp_path):
    """write_campaign(text) -> path of ``campaign.toml`` in the test's folder."""

    def _write(text: str, name: str = "campaign.toml") -> Path:
        p = tmp_path / name
        p.write_text(textwrap.dedent(text), encoding="utf-8")
        return p

    return _write
