"""A process that used our FMUs exits without touching freed memory, in a host without Python and
in a Python host (fmpy), checked by valgrind's memcheck.

pythonfmu 0.7's library releases its interpreter state twice at exit (its static shared_ptr, then
its ELF destructor); now and then that corrupted the heap ("corrupted double-linked list" at the
exit of a test process). The loader orders it (fmus/loader/uavcosim_loader.c, order_wrapper_exit).
Without that order, each of these runs reports an invalid read in finalizePythonInterpreter under
_dl_fini; valgrind sees it every time, a plain run only when the freed block was reused.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import pytest

from _fmi import clean_env, model_description

PYTHON_HOST = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(sys.argv[1])
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1], sys.argv[2]), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="py_host")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
s.doStep(0.0, 0.005); s.terminate(); s.freeInstance()
"""


def _valgrind(cmd: list[str], log: Path) -> str:
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (Debian: apt install valgrind)")
    env = clean_env(PYTHONMALLOC="malloc")  # Python's own allocator hides nothing from memcheck then
    proc = subprocess.run(["valgrind", "--error-limit=no", "--num-callers=40", f"--log-file={log}", *cmd],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return log.read_text()


def _errors_at_exit(log: str) -> list[str]:
    """memcheck's invalid reads, writes and frees that happened while the process exited."""
    blocks = re.split(r"\n==\d+== \n", log)
    return [b for b in blocks if re.search(r"Invalid (read|write|free)", b)
            and ("_dl_fini" in b or "__run_exit_handlers" in b)]


def test_a_c_host_exits_cleanly(built_fmus, c_host, tmp_path):
    fmu = built_fmus["FaultBlock"]
    md = model_description(fmu)
    unzipped = Path(fmpy.extract(str(fmu), unzipdir=str(tmp_path / "fmu")))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log = _valgrind([str(c_host), str(unzipped / "binaries" / "linux64" / "FaultBlock.so"), md.guid,
                     (unzipped / "resources").as_uri(), "0.005", "3", f"{vr['u']}=0.25", str(vr["y"])],
                    tmp_path / "valgrind.log")
    assert "finalizePythonInterpreter" not in log and not _errors_at_exit(log), "\n\n".join(_errors_at_exit(log))


def test_a_python_host_exits_cleanly(built_fmus, tmp_path):
    log = _valgrind([sys.executable, "-c", PYTHON_HOST, str(built_fmus["FaultBlock"]),
                    str(tmp_path / "fmu")], tmp_path / "valgrind.log")
    assert "finalizePythonInterpreter" not in log and not _errors_at_exit(log), "\n\n".join(_errors_at_exit(log))
