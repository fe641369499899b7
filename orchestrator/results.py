"""Results on disk: a streaming CSV writer, the fault-event log, metrics.json and the incomplete marker.

``results.csv`` has a header ``time,comp.var,...`` and one row per recorded communication point,
written in batches and flushed as the run goes, so a run that fails keeps every row computed
before the failure. Values are written with Python's shortest round-trip float repr.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

RESULTS_CSV = "results.csv"
METRICS_JSON = "metrics.json"
FAULT_EVENTS_CSV = "fault_events.csv"
INCOMPLETE_MARKER = "INCOMPLETE"


def _fmt(x: float) -> str:
    return repr(x) if math.isfinite(x) else ("nan" if x != x else ("inf" if x > 0 else "-inf"))


class CsvWriter:
    """Append rows (numpy 2-D blocks) to a CSV file; flush after every block."""

    def __init__(self, path: Path | str, columns: list[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "w", newline="", encoding="utf-8")
        self._f.write(",".join(self.columns) + "\n")
        self._f.flush()
        self.rows = 0

    def write_block(self, block: np.ndarray) -> None:
        if len(block) == 0:
            return
        rows = block.tolist()
        try:
            text = "\n".join(",".join(map(repr, r)) for r in rows)
        except Exception:  # pragma: no cover
            text = "\n".join(",".join(map(_fmt, r)) for r in rows)
        self._f.write(text + "\n")
        self._f.flush()
        self.rows += len(rows)

    def close(self) -> None:
        if not self._f.closed:
            self._f.flush()
            try:
                os.fsync(self._f.fileno())
            except OSError:  # pragma: no cover
                pass
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_results(path: Path | str) -> tuple[list[str], np.ndarray]:
    """(columns, data) of a results.csv (``nan``/``inf`` allowed)."""
    path = Path(path)
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return header, data


def write_fault_events(path: Path | str, events: list[dict[str, Any]]) -> None:
    path = Path(path)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["time", "fault", "target", "type", "active", "params"])
        for e in events:
            params = ";".join(f"{k}={v}" for k, v in e["params"].items() if v is not None)
            w.writerow([repr(float(e["time"])), e["fault"], e["target"], e["type"], str(e["active"]).lower(), params])


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    return x


def write_metrics(path: Path | str, data: dict[str, Any]) -> None:
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(_jsonable(data), f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def mark_incomplete(out_dir: Path | str, reason: str) -> None:
    Path(out_dir, INCOMPLETE_MARKER).write_text(reason.rstrip() + "\n", encoding="utf-8")


def clear_incomplete(out_dir: Path | str) -> None:
    p = Path(out_dir, INCOMPLETE_MARKER)
    if p.exists():
        p.unlink()
