"""The runs table: dotted metric names, the journal, Parquet and CSV that read back exactly."""
from __future__ import annotations

import csv

import pyarrow.parquet as pq

from uavcosim.campaign import table


def test_flatten_names_metrics_with_dots_and_indices():
    flat = table.flatten({"rate_fitness": {"p": 99.5, "window": [15.0, 25.0]},
                          "position_settled": {"x": {"rms": 0.1, "windows": [{"max": 0.2}]}},
                          "final": {"plant.x": 1.0}})
    assert flat == {"rate_fitness.p": 99.5, "rate_fitness.window[0]": 15.0, "rate_fitness.window[1]": 25.0,
                    "position_settled.x.rms": 0.1, "position_settled.x.windows[0].max": 0.2, "final.plant.x": 1.0}


def test_journal_and_tables_round_trip_exactly(tmp_path):
    rows = [{"run_id": "00001", "scenario": "s", "k": 0.1, "status": "failed", "message": "boom", "wall_time_s": 0.5},
            {"run_id": "00000", "scenario": "s", "k": 1 / 3, "status": "complete", "message": "", "wall_time_s": 0.25,
             "m.a": 0.1 + 0.2, "m.b": float("nan")}]
    for r in rows:
        table.journal_row(tmp_path, r)
    (tmp_path / table.JOURNAL / ".00002.json.tmp").write_text("{half")  # a write cut short by kill -9
    back = table.read_journal(tmp_path)
    assert sorted(back) == ["00000", "00001"]
    pq_path, csv_path = table.write_tables(tmp_path, list(back.values()), ["k"])
    t = pq.read_table(pq_path).to_pylist()
    assert [r["run_id"] for r in t] == ["00000", "00001"]
    assert t[0]["k"] == 1 / 3 and t[0]["m.a"] == 0.1 + 0.2 and t[1]["m.a"] is None
    assert t[0]["m.b"] != t[0]["m.b"]  # NaN survives
    with open(csv_path, newline="") as f:
        c = list(csv.DictReader(f))
    assert list(c[0])[:3] == ["run_id", "scenario", "k"]
    assert float(c[0]["k"]) == 1 / 3 and float(c[0]["m.a"]) == 0.1 + 0.2 and c[1]["m.a"] == ""
