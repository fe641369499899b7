"""Run every scenario under scenarios/ with the orchestrator of a base commit and with this tree's,
and compare the outputs: results.csv and fault_events.csv byte for byte, metrics.json key by key
(wall-time figures and the command line excluded). Exit status 1 if anything differs.

    python benchmarks/compare_outputs.py [--base REV] [--base-fmus] [--fine-stop-time T] [--fmu-dir DIR] [--only GLOB]

The base commit (default 915f4b5, the tree before issue 9) is checked out with ``git worktree``
into a temporary directory and imported through PYTHONPATH (its ``orchestrator/`` as
``uavcosim``, its ``fmus/`` as ``uavcosim_fmus``), with this venv's Python; both runs use the
same scenario files and the same built FMUs, so only the orchestrator differs; with
``--base-fmus`` the base side runs the FMUs built from the base commit's own ``fmus/`` (into the
temporary directory) and this side this tree's, for a change to the components, their loader or
their base class (results must stay bit for bit the same). The
``*_fine*.toml`` scenarios (0.025 ms, about 80 s each) run to ``--fine-stop-time`` (default 2 s);
the others in full. No plots. A scenario both sides refuse with the same message counts as equal.
"""
from __future__ import annotations

import argparse
import fnmatch
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WALL_KEYS = ("wall_time_s", "realtime_factor", "loop_time_s", "realtime_factor_loop")
ASKED_KEYS = ("command",)  # how the run was asked: names each side's --out (and --fmu-dir), not a result
NOT_SCENARIOS = ("report.toml", "report_faults.toml")  # the reports' manifests


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="915f4b5", help="the commit to compare against (default %(default)s)")
    ap.add_argument("--fine-stop-time", type=float, default=2.0, help="stop time of the *_fine* scenarios (default %(default)s s)")
    ap.add_argument("--fmu-dir", default=str(ROOT / "build" / "fmus"), help="built FMUs, shared by both sides")
    ap.add_argument("--only", default="*", help="scenario files matching this glob (relative to scenarios/)")
    ap.add_argument("--base-fmus", action="store_true", help="run the base side with the base commit's own FMUs (built here)")
    args = ap.parse_args(argv)
    scenarios = [p for p in sorted((ROOT / "scenarios").rglob("*.toml"))
                 if p.name not in NOT_SCENARIOS and fnmatch.fnmatch(str(p.relative_to(ROOT / "scenarios")), args.only)]
    subprocess.run([sys.executable, "-m", "uavcosim.cli", "build", "--out", args.fmu_dir], check=True, capture_output=True)
    with tempfile.TemporaryDirectory(prefix="uavcosim-compare-") as tmp:
        tmp = Path(tmp)
        base_path = _base_pythonpath(args.base, tmp)
        base_fmus = args.fmu_dir
        if args.base_fmus:
            base_fmus = build_base_fmus(base_path, tmp)
        try:
            differences = 0
            for sc in scenarios:
                extra = ["--stop-time", repr(args.fine_stop_time)] if "_fine" in sc.stem else []
                rel = sc.relative_to(ROOT / "scenarios")
                out_base, out_new = tmp / "base" / rel.with_suffix(""), tmp / "new" / rel.with_suffix("")
                a = _run(sc, out_base, base_fmus, extra, base_path)
                b = _run(sc, out_new, args.fmu_dir, extra, None)
                verdict = _compare(a, b, out_base, out_new)
                differences += not verdict.startswith("same")
                length = f"stop {args.fine_stop_time:g} s" if extra else "full"
                print(f"{str(rel):<45} {length:<10} {verdict:<40} base {a['seconds']:5.1f} s, new {b['seconds']:5.1f} s", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tmp / "tree")], capture_output=True)
    print(f"{len(scenarios)} scenarios, {differences} with differences")
    return 1 if differences else 0


def _base_pythonpath(rev: str, tmp: Path) -> str:
    """Check out ``rev`` and expose its two packages under their installed names."""
    tree = tmp / "tree"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev], check=True, capture_output=True)
    pkgs = tmp / "pkgs"
    pkgs.mkdir()
    (pkgs / "uavcosim").symlink_to(tree / "orchestrator")
    (pkgs / "uavcosim_fmus").symlink_to(tree / "fmus")
    probe = subprocess.run([sys.executable, "-c", "import uavcosim; print(uavcosim.__file__)"], capture_output=True,
                           text=True, env={**os.environ, "PYTHONPATH": str(pkgs)}, cwd=ROOT)
    if not probe.stdout.startswith(str(pkgs)):  # else the comparison would compare this tree with itself
        raise SystemExit(f"the base side imports uavcosim from {probe.stdout.strip() or probe.stderr.strip()}, not {pkgs}")
    return str(pkgs)


def build_base_fmus(base_path: str, tmp: Path) -> str:
    """Build the base commit's component FMUs from its own ``fmus/`` into ``tmp/base-fmus``; that folder."""
    out = str(tmp / "base-fmus")
    subprocess.run([sys.executable, "-m", "uavcosim.cli", "build", "--out", out], check=True, capture_output=True,
                   env={**os.environ, "PYTHONPATH": base_path}, cwd=tmp / "tree")
    return out


def _run(scenario: Path, out: Path, fmu_dir: str, extra: list[str], pythonpath: str | None) -> dict:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    cmd = [sys.executable, "-m", "uavcosim.cli", "run", str(scenario), "--out", str(out), "--quiet", "--no-plots",
           "--fmu-dir", fmu_dir] + extra
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    return {"rc": proc.returncode, "stderr": proc.stderr.strip(), "seconds": time.perf_counter() - t}


def _digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def _metrics(out: Path) -> dict | None:
    """metrics.json without the wall-time keys and the command line."""
    path = out / "metrics.json"
    if not path.is_file():
        return None
    doc = json.loads(path.read_text())
    for k in WALL_KEYS + ASKED_KEYS:
        doc.pop(k, None)
    return doc


def _compare(a: dict, b: dict, out_a: Path, out_b: Path) -> str:
    if a["rc"] != b["rc"]:
        return f"exit status {a['rc']} vs {b['rc']}: {(a['stderr'] or b['stderr']).splitlines()[-1:]}"
    if a["rc"] == 2:  # refused as bad input by both
        return "same (refused by both)" if a["stderr"] == b["stderr"] else "both refused, messages differ"
    for name in ("results.csv", "fault_events.csv"):
        if _digest(out_a / name) != _digest(out_b / name):
            return f"{name} differs"
    ma, mb = _metrics(out_a), _metrics(out_b)
    if ma != mb:
        keys = sorted(k for k in set(ma or {}) | set(mb or {}) if (ma or {}).get(k) != (mb or {}).get(k))
        return f"metrics.json differs: {', '.join(keys)}"
    rows = max(0, len((out_a / "results.csv").read_bytes().splitlines()) - 1) if (out_a / "results.csv").is_file() else 0
    return f"same ({(ma or {}).get('status', 'no metrics.json')}, {rows} rows)"


if __name__ == "__main__":
    sys.exit(main())
