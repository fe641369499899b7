"""Check our exported systems in OpenModelica's OMSimulator, and an OMSimulator SSP in ours (issue 24).

Not a pytest test: OMSimulator is not on PyPI in a form that installs offline, and its build from
source takes 7 minutes or more (../shared/notes/omsimulator.md), too long for CI. This script is
the documented check the integrator runs where it is built; it prints every comparison and exits
1 if one is beyond its tolerance, 2 if OMSimulator or a file it needs is missing (never "skipped")::

    python tests/external/check_omsimulator.py --omsimulator /work/omsim/install/bin/OMSimulator \\
        [--fmu-dir DIR] [--testsuite /work/omsim/src/testsuite/resources] [--flight-scenarios]

1. Both systems, exported with ``uavcosim export-ssp`` and run 30 s in OMSimulator (``oms-ma``,
   Jacobi) and in ours (``--coupling jacobi``): the paper's four-FMU loop
   (scenarios/external/nas_nominal_jacobi.toml) and the eight-FMU flight
   (scenarios/external/flight_nas_nominal_jacobi.toml); plant x, y, z at every second within 1e-6 m.
2. With ``--flight-scenarios``: each scenario of scenarios/flight/ exported, in OMSimulator and
   in our Jacobi run, x, y, z at every second up to where ours ended (the crash monitor) and
   before the first discontinuity OMSimulator's accumulated time puts on another step (the
   flight's x step at 10 s; export-ssp's note says so): within 1e-6 m.
3. With ``--testsuite``: OMSimulator's five-FMU ``embrace`` SSP (a system-level binding of a
   165-parameter .ssv mapped onto ECS_HW by an .ssm). Ours refuses it as shipped, naming the
   value unit '[m]' that no unit definition declares; a copy with '[m]' read as 'm' (the FMU
   variables' unit; the only change) runs in ours, and every output both tools write is compared
   with OMSimulator's at t = 1 s (1 ms step, both Jacobi). Printed, not judged: its FMUs are
   OpenModelica's, not ours.

OMSimulator is started as ``env -i PATH=/usr/bin:/bin OMSimulator ...`` in a temporary folder
(our FMUs find their Python as in any C host). Its CSV repeats some times: the last row wins.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SYSTEMS = {"paper loop (4 FMUs)": "nas_nominal_jacobi.toml", "flight (8 FMUs)": "flight_nas_nominal_jacobi.toml"}
STOP = 30.0
TOLERANCE = 1e-6  # m, plant x, y, z at every whole second


def read_csv(path: Path) -> dict[str, list[float]]:
    with path.open() as f:
        rows = list(csv.reader(f))
    head = [h.strip().strip('"') for h in rows[0]]
    by_time: dict[float, list[str]] = {}
    for r in rows[1:]:
        if r:
            by_time[float(r[0])] = r  # a repeated time: the last row wins
    times = sorted(by_time)
    return {name: [float(by_time[t][i]) for t in times] for i, name in enumerate(head)}


def at_seconds(cols: dict[str, list[float]], name: str, seconds: int) -> list[float]:
    t = cols["time"]
    out = []
    for s in range(1, seconds + 1):
        k = min(range(len(t)), key=lambda i: abs(t[i] - s))
        if abs(t[k] - s) > 1e-9:
            raise SystemExit(f"no row at t = {s} s for {name}")
        out.append(cols[name][k])
    return out


def column(cols: dict[str, list[float]], suffix: str) -> str:
    """OMSimulator names a signal model.system.component.variable: the column ending in '.suffix'."""
    found = [c for c in cols if c == suffix or c.endswith("." + suffix)]
    if len(found) != 1:
        raise SystemExit(f"expected one column for {suffix}, found {found}")
    return found[0]


def run_omsimulator(exe: Path, ssp: Path, stop: float, work: Path) -> dict[str, list[float]]:
    work.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(["env", "-i", "PATH=/usr/bin:/bin", str(exe), f"--stopTime={stop:g}", "--resultFile=out.csv",
                           str(ssp)], cwd=work, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0 or not (work / "out.csv").is_file():
        raise SystemExit(f"OMSimulator failed on {ssp} (exit {proc.returncode}):\n{(proc.stdout + proc.stderr)[-3000:]}")
    return read_csv(work / "out.csv")


def run_ours(source: Path, out: Path, fmu_dir: str | None, *extra: str) -> dict[str, list[float]]:
    cmd = [sys.executable, "-m", "uavcosim.cli", "run", str(source), "--out", str(out), "--quiet", "--no-plots",
           "--coupling", "jacobi", *extra] + (["--fmu-dir", fmu_dir] if fmu_dir else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise SystemExit(f"uavcosim run {source} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return read_csv(out / "results.csv")


def check_systems(exe: Path, fmu_dir: str | None, tmp: Path) -> bool:
    from uavcosim.api import export_ssp

    ok = True
    print(f"{'system':<22} {'max |x| diff':>13} {'max |y| diff':>13} {'max |z| diff':>13}   (m, at t = 1 .. {STOP:g} s)")
    for label, name in SYSTEMS.items():
        ssp = tmp / name.replace(".toml", ".ssp")
        export_ssp(REPO / "scenarios" / "external" / name, ssp, fmu_dir=fmu_dir, stop_time=STOP)
        ours = run_ours(ssp, tmp / f"ours_{ssp.stem}", fmu_dir)
        theirs = run_omsimulator(exe, ssp, STOP, tmp / f"oms_{ssp.stem}")
        diffs = []
        for axis in "xyz":
            a = at_seconds(theirs, column(theirs, f"plant.{axis}"), int(STOP))
            b = at_seconds(ours, f"plant.{axis}", int(STOP))
            diffs.append(max(abs(x - y) for x, y in zip(a, b)))
        verdict = "ok" if max(diffs) <= TOLERANCE else f"BEYOND {TOLERANCE:g}"
        ok &= max(diffs) <= TOLERANCE
        print(f"{label:<22} {diffs[0]:13.3e} {diffs[1]:13.3e} {diffs[2]:13.3e}   {verdict}")
    return ok


def check_flight_scenarios(exe: Path, fmu_dir: str | None, tmp: Path) -> bool:
    import math

    from uavcosim.api import export_ssp

    ok = True
    print(f"\n{'flight scenario':<22} {'compared':>9} {'max |x| diff':>13} {'max |y| diff':>13} {'max |z| diff':>13}")
    for path in sorted((REPO / "scenarios" / "flight").glob("*.toml")):
        if path.stem == "base" or path.stem.startswith("report"):
            continue
        ssp = tmp / f"flight_{path.stem}.ssp"
        rep = export_ssp(path, ssp, fmu_dir=fmu_dir)
        ours = run_ours(ssp, tmp / f"ours_{ssp.stem}", fmu_dir)
        seconds = int(math.floor(ours["time"][-1] - 1e-9))
        if rep.ecos_mistimed:
            seconds = min(seconds, int(math.floor(rep.ecos_mistimed[0])))
        theirs = run_omsimulator(exe, ssp, float(seconds), tmp / f"oms_{ssp.stem}")
        diffs = [max(abs(x - y) for x, y in zip(at_seconds(theirs, column(theirs, f"plant.{a}"), seconds),
                                                 at_seconds(ours, f"plant.{a}", seconds))) for a in "xyz"]
        ok &= max(diffs) <= TOLERANCE
        print(f"{path.stem:<22} {f'1..{seconds} s':>9} {diffs[0]:13.3e} {diffs[1]:13.3e} {diffs[2]:13.3e}   "
              f"{'ok' if max(diffs) <= TOLERANCE else f'BEYOND {TOLERANCE:g}'}")
    return ok


def pack(folder: Path, out: Path, replace: tuple[str, str] | None = None) -> Path:
    """A folder of OMSimulator's testsuite as an .ssp; ``replace`` = (old, new) text in its .ssv files."""
    with zipfile.ZipFile(out, "w") as z:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                data = f.read_bytes()
                if replace and f.suffix == ".ssv":
                    data = data.replace(replace[0].encode(), replace[1].encode())
                z.writestr(str(f.relative_to(folder)), data)
    return out


def check_embrace(exe: Path, testsuite: Path, tmp: Path) -> None:
    from uavcosim.load import load

    folder = testsuite / "embrace"
    if not (folder / "SystemStructure.ssd").is_file():
        raise SystemExit(f"{folder}: no SystemStructure.ssd (pass OMSimulator's testsuite/resources folder)")
    shipped = pack(folder, tmp / "embrace.ssp")
    sc, problems = load(shipped)
    print(f"\nembrace (OMSimulator testsuite), as shipped: {'read' if sc else 'refused'} by ours")
    for p in problems:
        print(f"  {p.severity}: {str(p).split(': ', 2)[-1][:220]}")
    repaired = pack(folder, tmp / "embrace_m.ssp", ('unit="[m]"', 'unit="m"'))
    ours = run_ours(repaired, tmp / "ours_embrace", None)
    theirs = run_omsimulator(exe, shipped, 1.0, tmp / "oms_embrace")
    print("embrace with '[m]' read as 'm', t = 1 s, 1 ms step (ours --coupling jacobi vs OMSimulator oms-ma):")
    print(f"  {'signal':<40} {'ours':>16} {'OMSimulator':>16} {'diff':>11}")
    t_ours, t_oms = ours["time"], theirs["time"]
    k_ours = min(range(len(t_ours)), key=lambda i: abs(t_ours[i] - 1.0))
    k_oms = min(range(len(t_oms)), key=lambda i: abs(t_oms[i] - 1.0))
    for name in ours:
        if name == "time":
            continue
        match = [c for c in theirs if c.endswith("." + name)]
        if len(match) == 1:
            a, b = ours[name][k_ours], theirs[match[0]][k_oms]
            print(f"  {name:<40} {a:16.9g} {b:16.9g} {a - b:11.3e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omsimulator", default=os.environ.get("OMSIMULATOR"), help="the OMSimulator executable ($OMSIMULATOR)")
    ap.add_argument("--fmu-dir", default=None, help="our built FMUs (default: build/fmus)")
    ap.add_argument("--flight-scenarios", action="store_true", help="also every flight scenario (about 1 min each)")
    ap.add_argument("--testsuite", type=Path, help="OMSimulator's testsuite/resources folder: also check its embrace SSP")
    args = ap.parse_args(argv)
    exe = Path(args.omsimulator) if args.omsimulator else None
    if exe is None or not exe.is_file():
        print(f"OMSimulator not found ({exe}): build it (../shared/notes/omsimulator.md) and pass --omsimulator", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="uavcosim-omsim-"))
    try:
        ok = check_systems(exe, args.fmu_dir, tmp)
        if args.flight_scenarios:
            ok &= check_flight_scenarios(exe, args.fmu_dir, tmp)
        if args.testsuite:
            check_embrace(exe, args.testsuite, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
