"""Our FMUs unpacked once per content in the user cache, bytecode included (orchestrator
fmi/unpacked.py): reused by a repeat run, refused when edited in place (the bundled code's seal),
never used without its marker, one whole folder under concurrent unpacking, old folders pruned."""
from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

from _fmus_paths import REPO

from uavcosim.fmi import unpacked as unpacking
from uavcosim.fmi.instance import extracted
from uavcosim.fmi.probe_cache import digest_of_file
from uavcosim.user_cache import ENV


def _use_cache(monkeypatch, tmp_path) -> Path:
    monkeypatch.setenv(ENV, str(tmp_path / "cache"))
    return tmp_path / "cache" / "unpacked"


def test_an_fmu_is_unpacked_once_with_its_bytecode(built_fmus, monkeypatch, tmp_path):
    root = _use_cache(monkeypatch, tmp_path)
    first = unpacking.unpacked(built_fmus["QuadrotorPlant"])
    assert first == root / digest_of_file(built_fmus["QuadrotorPlant"]) and (first / unpacking.MARKER).is_file()
    sources = list((first / "resources").rglob("*.py"))
    assert sources and all((s.parent / "__pycache__").is_dir() for s in sources)
    os.utime(first / unpacking.MARKER, (0, 0))
    assert unpacking.unpacked(built_fmus["QuadrotorPlant"]) == first  # found again, nothing unpacked
    assert (first / unpacking.MARKER).stat().st_mtime > 0  # used: kept by the pruning
    assert [d.name for d in root.iterdir()] == [first.name]


def test_an_unpacked_copy_edited_in_place_is_refused(built_fmus, monkeypatch, tmp_path):
    _use_cache(monkeypatch, tmp_path)
    folder = unpacking.unpacked(built_fmus["QuadrotorPlant"])
    (plant,) = (folder / "resources").glob("*/core/plant.py")
    plant.write_text(plant.read_text() + "\n# edited\n")
    proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", "run", "scenarios/paper/nas_nominal.toml", "--out",
                           str(tmp_path / "out"), "--quiet", "--no-plots", "--stop-time", "0.005",
                           "--fmu-dir", str(built_fmus["QuadrotorPlant"].parent)],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode != 0
    assert "core/plant.py (changed)" in proc.stderr and "is not what was built" in proc.stderr


def test_a_folder_without_its_marker_is_never_used(built_fmus, monkeypatch, tmp_path):
    root = _use_cache(monkeypatch, tmp_path)
    fake = root / digest_of_file(built_fmus["PositionPD"])
    fake.mkdir(parents=True)
    (fake / "modelDescription.xml").write_text("not this")
    assert unpacking.unpacked(built_fmus["PositionPD"]) is None
    d = extracted(built_fmus["PositionPD"], ours=True)  # unpacked into this process's temporary folder instead
    assert d != fake and (d / "modelDescription.xml").read_bytes() != b"not this"


def _unpack(cache: str, fmu: str, queue) -> None:
    os.environ[ENV] = cache
    queue.put(str(unpacking.unpacked(Path(fmu))))


def test_concurrent_unpacking_gives_one_whole_folder(built_fmus, tmp_path):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_unpack, args=(str(tmp_path / "cache"), str(built_fmus["MamboSensors"]), queue))
             for _ in range(4)]
    for p in procs:
        p.start()
    answers = {queue.get(timeout=300) for _ in procs}
    for p in procs:
        p.join()
        assert p.exitcode == 0
    (folder,) = answers
    assert (Path(folder) / unpacking.MARKER).is_file() and (Path(folder) / "modelDescription.xml").is_file()
    assert [d.name for d in (tmp_path / "cache" / "unpacked").iterdir()] == [Path(folder).name]  # no temporary left


def test_folders_unused_for_long_are_pruned(built_fmus, monkeypatch, tmp_path):
    root = _use_cache(monkeypatch, tmp_path)
    old, recent = root / ("0" * 64), root / ("1" * 64)
    for d in (old, recent):
        d.mkdir(parents=True)
        (d / unpacking.MARKER).write_text("x")
    long_ago = time.time() - (unpacking.KEEP_DAYS + 1) * 86400
    os.utime(old / unpacking.MARKER, (long_ago, long_ago))
    unpacking.unpacked(built_fmus["StatePassThrough"])
    assert not old.exists() and recent.is_dir()
