"""The FMUs in a host without Python: a C program (compiled here, linking no Python, no LD_PRELOAD)
loads each built FMU's linux64 binary, runs two instances for 1000 steps, and must print the same
outputs as fmpy computes for the same inputs in this process."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

from uavcosim_fmus import build
from _fmi import EXCITING_INPUTS as INPUTS
from _fmi import clean_env, free, instantiate, model_description

SYSTEM_LIBPYTHON = f"libpython3.{sys.version_info.minor}.so.1.0"  # Debian's package libpython3.11 (installed here)
STEPS = 1000
H = 0.005


def _run_host(c_host, fmu: Path, inputs: dict, env=None, steps=STEPS):
    md = model_description(fmu)
    unzipped = Path(fmpy.extract(str(fmu)))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    args = [str(c_host), str(unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"),
            md.guid, (unzipped / "resources").as_uri(), repr(H), str(steps),
            ",".join(f"{vr[n]}={v!r}" for n, v in inputs.items()), ",".join(str(vr[n]) for n in outputs)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, env=env or clean_env())
    return proc, outputs


def _fmpy_outputs(fmu: Path, inputs: dict, outputs: list[str]) -> list[float]:
    inst = instantiate(fmu, "fmpy", **inputs)
    try:
        for i in range(STEPS):
            inst.set(**inputs)
            inst.slave.doStep(i * H, H)
        return inst.get(*outputs)
    finally:
        free(inst)


def test_c_host_without_python_runs_every_fmu_like_fmpy(built_fmus, c_host):
    assert set(INPUTS) == set(built_fmus)
    for ident, fmu in built_fmus.items():
        proc, outputs = _run_host(c_host, fmu, INPUTS[ident])
        assert proc.returncode == 0, f"{ident}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        recorded = build.read_build_info(fmu)["libpython"]
        assert f"LOG c_host_0 0 logAll: loaded CPython 3.{sys.version_info.minor}." in proc.stderr
        assert f"from {recorded} (recorded at build)" in proc.stderr, proc.stderr
        lines = proc.stdout.splitlines()
        assert len(lines) == 2, proc.stdout
        expected = _fmpy_outputs(fmu, INPUTS[ident], outputs)
        for line in lines:
            got = [float(x) for x in line.split(":")[1].split()]
            assert got == expected, f"{ident}: C host {got} != fmpy {expected}"


CLEAN_HOST_PATH = "/usr/bin:/bin"  # what `env -i PATH=/usr/bin:/bin HOST` gives a host


def _fake_prefix(root: Path) -> Path:
    """A folder whose bin/python3 belongs to another 'installation': lib/python3.X/os.py is there
    (CPython takes it for a prefix), the rest of a standard library is not. A host whose
    interpreter took its home from this python3 on PATH cannot even import `encodings`."""
    minor = sys.version_info.minor
    (root / "bin").mkdir(parents=True)
    (root / "lib" / f"python3.{minor}").mkdir(parents=True)
    (root / "lib" / f"python3.{minor}" / "os.py").write_text("# not a standard library\n")
    python3 = root / "bin" / "python3"
    python3.write_text("#!/bin/sh\nexit 1\n")
    python3.chmod(0o755)
    return root / "bin"


def test_every_fmu_in_a_host_started_with_a_clean_environment(built_fmus, c_host):
    """`env -i PATH=/usr/bin:/bin HOST`: no PYTHONHOME, no preload, whatever /usr/bin/python3 is
    (another CPython's prefix on this machine); every FMU runs two instances like fmpy, on the
    standard library of the interpreter it loaded, which the one log message names."""
    for ident, fmu in built_fmus.items():
        proc, outputs = _run_host(c_host, fmu, INPUTS[ident], env={"PATH": CLEAN_HOST_PATH})
        assert proc.returncode == 0, f"{ident}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        info = build.read_build_info(fmu)
        assert f"from {info['libpython']} (recorded at build), home {info['pythonhome']} (recorded at build)" \
            in proc.stderr, proc.stderr
        expected = _fmpy_outputs(fmu, INPUTS[ident], outputs)
        lines = proc.stdout.splitlines()
        assert len(lines) == 2, proc.stdout
        for line in lines:
            assert [float(x) for x in line.split(":")[1].split()] == expected, ident


def test_a_python3_of_another_prefix_first_on_path_does_not_choose_the_home(built_fmus, c_host, tmp_path):
    """The clean-host case reproduced on any machine: the first python3 on PATH belongs to a
    prefix without this library's standard library. The recorded home is used, and for a library
    named by the variable (no recorded home applies) the home found beside the library."""
    fake_bin = _fake_prefix(tmp_path / "other")
    fmu = built_fmus["PositionPD"]
    info = build.read_build_info(fmu)
    expected = _fmpy_outputs(fmu, INPUTS["PositionPD"], _run_host(c_host, fmu, {}, steps=1)[1])
    for extra, says in (({}, f"home {info['pythonhome']} (recorded at build)"),
                        ({"UAVCOSIM_PYTHON_LIBRARY": info["libpython"]},
                         f"home {info['pythonhome']} (the library's installation)")):
        proc, _ = _run_host(c_host, fmu, INPUTS["PositionPD"], env={"PATH": f"{fake_bin}:{CLEAN_HOST_PATH}", **extra})
        assert proc.returncode == 0, f"{extra}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
        assert says in proc.stderr, proc.stderr
        assert [float(x) for x in proc.stdout.splitlines()[0].split(":")[1].split()] == expected


def test_pythonhome_given_by_the_user_is_kept_and_named(built_fmus, c_host):
    info = build.read_build_info(built_fmus["FaultBlock"])
    proc, _ = _run_host(c_host, built_fmus["FaultBlock"], {}, steps=1,
                        env={"PATH": CLEAN_HOST_PATH, "PYTHONHOME": info["pythonhome"]})
    assert proc.returncode == 0, proc.stderr
    assert f"home {info['pythonhome']} ($PYTHONHOME)" in proc.stderr, proc.stderr


def test_a_libpython_named_by_the_variable_is_used(built_fmus, c_host):
    """The system's libpython by soname (Debian's /usr/lib/python3.11 standard library, not the
    build interpreter's) runs the FMU to the same numbers."""
    fmu = built_fmus["PositionPD"]
    proc, outputs = _run_host(c_host, fmu, INPUTS["PositionPD"], env=clean_env(UAVCOSIM_PYTHON_LIBRARY=SYSTEM_LIBPYTHON))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"from {SYSTEM_LIBPYTHON} ($UAVCOSIM_PYTHON_LIBRARY)" in proc.stderr
    expected = _fmpy_outputs(fmu, INPUTS["PositionPD"], outputs)
    assert [float(x) for x in proc.stdout.splitlines()[0].split(":")[1].split()] == expected


def test_no_python_library_gives_null_and_says_what_to_set(built_fmus, c_host):
    proc, _ = _run_host(c_host, built_fmus["PositionPD"], {}, steps=1,
                        env=clean_env(UAVCOSIM_PYTHON_LIBRARY="/nonexistent/libpython3.11.so.1.0"))
    assert proc.returncode == 4, proc.stderr  # fmi2Instantiate returned NULL
    assert "no CPython >= 3.11 shared library found" in proc.stderr
    assert "/nonexistent/libpython3.11.so.1.0" in proc.stderr and "UAVCOSIM_PYTHON_LIBRARY" in proc.stderr


def test_a_library_that_is_not_cpython_is_refused(built_fmus, c_host):
    """A library that is not CPython >= 3.11 is named and refused (here: the C library)."""
    proc, _ = _run_host(c_host, built_fmus["PositionPD"], {}, steps=1,
                        env=clean_env(UAVCOSIM_PYTHON_LIBRARY="libc.so.6"))
    assert proc.returncode == 4 and "libc.so.6: not a CPython library" in proc.stderr, proc.stderr


def test_loader_source_and_both_binaries_are_in_the_fmu(built_fmus):
    for ident, fmu in built_fmus.items():
        names = set(zipfile.ZipFile(fmu).namelist())
        assert {f"binaries/linux64/{ident}.so", "binaries/linux64/pythonfmu-export.so",
                "sources/uavcosim_loader.c", "sources/fmi2Functions.h", "sources/BUILD.txt"} <= names, ident


def test_the_binary_rebuilt_from_the_fmus_own_sources_runs(built_fmus, c_host, tmp_path):
    """sources/ is enough to rebuild the loader (as sources/BUILD.txt says), and the result runs."""
    from uavcosim_fmus import native

    fmu = built_fmus["FaultBlock"]
    unzipped = tmp_path / "fmu"
    zipfile.ZipFile(fmu).extractall(unzipped)
    binary = unzipped / "binaries" / "linux64" / "FaultBlock.so"
    binary.unlink()
    proc = subprocess.run([native.compiler(), *native.CFLAGS, "-I.", "uavcosim_loader.c", "-o", str(binary),
                           *native.LIBS], cwd=unzipped / "sources", capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    md = model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    proc = subprocess.run([str(c_host), str(binary), md.guid, (unzipped / "resources").as_uri(), repr(H), "10",
                           f"{vr['u']}=0.25", str(vr["y"])], capture_output=True, text=True, timeout=60,
                          env=clean_env(UAVCOSIM_PYTHON_LIBRARY=build.read_build_info(fmu)["libpython"],
                                        PATH=CLEAN_HOST_PATH))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["instance", "0:", "0.25", "instance", "1:", "0.25"]
    assert "(the library's installation)" in proc.stderr, proc.stderr


def test_each_fmu_documents_its_interface_with_a_reference_plot(built_fmus):
    for ident, fmu in built_fmus.items():
        with zipfile.ZipFile(fmu) as zf:
            page = zf.read("documentation/index.html").decode()
            png = zf.read("documentation/reference_run.png")
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000, ident
        assert f"<h1>{ident}</h1>" in page and '<img src="reference_run.png"' in page
        for v in model_description(fmu).modelVariables:
            assert f"<td><code>{v.name}</code></td>" in page, (ident, v.name)
        assert "Runtime requirement:</b> CPython &gt;= 3.11" in page
