"""Run every scenario with a base commit as it was (its orchestrator, its FMUs, its scenario file)
and with this tree, and compare what they computed: for a change of the FMUs themselves.

    python benchmarks/compare_fmu_outputs.py [--base REV] [--only GLOB] [--fine-stop-time T]

compare_outputs.py compares two orchestrators on the same FMUs and scenario files; here the base
side also builds its own FMUs (into a temporary folder) and runs its own copy of each scenario,
so a changed component shows. results.csv is compared as text, row for row, on the columns both
sides have (a changed FMU may add outputs, which are new columns), together with the run's
status, message and simulated time. A scenario the base commit does not have is listed as new.
Third-party FMUs (build/fmus/thirdparty) are this tree's on both sides. Exit status 1 if
anything differs.
"""
from __future__ import annotations

import argparse
import csv
import fnmatch
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import compare_outputs as co  # this folder's: the base checkout and one run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD", help="the commit to compare against (default %(default)s)")
    ap.add_argument("--fine-stop-time", type=float, default=2.0, help="stop time of the *_fine* scenarios (default %(default)s s)")
    ap.add_argument("--fmu-dir", default=str(co.ROOT / "build" / "fmus"), help="this tree's built FMUs")
    ap.add_argument("--only", default="*", help="scenario files matching this glob (relative to scenarios/)")
    args = ap.parse_args(argv)
    root = co.ROOT / "scenarios"
    scenarios = [p for p in sorted(root.rglob("*.toml")) if p.name not in co.NOT_SCENARIOS and "campaigns" not in p.parts
                 and fnmatch.fnmatch(str(p.relative_to(root)), args.only)]
    subprocess.run([sys.executable, "-m", "uavcosim.cli", "build", "--out", args.fmu_dir], check=True, capture_output=True)
    differences = 0
    with tempfile.TemporaryDirectory(prefix="uavcosim-compare-fmus-") as tmp:
        tmp = Path(tmp)
        base_path = co._base_pythonpath(args.base, tmp)
        tree, base_fmus = tmp / "tree", tmp / "base-fmus"
        try:
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"PYTHONPATH": base_path}
            subprocess.run([sys.executable, "-m", "uavcosim.cli", "build", "--out", str(base_fmus)], check=True,
                           capture_output=True, env=env, cwd=tree)
            third = Path(args.fmu_dir) / "thirdparty"
            if third.is_dir():
                (tree / "build" / "fmus").mkdir(parents=True, exist_ok=True)
                (tree / "build" / "fmus" / "thirdparty").symlink_to(third)
            for sc in scenarios:
                rel = sc.relative_to(root)
                if not (tree / "scenarios" / rel).is_file():
                    print(f"{str(rel):<45} new scenario", flush=True)
                    continue
                extra = ["--stop-time", repr(args.fine_stop_time)] if "_fine" in sc.stem else []
                out_a, out_b = tmp / "base" / rel.with_suffix(""), tmp / "new" / rel.with_suffix("")
                a = co._run(tree / "scenarios" / rel, out_a, str(base_fmus), extra, base_path)
                b = co._run(sc, out_b, args.fmu_dir, extra, None)
                verdict = compare(a, b, out_a, out_b)
                differences += not verdict.startswith("same")
                print(f"{str(rel):<45} {verdict}", flush=True)
        finally:
            subprocess.run(["git", "-C", str(co.ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True)
    print(f"{len(scenarios)} scenarios, {differences} with differences")
    return 1 if differences else 0


def _read(out: Path):
    path, metrics = out / "results.csv", out / "metrics.json"
    rows = list(csv.reader(path.open())) if path.is_file() else []
    doc = json.loads(metrics.read_text()) if metrics.is_file() else {}
    return rows, doc


def compare(a: dict, b: dict, out_a: Path, out_b: Path) -> str:
    if a["rc"] != b["rc"]:
        return f"exit status {a['rc']} vs {b['rc']}: {(a['stderr'] or b['stderr']).splitlines()[-1:]}"
    (ra, ma), (rb, mb) = _read(out_a), _read(out_b)
    if not ra or not rb:
        return "same (no results on either side)" if a["stderr"] == b["stderr"] else "no results, messages differ"
    common = [c for c in ra[0] if c in rb[0]]
    ia, ib = [ra[0].index(c) for c in common], [rb[0].index(c) for c in common]
    ends = f"end {ma.get('simulated_time_s')} s -> {mb.get('simulated_time_s')} s ({ma.get('status')} -> {mb.get('status')})"
    for k, (x, y) in enumerate(zip(ra[1:], rb[1:]), start=1):
        if [x[i] for i in ia] != [y[j] for j in ib]:
            cols = [c for c, i, j in zip(common, ia, ib) if x[i] != y[j]]
            last = k == min(len(ra), len(rb)) - 1
            return f"differs from t = {x[0]} s{' (the last row)' if last else ''} in {', '.join(cols[:4])}; {ends}"
    if len(ra) != len(rb) or ma.get("message") != mb.get("message"):
        return f"same rows up to the shorter run's end; {ends}"
    return f"same ({ma.get('status')}, {len(ra) - 1} rows; {len(rb[0]) - len(common)} new columns)"


if __name__ == "__main__":
    sys.exit(main())
