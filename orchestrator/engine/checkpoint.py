"""Checkpoints: the whole state of a run at the start of one macro step, in one file, and the
restore that continues the run bit-identically (docs/checkpoints.md describes the format).

A checkpoint at step index K (t_K = t0 + K*h) is taken before anything of step K happens: every
FMU has completed its steps up to t_K, the non-feedthrough outputs are committed, the faults have
seen their samples up to step K-1 and rows 0 .. K-1 are recorded. It holds

* each component's state, as the FMU serialises it (fmi2GetFMUstate + fmi2SerializeFMUstate, FMI
  3.0 the fmi3 calls), in this process or, for an isolated component, in its worker;
* the master's: the step index and the signal vector ``sig`` (every output, the held outputs of
  multi-rate components, their pending ``next`` values, every input as last set, so delayed
  edges too);
* the faults': every mutable attribute of each fault object (schedule position, parameters as
  changed by events, t_on, stuck values, delay histories, noise/dropout generator states, event log);
* the recorder's: the rows recorded so far and how many of them are not yet flushed or checked
  for divergence, so that the resumed run's results.csv, metrics and divergence checks are the
  uninterrupted run's;
* the identity of what produced it: the scenario's canonical content and its SHA-256, each FMU's
  GUID and file SHA-256, the signal layout. A resume against anything else is refused, naming it.

The file is a zip: ``manifest.json``, ``fmu_states/<component>.bin``, ``signals.npy``,
``recorded.npy`` (numpy's format, read with pickles disallowed) and ``faults.json``.
"""
from __future__ import annotations

import collections
import dataclasses
import hashlib
import io
import json
import math
import os
import random
import zipfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, RunError
from ..fmi.model_description import is_fmi3
from ..model import Scenario, is_multiple
from ..system import System
from .plan import Layout, make_layout, make_plan, time_at

FORMAT = "uavcosim-checkpoint"
VERSION = 1
MANIFEST = "manifest.json"
SIGNALS = "signals.npy"
RECORDED = "recorded.npy"
FAULTS = "faults.json"
STATE_DIR = "fmu_states"

_REQUIRED = ("time", "step_index", "scenario", "components", "layout_sha256", "recorder")

# attributes of a fault object fixed by the scenario (rebuilt equal on resume); all others are state
_FAULT_STATIC = frozenset({"name", "target", "ratio", "schedule", "seed", "sample_dt"})


def file_name(t: float) -> str:
    """The checkpoint file of a run for the time t (``checkpoint_12s.zip``, ``checkpoint_12.005s.zip``)."""
    return f"checkpoint_{round(t, 9):g}s.zip"


# --------------------------------------------------------------------------------------------
# what may be checkpointed


def save_indices(sc: Scenario, times: Iterable[float], after: int = -1) -> list[int]:
    """The macro-step indices of the requested save times (sorted, once each). Each time must lie
    on the macro grid, at or after the start and before the stop time (and after ``after``, the
    step a resumed run starts from)."""
    t0, h, n = sc.start_time, sc.step, sc.n_steps
    ks = set()
    for t in times:
        where = f"--save-state-at {t:g}"
        if not (isinstance(t, int | float) and math.isfinite(t)):
            raise InputError(f"{where}: expected a time in s")
        x = t - t0
        if x != 0 and not is_multiple(abs(x), h):
            k = int(x // h)
            raise InputError(f"{where}: not on the macro-step grid of {sc.path} (start {t0:g} s, step {h:g} s); "
                             f"expected start + k*step, e.g. {time_at(t0, h, k):g} or {time_at(t0, h, k + 1):g}")
        k = int(round((t - t0) / h))
        if k < 0 or k >= n:
            raise InputError(f"{where}: outside the run of {sc.path}: expected {t0:g} <= T < stop time {sc.stop_time:g} s")
        if k <= after:
            raise InputError(f"{where}: not after the checkpoint the run resumes from (t = {time_at(t0, h, after):g} s)")
        ks.add(k)
    return sorted(ks)


def require_serializable(system: System, why: str) -> None:
    """Every component must declare canGetAndSetFMUstate and canSerializeFMUstate (FMI 3.0:
    canGetAndSetFMUState, canSerializeFMUState; fmpy reads both into the FMI 2.0 names). An
    isolated component's state is serialised in its worker and crosses the socket as bytes."""
    bad = []
    for name, cm in system.components.items():
        cs = cm.md.coSimulation
        missing = [f'{cap}="false"' for cap in ("canGetAndSetFMUstate", "canSerializeFMUstate") if not getattr(cs, cap, False)]
        if is_fmi3(cm.md):  # as the FMU's modelDescription.xml spells them
            missing = [m.replace("FMUstate", "FMUState") for m in missing]
        if missing:
            bad.append(f"component '{name}' ({cm.path}) declares {' and '.join(missing)}, so its state cannot be saved")
    if bad:
        raise InputError(f"{why}: every component must be able to serialise its FMU state; " + "; ".join(bad))


# --------------------------------------------------------------------------------------------
# identity: the scenario's content, the FMUs, the layout


def scenario_document(sc: Scenario) -> dict[str, Any]:
    """The scenario's content as a JSON document (file locations left out: moving the files
    changes nothing; the FMUs are identified by GUID and content hash instead)."""
    doc = dataclasses.asdict(sc)
    for key in ("path", "files", "provenance"):
        doc.pop(key, None)
    for comp in doc["components"].values():
        comp.pop("fmu_path", None)
        comp.pop("source", None)
    doc["faults"] = {f["name"]: f for f in doc["faults"]}
    return _numbers_as_floats(json.loads(json.dumps(doc, sort_keys=True, default=str)))


# where the FMUs run and how long a call may take: not part of the state (an isolated run's rows are
# the in-process run's, bit for bit), so a checkpoint resumes in process or isolated alike
_PLACEMENT = ("isolation", "step_timeout")


def _placement_left_out(doc: dict[str, Any]) -> dict[str, Any]:
    doc = {k: v for k, v in doc.items() if k not in _PLACEMENT}
    if isinstance(doc.get("components"), dict):
        doc["components"] = {name: {k: v for k, v in c.items() if k not in _PLACEMENT} if isinstance(c, dict) else c
                             for name, c in doc["components"].items()}
    return doc


def _numbers_as_floats(x: Any) -> Any:
    """300 and 300.0 set the same value (an FMU Integer gets int() of either): compare them equal."""
    if isinstance(x, dict):
        return {k: _numbers_as_floats(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_numbers_as_floats(v) for v in x]
    return float(x) if isinstance(x, int) and not isinstance(x, bool) else x


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def document_hash(doc: Any) -> str:
    return _sha256(json.dumps(doc, sort_keys=True).encode())


def fmu_identity(cm) -> dict[str, str]:
    path = Path(cm.path)
    digest = hashlib.sha256()
    if path.is_dir():  # an extracted FMU: its modelDescription stands for it
        digest.update((path / "modelDescription.xml").read_bytes())
    else:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                digest.update(chunk)
    return {"fmu": str(path), "guid": cm.md.guid, "sha256": digest.hexdigest(),
            "model_identifier": cm.md.coSimulation.modelIdentifier}


def layout_hash(layout: Layout) -> str:
    slots = sorted(f"{c}|{v}|{kind}={i}" for (c, v, kind), i in layout.slot.items())
    return document_hash({"slots": slots, "columns": layout.columns, "size": layout.size})


def _differences(a: Any, b: Any, key: str = "") -> list[str]:
    """Where two JSON documents differ, as ``key: checkpoint X, this run Y``."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b), key=str):
            sub = f"{key}.{k}" if key else str(k)
            if k not in a or k not in b:
                out.append(f"{sub}: {'only in this run' if k not in a else 'only in the checkpoint'}")
            else:
                out += _differences(a[k], b[k], sub)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _differences(x, y, f"{key}[{i}]")]
    return [] if a == b else [f"{key}: checkpoint {json.dumps(a)}, this run {json.dumps(b)}"]


# --------------------------------------------------------------------------------------------
# fault objects: every mutable attribute, as JSON (floats as Python writes them: exact, NaN kept)


def _encode(x: Any, where: str) -> Any:
    if x is None or isinstance(x, bool | int | float | str):
        return x
    if isinstance(x, collections.deque):
        return {"$deque": [_encode(v, where) for v in x], "maxlen": x.maxlen}
    if isinstance(x, random.Random):
        version, internal, gauss_next = x.getstate()
        return {"$random": [version, list(internal), gauss_next]}
    if isinstance(x, list | tuple):
        return [_encode(v, where) for v in x]
    if isinstance(x, dict) and all(isinstance(k, str) for k in x):
        return {k: _encode(v, where) for k, v in x.items()}
    raise TypeError(f"{where}: a {type(x).__name__} cannot be checkpointed")


def _decode(x: Any) -> Any:
    if isinstance(x, list):
        return [_decode(v) for v in x]
    if isinstance(x, dict):
        if "$deque" in x:
            return collections.deque((_decode(v) for v in x["$deque"]), maxlen=x["maxlen"])
        if "$random" in x:
            version, internal, gauss_next = x["$random"]
            rng = random.Random()
            rng.setstate((version, tuple(internal), gauss_next))
            return rng
        return {k: _decode(v) for k, v in x.items()}
    return x


def fault_states(faults: list) -> list[dict[str, Any]]:
    out = []
    for f in faults:
        state = {a: _encode(v, f"fault '{f.name}' attribute {a}") for a, v in vars(f).items() if a not in _FAULT_STATIC}
        out.append({"name": f.name, "type": f.type, "target": f.target, "state": state})
    return out


def restore_fault_states(faults: list, saved: list[dict[str, Any]], where: str) -> None:
    """Set the saved attributes on the run's own fault objects (the connections hold their methods)."""
    mine = [(f.name, f.type, f.target) for f in faults]
    theirs = [(s["name"], s["type"], s["target"]) for s in saved]
    if mine != theirs:
        raise InputError(f"{where}: the checkpoint's faults {theirs} are not this run's {mine}")
    for f, s in zip(faults, saved):
        for attr, value in s["state"].items():
            setattr(f, attr, _decode(value))


# --------------------------------------------------------------------------------------------
# the file


@dataclass
class Checkpoint:
    """A checkpoint file as read (nothing applied yet)."""

    path: Path
    manifest: dict[str, Any]
    states: dict[str, bytes]
    signals: np.ndarray
    recorded: np.ndarray
    faults: list[dict[str, Any]]

    @property
    def k(self) -> int:
        return int(self.manifest["step_index"])

    @property
    def time(self) -> float:
        return float(self.manifest["time"])


def _npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(array), allow_pickle=False)
    return buf.getvalue()


def write(path: Path, manifest: dict[str, Any], states: dict[str, bytes], signals: np.ndarray, recorded: np.ndarray,
          faults: list[dict[str, Any]]) -> None:
    """Write a checkpoint atomically (a partial file never carries the final name)."""
    tmp = path.with_name(path.name + ".part")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
            z.writestr(MANIFEST, json.dumps(manifest, indent=1, sort_keys=True))
            for name, data in states.items():
                z.writestr(manifest["components"][name]["state"], data)
            z.writestr(SIGNALS, _npy(signals))
            z.writestr(RECORDED, _npy(recorded))
            z.writestr(FAULTS, json.dumps(faults))
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise RunError(f"checkpoint {path}: cannot be written: {exc}") from None


def read(path: Path | str) -> Checkpoint:
    """Read a checkpoint file; InputError naming the file and what is wrong with it."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as z:
            manifest = json.loads(z.read(MANIFEST))
            if manifest.get("format") != FORMAT or manifest.get("version") != VERSION:
                raise InputError(f"{path}: not a {FORMAT} version {VERSION} file "
                                 f"(manifest says format {manifest.get('format')!r}, version {manifest.get('version')!r})")
            missing = [key for key in _REQUIRED if key not in manifest]
            if missing:
                raise InputError(f"{path}: {MANIFEST} lacks {', '.join(missing)}")
            states = {name: z.read(c["state"]) for name, c in manifest["components"].items()}
            signals = np.load(io.BytesIO(z.read(SIGNALS)), allow_pickle=False)
            recorded = np.load(io.BytesIO(z.read(RECORDED)), allow_pickle=False)
            faults = json.loads(z.read(FAULTS))
    except InputError:
        raise
    except FileNotFoundError:
        raise InputError(f"{path}: checkpoint file not found") from None
    except (OSError, zipfile.BadZipFile, KeyError, ValueError) as exc:
        raise InputError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    return Checkpoint(path, manifest, states, signals, recorded, faults)


def check_matches(ckpt: Checkpoint, system: System, layout: Layout) -> None:
    """Refuse a checkpoint of another scenario, other FMUs or another layout, naming what differs."""
    m, sc = ckpt.manifest, system.scenario
    where = f"--resume-from {ckpt.path}"
    diffs = _differences(_placement_left_out(_numbers_as_floats(m["scenario"]["document"])),
                         _placement_left_out(scenario_document(sc)))
    if diffs:
        shown = "; ".join(diffs[:8]) + (f"; ... ({len(diffs)} differences)" if len(diffs) > 8 else "")
        raise InputError(f"{where}: this run's scenario ({sc.path}) differs from the checkpoint's ({m['scenario']['path']}): {shown}")
    for name, cm in system.components.items():
        saved, now = m["components"][name], fmu_identity(cm)
        for key, what in (("guid", "GUID"), ("sha256", "file SHA-256")):
            if saved[key] != now[key]:
                raise InputError(f"{where}: component '{name}': the FMU {now['fmu']} is not the checkpoint's "
                                 f"({saved['fmu']}): {what} {now[key]} != {saved[key]}")
    if m["layout_sha256"] != layout_hash(layout) or ckpt.signals.shape != (layout.size,):
        raise InputError(f"{where}: the signal layout differs from the checkpoint's (written by another uavcosim version?)")


# --------------------------------------------------------------------------------------------
# one run's checkpointing


class Checkpointing:
    """What one run does with checkpoints: save at some step indices into ``out_dir``, and/or
    start from a checkpoint. Built by :func:`prepare`; the execution calls :meth:`attach`."""

    def __init__(self, system: System, save_at: list[int], out_dir: Path | None, resume: Checkpoint | None):
        self.system = system
        self.save_at = save_at
        self.out_dir = out_dir
        self.resume = resume
        self.written: list[Path] = []
        self._saved: set[int] = set()
        self._identity = {name: fmu_identity(cm) for name, cm in system.components.items()}

    def unwritten(self) -> list[float]:
        """The requested save times not reached (the run failed or diverged before them)."""
        sc = self.system.scenario
        return [time_at(sc.start_time, sc.step, k) for k in self.save_at if k not in self._saved]

    def attach(self, layout: Layout, insts: dict, sig: np.ndarray, faults: list, recorder) -> tuple[int, int, Callable[[int], int] | None]:
        """Restore the resumed state (if any) into the bound run; returns (first step index,
        first save index or -1, the save callback for the loop)."""
        unable = [name for name, inst in insts.items() if not hasattr(inst, "serialized_state")]
        if unable:  # an instance kind (e.g. one run in another process) that does not carry FMU states
            raise RunError(f"checkpoints: the instance of component(s) {', '.join(unable)} cannot save or restore FMU states")
        k0 = self._restore(insts, sig, faults, recorder) if self.resume is not None else 0
        pending = [k for k in self.save_at if k >= k0]

        def save(k: int) -> int:
            self._save(k, layout, insts, sig, faults, recorder)
            later = [j for j in pending if j > k]
            return later[0] if later else -1

        return k0, (pending[0] if pending else -1), (save if pending else None)

    def _restore(self, insts: dict, sig: np.ndarray, faults: list, recorder) -> int:
        ck = self.resume
        for name, inst in insts.items():
            inst.phase = f"restoring the state of checkpoint {ck.path}"
            inst.restore_serialized_state(ck.states[name])
            inst.phase = "after initialisation"
        sig[:] = ck.signals
        restore_fault_states(faults, ck.faults, f"--resume-from {ck.path}")
        rec = ck.manifest["recorder"]
        recorder.restore(ck.recorded, rec["pending"], rec["checked"])
        return ck.k

    def _save(self, k: int, layout: Layout, insts: dict, sig: np.ndarray, faults: list, recorder) -> None:
        sc = self.system.scenario
        t = time_at(sc.start_time, sc.step, k)
        path = (self.out_dir or Path(".")) / file_name(t)
        states = {name: inst.serialized_state() for name, inst in insts.items()}
        recorded, pending, checked = recorder.snapshot()
        doc = scenario_document(sc)
        components = {name: {**self._identity[name], "state": f"{STATE_DIR}/{name}.bin", "state_bytes": len(states[name])}
                      for name in insts}
        manifest = {
            "format": FORMAT, "version": VERSION, "time": t, "step_index": k, "n_steps": sc.n_steps,
            "start_time": sc.start_time, "step": sc.step, "coupling": sc.coupling,
            "scenario": {"path": str(sc.path), "sha256": document_hash(doc), "document": doc},
            "components": components, "layout_sha256": layout_hash(layout),
            "signals": {"file": SIGNALS, "size": int(sig.size)},
            "recorder": {"file": RECORDED, "rows": int(len(recorded)), "pending": pending, "checked": checked,
                         "columns": layout.columns},
            "faults": {"file": FAULTS, "count": len(faults)},
        }
        try:
            fstates = fault_states(faults)
        except TypeError as exc:
            raise RunError(f"checkpoint {path}: {exc}") from None
        write(path, manifest, states, sig.copy(), recorded, fstates)
        self.written.append(path)
        self._saved.add(k)


def prepare(system: System, out_dir: Path | None, save_state_at: Iterable[float] = (),
            resume_from: Path | str | None = None) -> Checkpointing | None:
    """Check the request before anything is instantiated: the save times, the FMUs'
    capabilities, the checkpoint against this scenario and its FMUs. None if nothing is asked."""
    times = list(save_state_at)
    if not times and resume_from is None:
        return None
    ckpt = None
    if resume_from is not None:
        require_serializable(system, f"--resume-from {resume_from}")
        ckpt = read(resume_from)
        check_matches(ckpt, system, make_layout(system, make_plan(system)))
    if times:
        require_serializable(system, "--save-state-at")
    ks = save_indices(system.scenario, times, after=ckpt.k if ckpt is not None else -1)
    return Checkpointing(system, ks, out_dir, ckpt)
