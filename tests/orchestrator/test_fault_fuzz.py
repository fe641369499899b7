"""Seeded fault-schedule fuzz: a few hundred short runs (Source -> Copy -> Copy, 0.5-2 s of 10 ms
steps) with random faults on both connections, a random divergence bound and sometimes a
component that fails part-way. Each run must end with a status (never an exception), and its
files must agree with it exactly: the row count, the last row's time, metrics.json's status and
the INCOMPLETE marker. The expected outcome is derived from the schedule and the recorded
values, not from the run's own report.
"""
from __future__ import annotations

import csv
import json
import math
import random

import numpy as np
import pytest

from uavcosim.api import RunOptions, load_scenario, run_scenario

RUNS = 240
SEED = 20261215
H = 0.01

BASE = """
connections = ["s.y -> a.u", "a.y -> b.u"]
[simulation]
stop_time = {stop}
step = 0.01
divergence_bound = {bound}
[components.s]
fmu = "{Source}"
parameters = {{ y0 = {y0} }}
[components.a]
fmu = "{Copy}"
parameters = {{ fail_at = {fail_at} }}
[components.b]
fmu = "{Copy}"
[record]
variables = "outputs"
"""

TARGETS = ("s.y -> a.u", "a.y -> b.u")


def _fault(rng: random.Random, stop: float) -> str:
    kind = rng.choice(("gain", "bias", "stuck", "drift", "noise", "delay", "dropout"))
    lines = [f'target = "{rng.choice(TARGETS)}"', f'type = "{kind}"', f'name = "f{rng.randrange(10**9)}"']
    start = round(rng.uniform(0, stop) / H) * H
    lines.append(f"start = {start!r}")
    if rng.random() < 0.5:
        lines.append(f"end = {min(stop, start + round(rng.uniform(0, stop) / H) * H)!r}")
    param = {
        "gain": lambda: f"k = {rng.choice([0.0, -1.0, 2.0, 1e3, 1e200])!r}",
        "bias": lambda: f"b = {rng.uniform(-5, 5)!r}",
        "stuck": lambda: f"value = {rng.uniform(-5, 5)!r}",
        "drift": lambda: f"rate = {rng.uniform(-10, 10)!r}",
        "noise": lambda: f"sigma = {rng.uniform(0, 2)!r}\nseed = {rng.randrange(1000)}",
        "delay": lambda: f"steps = {rng.randrange(0, 20)}",
        "dropout": lambda: f"probability = {rng.random()!r}\nseed = {rng.randrange(1000)}",
    }[kind]()
    lines.append(param)
    return "[[faults]]\n" + "\n".join(lines) + "\n"


def _schedule(rng: random.Random) -> dict:
    stop = rng.choice([0.5, 1.0, 2.0])
    fail_at = rng.choice([-1.0, -1.0, -1.0, round(rng.uniform(0.0, stop) / H) * H])
    return {"stop": stop, "bound": rng.choice([1e9, 1e9, 50.0, 5.0]), "y0": rng.uniform(-2, 2),
            "fail_at": fail_at, "faults": [_fault(rng, stop) for _ in range(rng.randrange(0, 4))]}


def _rows(path) -> list[list[float]]:
    with open(path, newline="") as f:
        r = csv.reader(f)
        next(r)
        return [[float(x) for x in row] for row in r]


@pytest.mark.parametrize("batch", range(4))
def test_fault_schedules(batch, tfmus, tmp_path):
    rng = random.Random(SEED + batch)
    counts = {"complete": 0, "diverged": 0, "failed": 0}
    for i in range(RUNS // 4):
        s = _schedule(rng)
        text = BASE.format(stop=s["stop"], bound=s["bound"], y0=s["y0"], fail_at=s["fail_at"], Source="{Source}", Copy="{Copy}")
        text = text.replace("{Source}", str(tfmus["Source"])).replace("{Copy}", str(tfmus["Copy"])) + "".join(s["faults"])
        path = tmp_path / f"s{i}.toml"
        path.write_text(text, encoding="utf-8")
        out = tmp_path / f"o{i}"
        res = run_scenario(load_scenario(path), out, RunOptions(plots=False))  # must not raise, whatever the schedule
        where = f"batch {batch} run {i}: {path.read_text()}\n-> {res.status}: {res.message}"
        counts[res.status] += 1
        rows = _rows(out / "results.csv")
        n = int(round(s["stop"] / H))
        values = np.array([r[1:] for r in rows]) if rows else np.zeros((0, 1))
        beyond = ~(np.abs(values) <= s["bound"]).all(axis=1) if len(rows) else np.zeros(0, bool)
        k_fail = math.ceil(s["fail_at"] / H - 1e-9) if s["fail_at"] >= 0 else None
        if res.status == "diverged":  # the last row is the first beyond the bound, before any failure
            assert beyond[-1] and not beyond[:-1].any(), where
            assert k_fail is None or len(rows) <= k_fail, where
        elif res.status == "failed":  # component a failed at its first step with t >= fail_at
            assert k_fail is not None and len(rows) == k_fail, where
            assert "component 'a'" in res.message, where
            assert not beyond.any(), where
        else:
            assert res.status == "complete", where
            assert k_fail is None and len(rows) == n + 1 and not beyond.any(), where
            assert rows[-1][0] == s["stop"], where
        assert [r[0] for r in rows] == [k * H for k in range(len(rows))][:-1] + ([rows[-1][0]] if rows else []), where
        doc = json.loads((out / "metrics.json").read_text())
        assert doc["status"] == res.status, where
        assert (out / "INCOMPLETE").exists() == (res.status != "complete"), where
        assert (out / "fault_events.csv").exists(), where
    assert all(counts.values()), counts  # every outcome was exercised
