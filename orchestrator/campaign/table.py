"""The runs table: flattened metrics, the durable journal of finished rows, Parquet and CSV output.

The journal is one small JSON file per finished run (``DIR/journal/<run_id>.json``), written to
a temporary name, fsynced and renamed: after any interruption, kill -9 included, a row is either
complete on disk or absent, and ``--resume`` runs exactly the absent ones. ``runs.parquet`` and
``runs.csv`` are rebuilt from the journal (they can always be regenerated from it).
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

JOURNAL = "journal"
PARQUET = "runs.parquet"
CSV = "runs.csv"
FIXED_FIRST = ("run_id", "scenario")
FIXED_AFTER = ("status", "message", "wall_time_s", "task_time_s", "worker", "simulated_time_s", "steps")


def flatten(tree: dict, prefix: str = "") -> dict[str, Any]:
    """metrics.json's nested metrics as dotted names: ``rate_fitness.p``, ``final.plant.x``,
    ``position_settled.x.windows[0].max``; lists are indexed."""
    out: dict[str, Any] = {}

    def walk(v: Any, name: str) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                walk(x, f"{name}.{k}" if name else str(k))
        elif isinstance(v, list):
            for i, x in enumerate(v):
                walk(x, f"{name}[{i}]")
        else:
            out[name] = v

    walk(tree, prefix)
    return out


def _fsync_dir(d: Path) -> None:
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def journal_row(out_dir: Path, row: dict[str, Any]) -> None:
    """Write one finished row durably (atomic rename after fsync)."""
    d = Path(out_dir) / JOURNAL
    d.mkdir(parents=True, exist_ok=True)
    target = d / f"{row['run_id']}.json"
    tmp = d / f".{row['run_id']}.json.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(row, f, allow_nan=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, target)
    _fsync_dir(d)


def read_journal(out_dir: Path) -> dict[str, dict[str, Any]]:
    """run_id -> row of every run that finished (half-written temporaries are ignored)."""
    d = Path(out_dir) / JOURNAL
    rows: dict[str, dict[str, Any]] = {}
    if d.is_dir():
        for p in sorted(d.glob("*.json")):
            with open(p, encoding="utf-8") as f:
                row = json.load(f)
            rows[row["run_id"]] = row
    return rows


def columns_of(rows: list[dict[str, Any]], swept: list[str]) -> list[str]:
    """run_id, scenario, the swept keys, the fixed fields, then every metric in first-seen order."""
    cols = list(FIXED_FIRST) + list(swept) + list(FIXED_AFTER)
    seen = set(cols)
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                cols.append(k)
    return cols


def _arrow_column(values: list):
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds (e.g. a metric that is sometimes a string)
        return pa.array([None if v is None else str(v) for v in values])


def write_tables(out_dir: Path, rows: list[dict[str, Any]], swept: list[str]) -> tuple[Path, Path]:
    """``runs.parquet`` and ``runs.csv`` from the rows (sorted by run id), each written atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["run_id"])
    cols = columns_of(rows, swept)
    table = pa.table({c: _arrow_column([r.get(c) for r in rows]) for c in cols})
    pq_path, csv_path = out_dir / PARQUET, out_dir / CSV
    pq.write_table(table, out_dir / f".{PARQUET}.tmp")
    os.replace(out_dir / f".{PARQUET}.tmp", pq_path)
    with open(out_dir / f".{CSV}.tmp", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_cell(r.get(c)) for c in cols])
    os.replace(out_dir / f".{CSV}.tmp", csv_path)
    return pq_path, csv_path


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)  # repr: the float reads back bit for bit
    return str(v)
