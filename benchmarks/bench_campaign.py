"""Campaign speed: the same runs with 1 and 2 workers and as a shell loop of `uavcosim run`;
the campaign machinery's cost per run; memory per worker over many runs.

    python benchmarks/bench_campaign.py [--runs 32] [--repeat 3] [--memory-runs 500] [--skip-loop]

The campaign: scenarios/paper/nas_nominal.toml (30 s at 5 ms) with ``plant.m`` drawn for each run,
so every run is a different point. Each campaign is timed from the shell as a user runs it
(`uavcosim campaign ... --workers N`), start-up included: Python, the Dask cluster, validation of
every point, shipping the FMUs. Medians of --repeat. The shell loop runs `uavcosim run --set
plant.m=... --no-plots --quiet` once per point, one after another. "The machine": the same runs as
plain function calls in 1 process and split over 2 processes (no Dask, no sandbox, no results.csv),
timed right after each campaign pair: on a shared virtual machine the parallelism two busy cores
give varies with the host's load, and this is the ceiling any 2-worker campaign can reach then.

Machinery per run, with one worker (runs one after another): on the worker, the task's time minus
the run's own wall time (what metrics.json reports for a `uavcosim run`); end to end, the median
interval between two finished rows (journal files' times: scheduling, shipping, the sandbox, the
journal, everything but the fixed start-up) against the run's own time.

Memory: a campaign of --memory-runs runs with 2 workers and the sandbox never replaced (unless
--sandbox-max-runs; UAVCOSIM_SANDBOX_MAX_RUNS), the RSS of the campaign process (the client, the
scheduler and the workers' threads) and of each worker's sandbox child, sampled once a second
against the number of finished runs.
"""
from __future__ import annotations

import argparse
import itertools
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper" / "nas_nominal.toml"


def campaign_file(folder: Path, runs: int, seed: int) -> Path:
    p = folder / f"bench_{runs}_{seed}.toml"
    p.write_text(f'name = "bench"\nscenarios = ["{SCENARIO}"]\n[random]\nsamples = {runs}\nseed = {seed}\n'
                 '"plant.m" = { uniform = [0.06, 0.065] }\n', encoding="utf-8")
    return p


def run_cli(args: list[str], env: dict | None = None) -> tuple[float, str]:
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **(env or {})}, check=False)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"uavcosim {' '.join(args)} failed:\n{proc.stderr}")
    return wall, proc.stdout


def table(out: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(out / "runs.parquet").to_pylist()


def timed_campaign(folder: Path, runs: int, workers: int, seed: int) -> dict:
    out = folder / f"out_{workers}_{seed}"
    wall, stdout = run_cli(["campaign", str(campaign_file(folder, runs, seed)), "--out", str(out), "--workers", str(workers),
                            "--no-plots"])
    rows = table(out)
    assert len(rows) == runs and all(r["status"] == "complete" for r in rows), [r["message"] for r in rows]
    start_up = float(re.search(r"start-up ([0-9.]+) s", stdout).group(1))
    done = sorted(p.stat().st_mtime for p in (out / "journal").glob("*.json"))
    return {"wall": wall, "start_up": start_up, "rows": rows, "intervals": [b - a for a, b in itertools.pairwise(done)]}


def plain_runs(n: int, seed: int) -> None:
    """In this process: ``n`` runs of the campaign's points one after another, without Dask, the
    sandbox or results.csv (what a campaign run does, nothing else): the machine's own parallelism."""
    import random

    from uavcosim.campaign import _runner

    fmus = {name: str(p) for name, p in _runner.build_components(_runner.load_point(SCENARIO, {}), None).items()}
    rng = random.Random(seed)
    for _ in range(n):
        with tempfile.TemporaryDirectory() as out:
            _runner.run_point(SCENARIO, {"plant.m": rng.uniform(0.06, 0.065)}, fmus, out, results_csv=False)


def timed_plain(runs: int, processes: int, seed: int) -> float:
    """Wall time of ``runs`` plain runs split over ``processes`` processes started together."""
    cmd = [sys.executable, __file__, "--plain-runs", str(runs // processes), "--seed", str(seed)]
    t = time.perf_counter()
    procs = [subprocess.Popen(cmd, cwd=ROOT) for _ in range(processes)]
    if any(p.wait() != 0 for p in procs):
        raise SystemExit("a plain run failed")
    return time.perf_counter() - t


def rss_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def memory_run(folder: Path, runs: int, max_runs: int) -> list[tuple[int, dict[int, tuple[int, int]]]]:
    """[(finished runs, {sandbox pid: (RSS of the campaign process, RSS of the sandbox) in kB})] once a second."""
    out = folder / f"out_memory_{max_runs}"
    cmd = [sys.executable, "-m", "uavcosim.cli", "campaign", str(campaign_file(folder, runs, 99)), "--out", str(out),
           "--workers", "2", "--no-plots", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env={**os.environ, "UAVCOSIM_SANDBOX_MAX_RUNS": str(max_runs)})
    samples = []
    while proc.poll() is None:
        time.sleep(1.0)
        done = len(list((out / "journal").glob("*.json"))) if (out / "journal").is_dir() else 0
        # the workers are threads of the campaign process; their sandboxes are its children
        sandboxes = [c for c in children(proc.pid) if "uavcosim.campaign.sandbox" in Path(f"/proc/{c}/cmdline").read_text(errors="replace")]
        if sandboxes:
            samples.append((done, {s: (rss_kb(proc.pid), rss_kb(s)) for s in sandboxes}))
    if proc.returncode != 0:
        raise SystemExit("the memory campaign failed")
    return samples


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--memory-runs", type=int, default=500, help="0 skips the memory measurement")
    ap.add_argument("--skip-loop", action="store_true", help="skip the shell loop of `uavcosim run`")
    ap.add_argument("--skip-speed", action="store_true", help="only the memory measurement")
    ap.add_argument("--sandbox-max-runs", type=int, default=0,
                    help="replace each sandbox after this many runs in the memory measurement (default 0: never, to see any growth)")
    ap.add_argument("--plain-runs", type=int, default=0, help=argparse.SUPPRESS)  # the child of timed_plain
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.plain_runs:
        plain_runs(args.plain_runs, args.seed)
        return 0
    run_cli(["build"])  # so that no timing below includes building the FMUs
    print(f"machine         {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start (other work shares the cores)")
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        folder = Path(tmp)
        if not args.skip_speed:
            res = {1: [], 2: []}
            plain = {1: [], 2: []}
            for rep in range(args.repeat):
                for w in (1, 2):  # interleaved, so slow phases of a shared machine hit both
                    res[w].append(timed_campaign(folder, args.runs, w, seed=rep))
                for n in (1, 2):
                    plain[n].append(timed_plain(args.runs, n, seed=rep))
            sim = 30.0 * args.runs
            t1 = statistics.median(r["wall"] for r in res[1])
            t2 = statistics.median(r["wall"] for r in res[2])
            print(f"campaign        {args.runs} runs of {SCENARIO.name} (30 s at 5 ms each), median of {args.repeat}, start-up included")
            for w, t in ((1, t1), (2, t2)):
                walls = ", ".join(f"{r['wall']:.1f}" for r in res[w])
                print(f"  {w} worker{'s' if w > 1 else ' '}     {t:6.1f} s  ({walls})  {args.runs / t:.2f} runs/s, {sim / t:.0f} simulated s/s"
                      f"; start-up {statistics.median(r['start_up'] for r in res[w]):.1f} s")
            pairs = ", ".join(f"{a['wall'] / b['wall']:.2f}" for a, b in zip(res[1], res[2]))
            print(f"  speed-up      {t1 / t2:.2f}x with 2 workers vs 1 (each interleaved pair: {pairs})")
            p1, p2 = statistics.median(plain[1]), statistics.median(plain[2])
            ppairs = ", ".join(f"{a / b:.2f}" for a, b in zip(plain[1], plain[2]))
            print(f"  the machine   {p1 / p2:.2f}x: the same runs without Dask, sandbox or results.csv, in 2 processes "
                  f"({p2:.1f} s) vs 1 ({p1:.1f} s), same moments (pairs: {ppairs}); the ceiling of any 2-worker speed-up")
            if not args.skip_loop:
                ms = [r["plant.m"] for r in res[1][0]["rows"]]
                t = time.perf_counter()
                for i, m in enumerate(ms):
                    run_cli(["run", str(SCENARIO), "--set", f"plant.m={m!r}", "--out", str(folder / "loop" / str(i)), "--quiet", "--no-plots"])
                tl = time.perf_counter() - t
                print(f"  shell loop    {tl:6.1f} s  {args.runs / tl:.2f} runs/s, {sim / tl:.0f} simulated s/s "
                      f"(uavcosim run ... --no-plots, one after another; x{tl / t1:.2f} the 1-worker campaign's time)")
            one = [r for rep in res[1] for r in rep["rows"]]
            run_wall = statistics.median(r["wall_time_s"] for r in one)
            task_over = statistics.median(r["task_time_s"] - r["wall_time_s"] for r in one)
            e2e = statistics.median(i for rep in res[1] for i in rep["intervals"])
            first = statistics.median(rep["rows"][0]["task_time_s"] - rep["rows"][0]["wall_time_s"] for rep in res[1])
            print(f"machinery       per run on the worker: {1e3 * task_over:.1f} ms = {100 * task_over / run_wall:.1f} % of the run's own "
                  f"{run_wall:.3f} s (median over {len(one)} runs; the first run of a sandbox adds {first:.2f} s: its start)")
            print(f"                end to end, 1 worker: {e2e:.3f} s between finished rows = {100 * (e2e - run_wall) / run_wall:+.1f} % "
                  f"against the run's own time")
        if args.memory_runs:
            samples = memory_run(folder, args.memory_runs, args.sandbox_max_runs)
            pids = sorted({p for _, s in samples for p in s})
            print(f"memory          {args.memory_runs} runs, 2 workers, sandbox replaced every {args.sandbox_max_runs or 'never'} runs: "
                  "RSS of the campaign process + a worker's sandbox")
            marks = [s for s in samples if s[0] > 0]
            for pid in pids:
                series = [(d, s[pid]) for d, s in marks if pid in s]
                if len(series) < 4:
                    continue
                cells = [f"{w / 1024:.0f} + {b / 1024:.0f} MB after {d} runs" for d, (w, b) in
                         (series[0], series[len(series) // 4], series[len(series) // 2], series[-1])]
                peak = max(w + b for _, (w, b) in series)
                print(f"  sandbox {pid}: " + ", ".join(cells) + f" (max {peak / 1024:.0f} MB)")
    print(f"                load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
