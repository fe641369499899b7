"""Whether two runs' metrics.json agree: the same keys and statuses, every number equal to within
1e-9 of its size (tests/wheel/smoke.sh, across Pythons). Not bit for bit: Python 3.12 made sum()
of floats compensated (Neumaier), and our code sums with it (the flight's state estimator its
filter taps, fmus/core/estimator.py; the metrics the mean of the rate fitnesses), so the last bits
differ from 3.11's: measured, 66 of the NAS flight's metrics (a rate error rms
0.0006296506335666954 on 3.11, ...956 on 3.12) and the main job's rate_fitness.mean only.
Standard library only.

    python -I tests/wheel/same_metrics.py A/metrics.json B/metrics.json   # exit 1, listing the differences
"""
import json
import math
import sys

REL = 1e-9


def leaves(doc, prefix=""):
    if isinstance(doc, dict):
        for key, value in doc.items():
            yield from leaves(value, f"{prefix}.{key}" if prefix else key)
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            yield from leaves(value, f"{prefix}[{i}]")
    else:
        yield prefix, doc


def differences(a: dict, b: dict) -> list[str]:
    x, y = dict(leaves(a)), dict(leaves(b))
    out = [f"{k}: only in one" for k in sorted(set(x) ^ set(y))]
    for k in sorted(set(x) & set(y)):
        u, v = x[k], y[k]
        numbers = all(isinstance(n, int | float) and not isinstance(n, bool) for n in (u, v))
        if numbers and not math.isclose(u, v, rel_tol=REL, abs_tol=1e-300) and not (u != u and v != v):
            out.append(f"{k}: {u!r} != {v!r}")
        elif not numbers and u != v:
            out.append(f"{k}: {u!r} != {v!r}")
    return out


if __name__ == "__main__":
    docs = [json.load(open(path, encoding="utf-8"))["metrics"] for path in sys.argv[1:3]]
    found = differences(*docs)
    print("\n".join(found[:20]) or f"the same metrics (to {REL:g} relative)")
    sys.exit(1 if found else 0)
