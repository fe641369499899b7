"""Validation's probes: several FMUs in one throw-away process (one per FMU only when it dies), and
passed probes remembered on disk by FMU content (fmi/probe_cache.py): an edited FMU, a corrupt
entry or another interpreter is probed again, and concurrent writers never leave a partial entry."""
from __future__ import annotations

import multiprocessing
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from uavcosim.fmi import binary, probe_cache
from uavcosim.fmi.model_description import read_model_description
from uavcosim.user_cache import ENV


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv(ENV, str(tmp_path / "cache"))
    binary._ANSWERED.clear()  # this process's memory of answers: the tests ask about the disk
    yield tmp_path / "cache" / "probes"
    binary._ANSWERED.clear()


@pytest.fixture
def probes_run(monkeypatch) -> list[int]:
    """How many jobs each probe process was given, in order."""
    sizes: list[int] = []
    real = binary._run_probe

    def counting(jobs):
        sizes.append(len(jobs))
        return real(jobs)

    monkeypatch.setattr(binary, "_run_probe", counting)
    return sizes


def _request(fmu: Path) -> tuple:
    md = read_model_description(fmu)
    return fmu, md.coSimulation.modelIdentifier, False, md.guid


def test_several_fmus_are_probed_in_one_process_and_a_repeat_starts_none(cache, probes_run, tfmus):
    requests = [_request(tfmus[n]) for n in ("Source", "Copy", "Integrator")]
    assert binary.binary_problems(requests) == [None, None, None]
    assert probes_run == [3]  # one process instantiated all three
    assert len(list(cache.glob("*.json"))) == 3
    binary._ANSWERED.clear()  # as a new run would be
    assert binary.binary_problems(requests) == [None, None, None]
    assert probes_run == [3]  # answered from the disk cache


def test_an_edited_fmu_is_probed_again(cache, probes_run, tfmus, tmp_path):
    fmu = shutil.copy(tfmus["Source"], tmp_path / "Source.fmu")
    assert binary.binary_problems([_request(Path(fmu))]) == [None]
    with zipfile.ZipFile(fmu, "a") as z:  # any change of content, even one the probe does not read
        z.writestr("documentation/note.txt", "edited")
    binary._ANSWERED.clear()
    assert binary.binary_problems([_request(Path(fmu))]) == [None]
    assert probes_run == [1, 1]
    assert len(list(cache.glob("*.json"))) == 2


def test_other_start_values_are_another_probe(cache, probes_run, tfmus):
    fmu = tfmus["Integrator"]
    md = read_model_description(fmu)
    v = next(v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real")
    for value in (1.0, 2.0, 1.0):
        binary._ANSWERED.clear()
        assert binary.initialisation_problems([(fmu, md.coSimulation.modelIdentifier, md.guid,
                                                (("Real", v.valueReference, value),), 0.0)]) == [None]
    assert probes_run == [1, 1]  # the third is the first's


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other key", "says failed", "empty"])
def test_a_corrupt_entry_is_never_trusted_and_is_rebuilt(cache, probes_run, tfmus, damage):
    request = _request(tfmus["Copy"])
    assert binary.binary_problems([request]) == [None]
    (entry,) = cache.glob("*.json")
    good = entry.read_text()
    entry.write_text({"garbage": "\x00\xff not json", "truncated": good[: len(good) // 2],
                      "other key": good.replace(entry.stem, "0" * 64), "says failed": good.replace("true", "false"),
                      "empty": ""}[damage])
    assert not probe_cache.passed(entry.stem)
    binary._ANSWERED.clear()
    assert binary.binary_problems([request]) == [None]
    assert probes_run == [1, 1]  # probed again
    assert entry.read_text() == good  # and rewritten


def test_a_refusal_is_not_cached(cache, tfmus, tmp_path):
    fmu = tmp_path / "Copy.fmu"
    with zipfile.ZipFile(tfmus["Copy"]) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename.endswith(".so"):
                data = b"not a library"
            dst.writestr(item, data)
    (why,) = binary.binary_problems([_request(fmu)])
    assert "cannot be loaded" in why
    assert not list(cache.glob("*.json"))


def _write_many(folder: str, key: str, n: int) -> None:
    import os

    os.environ[ENV] = folder
    for _ in range(n):
        probe_cache.record_pass(key)


def test_concurrent_writers_never_leave_a_partial_entry(cache):
    key = "ab" * 32
    probe_cache.record_pass(key)
    ctx = multiprocessing.get_context("spawn")
    writers = [ctx.Process(target=_write_many, args=(str(cache.parent), key, 300)) for _ in range(4)]
    for w in writers:
        w.start()
    reads = 0
    while any(w.is_alive() for w in writers) or reads < 100:
        assert probe_cache.passed(key)  # a whole entry, at every moment
        reads += 1
    for w in writers:
        w.join()
        assert w.exitcode == 0
    assert [p.name for p in cache.iterdir()] == [f"{key}.json"]  # no temporary file left behind


def _library(folder: Path, name: str, body: str) -> Path:
    """An unpacked 'FMU' folder whose binaries/linux64/NAME.so is the C ``body``."""
    lib = folder / name / "binaries" / "linux64" / f"{name}.so"
    lib.parent.mkdir(parents=True)
    src = folder / f"{name}.c"
    src.write_text(body)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    return folder / name


def test_a_library_that_kills_the_batch_is_blamed_alone(cache, probes_run, tmp_path):
    if not shutil.which("cc"):
        pytest.fail("no C compiler (cc) on PATH: this test builds a library that crashes its loader")
    good = _library(tmp_path, "Good", "int answer(void) { return 42; }\n")
    bad = _library(tmp_path, "Crash", "#include <signal.h>\n__attribute__((constructor)) static void boom(void) { raise(SIGSEGV); }\n")
    later = _library(tmp_path, "Later", "int other(void) { return 1; }\n")
    jobs = [binary._Job(p, f"binaries/linux64/{p.name}.so", None) for p in (good, bad, later)]
    answers = binary._probe_all(jobs)
    assert answers[0] is None and answers[2] is None
    assert answers[1] == "binaries/linux64/Crash.so: loading it killed the test process (signal 11)"
    assert probes_run == [3, 1, 1]  # the batch died at Crash: Crash and Later again, one process each
    assert len(list(cache.glob("*.json"))) == 2  # the two that passed
