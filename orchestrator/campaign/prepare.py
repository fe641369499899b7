"""Everything done on the client before the first run: build, validate every point, pack the files.

A worker may sit in an empty folder on another machine, so each scenario travels as a
:class:`Shipment`: its files (the scenario and every base it ``extends``, at their relative
places) and one FMU file per component, all named by content hash; the bytes go separately, once.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from . import _runner
from .spec import Campaign, Point

MAX_LISTED = 20  # problems listed in full; the rest are counted


@dataclass(frozen=True)
class Shipment:
    scenario: str  # path of the scenario file relative to the shipment's root
    files: tuple[tuple[str, str], ...]  # (relative path, content hash) of the scenario files
    fmus: tuple[tuple[str, str, str], ...]  # (component, content hash, file name)


@dataclass
class Prepared:
    points: list[Point]
    names: list[str]  # scenario name per campaign scenario
    shipments: list[Shipment]
    blobs: dict[str, bytes]  # content hash -> bytes

    def fingerprint_extra(self) -> bytes:
        """The content of every shipped file: a campaign resumed against changed files is refused."""
        return "".join(f"{s.scenario}:{s.files}:{s.fmus};" for s in self.shipments).encode()


def content_hash(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _ship(sc, fmus: dict[str, Path], blobs: dict[str, bytes]) -> Shipment:
    files = [Path(f).resolve() for f in sc.files]
    root = Path(os.path.commonpath([str(f.parent) for f in files]))
    entries = []
    for f in files:
        data = f.read_bytes()
        h = content_hash(data)
        blobs[h] = data
        entries.append((f.relative_to(root).as_posix(), h))
    comps = []
    for name, path in fmus.items():
        data = path.read_bytes()
        h = content_hash(data)
        blobs[h] = data
        comps.append((name, h, path.name))
    return Shipment(Path(sc.path).resolve().relative_to(root).as_posix(), tuple(entries), tuple(comps))


def _check_signature(point: Point) -> tuple:
    """What the FMU-interface checks of a point depend on: simulation and fault values, and for
    comp.var only the kind of value (its existence and type are checked, not its size)."""
    sig = []
    for k, v in sorted(point.overrides.items()):
        if k.startswith(("simulation.", "faults.")):
            sig.append((k, repr(v)))
        else:
            sig.append((k, type(v).__name__, isinstance(v, float) and v.is_integer(), v in (0, 1)))
    return (point.scenario, tuple(sig))


def prepare(campaign: Campaign, fmu_dir=None, builder=None) -> Prepared:
    """Build the components (``builder``: an :data:`uavcosim.api.ComponentBuilder`, or None to find them
    built), validate every point (all problems, not the first), pack the files."""
    names, bases = [], []
    for path in campaign.scenarios:
        sc = _runner.load_point(path, dict(campaign.fixed), label=str(campaign.path))
        bases.append((sc, _runner.build_components(sc, fmu_dir, builder)))
        names.append(sc.name)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"{campaign.path}: scenarios: two scenarios have the name {', '.join(dup)}; "
                         "the runs table tells them apart by name, so give each a distinct 'name'")
    points = campaign.points()
    problems: dict[str, list[str]] = {}  # message -> run ids
    checked: dict[tuple, str | None] = {}
    for p in points:
        try:
            sc = _runner.load_point(campaign.scenarios[p.scenario], p.overrides, label=str(campaign.path))
            sig = _check_signature(p)
            if sig not in checked:
                try:
                    _runner.check_against_fmus(sc, fmu_dir, results_csv=campaign.keep == "csv")
                    checked[sig] = None
                except InputError as exc:
                    checked[sig] = str(exc)
            if checked[sig] is not None:
                raise InputError(checked[sig])
        except InputError as exc:
            problems.setdefault(str(exc), []).append(p.run_id)
    if problems:
        lines = []
        for msg, ids in list(problems.items())[:MAX_LISTED]:
            which = f"run {ids[0]}" if len(ids) == 1 else f"{len(ids)} runs ({ids[0]}, ...)"
            lines.append(f"  - {which}: {msg}")
        if len(problems) > MAX_LISTED:
            lines.append(f"  - ... and {len(problems) - MAX_LISTED} more distinct problems")
        raise InputError(f"{campaign.path}: {sum(map(len, problems.values()))} of {len(points)} points are invalid; "
                         "nothing was run:\n" + "\n".join(lines))
    blobs: dict[str, bytes] = {}
    shipments = [_ship(sc, fmus, blobs) for sc, fmus in bases]  # every file exists: the checks above read them
    return Prepared(points, names, shipments, blobs)


def materialise(shipment: Shipment, blobs: dict[str, bytes], cache: Path) -> tuple[Path, dict[str, str]]:
    """On a worker: lay the shipment out under ``cache`` (written once per content hash, atomically);
    return (scenario file, component -> FMU file)."""
    tree = cache / "trees" / content_hash(repr(shipment.files).encode())[:16]
    for rel, h in shipment.files:
        _write_once(tree / rel, blobs[h])
    fmus = {}
    for comp, h, name in shipment.fmus:
        target = cache / "fmus" / h[:16] / name
        _write_once(target, blobs[h])
        fmus[comp] = str(target)
    return tree / shipment.scenario, fmus


def _write_once(target: Path, data: bytes) -> None:
    if target.is_file() and target.stat().st_size == len(data):
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    # a temporary name of its own per writer: two workers (processes, or threads of one process)
    # may lay out the same file at once; both write the same bytes, and the last rename wins
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def default_cache() -> Path:
    """Where a worker keeps shipped files: ``$UAVCOSIM_CAMPAIGN_CACHE`` or a per-user temp folder."""
    env = os.environ.get("UAVCOSIM_CAMPAIGN_CACHE")
    return Path(env) if env else Path(tempfile.gettempdir()) / f"uavcosim-campaign-cache-{os.getuid()}"
