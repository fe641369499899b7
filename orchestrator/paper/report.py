"""`uavcosim report`: run the paper's experiments and write one self-contained Markdown report.

Data flow: a manifest (scenarios/paper/report.toml: experiments, settings, the paper's published
numbers) -> independent `uavcosim run` processes, two at a time -> their metrics.json and
results.csv -> tables, figures and a discussion generated from those numbers -> report.md + PNGs.
Every number in the report's tables is read from a run's metrics.json; figures from its results.csv.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..plots import legend_outside
from ..results import read_results
from ..shipped import missing_hint

PARAMS = ("I_R", "k_r", "delta")
AXES = ("p", "q", "r")


@dataclass(frozen=True)
class Experiment:
    scheme: str  # "cas" | "nas"
    case: str  # "nominal" | "fault10" | "multifault"
    setting: str  # "sampled" | "continuous"
    scenario: Path

    @property
    def name(self) -> str:
        return self.scenario.stem


@dataclass
class ExperimentRun:
    experiment: Experiment
    out_dir: Path
    returncode: int
    wall_s: float
    stderr: str
    metrics: dict | None = None

    @property
    def status(self) -> str:
        return (self.metrics or {}).get("status", "failed")


def load_manifest_document(path: Path) -> dict:
    """The manifest's TOML as read (a paper manifest, or a flight one: paper/flight_manifest.py)."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: report manifest not found{missing_hint(path)}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None


def check_manifest(manifest: dict, path: Path) -> dict:
    for key in ("schemes", "settings", "cases", "true_values", "paper"):
        if key not in manifest:
            raise InputError(f"{path}: missing key '{key}' (see scenarios/paper/report.toml)")
    return manifest


def load_manifest(path: Path) -> dict:
    return check_manifest(load_manifest_document(path), path)


def experiments(manifest: dict, folder: Path, settings: list[str] | None = None) -> list[Experiment]:
    out = []
    for setting, s in manifest["settings"].items():
        if (settings and setting not in settings) or "manifest" in s:  # a setting with its own manifest (flight)
            continue
        for case in manifest["cases"]:
            for scheme in manifest["schemes"]:
                path = folder / f"{scheme}_{case}{s['suffix']}.toml"
                if not path.is_file():
                    raise InputError(f"{folder / 'report.toml'}: settings.{setting} x cases.{case} x {scheme}: scenario {path} not found")
                out.append(Experiment(scheme, case, setting, path))
    return out


# --------------------------------------------------------------------------- running
def run_all(exps: list[Experiment], runs_dir: Path, *, step: float | None, manifest: dict,
            jobs: int = 2, log=print) -> list[ExperimentRun]:
    """Run each experiment in its own `uavcosim run` process, `jobs` at a time; show progress."""
    runs_dir.mkdir(parents=True, exist_ok=True)
    # The fine-step runs take far longer: start them first so two cores stay busy to the end.
    order = sorted(exps, key=lambda e: e.setting != "continuous")

    def one(exp: Experiment) -> ExperimentRun:
        out = runs_dir / exp.name
        cmd = [sys.executable, "-P", "-m", "uavcosim.cli", "run", str(exp.scenario), "--out", str(out), "--quiet"]
        if step is not None and manifest["settings"][exp.setting].get("step_option"):
            cmd += ["--step", repr(step)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=os.environ.copy())
        res = ExperimentRun(exp, out, proc.returncode, time.perf_counter() - t0, proc.stderr.strip())
        metrics = out / "metrics.json"
        if metrics.is_file():
            res.metrics = json.loads(metrics.read_text())
        return res

    results = []
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(one, e) for e in order]
        for i, fut in enumerate(as_completed(futures), 1):
            r = fut.result()
            log(f"[{i}/{len(exps)}] {r.experiment.name:<22} {r.status:<9} {r.wall_s:6.1f} s")
            if r.status != "complete" and r.stderr:
                log("    " + r.stderr.splitlines()[-1][:300])
            results.append(r)
    key = {e: i for i, e in enumerate(exps)}
    return sorted(results, key=lambda r: key[r.experiment])


def reuse_runs(exps: list[Experiment], runs_dir: Path) -> list[ExperimentRun]:
    """RunResults from a previous report's runs/ folder (to re-render without re-running)."""
    results = []
    for e in exps:
        out = runs_dir / e.name
        metrics = out / "metrics.json"
        if not metrics.is_file():
            raise InputError(f"{metrics}: no previous run of {e.name} to reuse; run the report without --reuse")
        m = json.loads(metrics.read_text())
        results.append(ExperimentRun(e, out, 0, float(m.get("wall_time_s") or 0.0), m.get("message", ""), m))
    return results


# --------------------------------------------------------------------------- numbers
def fitness_of(r: ExperimentRun, manifest: dict) -> dict | None:
    if not r.metrics:
        return None
    return (r.metrics.get("metrics") or {}).get(manifest.get("fitness_metric", "rate_fitness"))


def final_estimates(r: ExperimentRun, manifest: dict) -> dict:
    final = ((r.metrics or {}).get("metrics") or {}).get("final") or {}
    comp = manifest.get("estimate_prefix", "attitude")
    return {f"{p}_{kind}": final.get(f"{comp}.{p}_{kind}") for p in PARAMS for kind in ("hat", "eff")}


def settled_max_error(r: ExperimentRun, manifest: dict) -> float | None:
    group = ((r.metrics or {}).get("metrics") or {}).get(manifest.get("settled_metric", "position_settled"))
    if not group:
        return None
    values = [w["max"] for axis in group.values() if isinstance(axis, dict) for w in axis.get("windows", []) if w.get("max") is not None]
    return max(values) if values else None


def rate_error_rms(r: ExperimentRun | None, manifest: dict) -> tuple[float, float] | None:
    """(whole run, first window) rms of the rate-error vector, from the 'rate_error' tracking group."""
    group = ((r.metrics or {}).get("metrics") or {}).get(manifest.get("rate_error_metric", "rate_error")) if r else None
    if not group or any(not isinstance(group.get(a), dict) for a in AXES):
        return None
    whole = math.sqrt(sum(group[a]["rms"] ** 2 for a in AXES))
    windows = [group[a].get("windows") or [] for a in AXES]
    win = math.sqrt(sum(w[0]["rms"] ** 2 for w in windows)) if all(windows) else None
    return whole, win


def fmt(x, digits=2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}f}"


def fmt_g(x) -> str:
    return "—" if x is None else f"{x:.4g}"


def compensating_values(manifest: dict, case: str) -> dict:
    """Under a loss of effectiveness lambda, the adaptive law can only match the plant with
    k_r / lambda and delta / lambda (the torque it commands is scaled by lambda)."""
    lam = manifest["cases"][case]["effectiveness"][-1][1]
    tv = manifest["true_values"]
    return {"I_R": tv["I_R"] / lam, "k_r": tv["k_r"] / lam, "delta": tv["delta"] / lam, "lambda": lam}


# --------------------------------------------------------------------------- figures
class Series:
    """results.csv of one run, with columns by name."""

    def __init__(self, path: Path):
        self.columns, self.data = read_results(path)
        self.index = {c: i for i, c in enumerate(self.columns)}
        self.t = self.data[:, 0]

    def __call__(self, name: str) -> np.ndarray:
        return self.data[:, self.index[name]]

    def has(self, name: str) -> bool:
        return name in self.index


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


COLORS = {"cas": "tab:red", "nas": "tab:blue"}
ESTIMATE_UNITS = {"I_R": "kg.m2", "k_r": "N.m.s", "delta": "rad/s2"}  # as AttitudeCAS/NAS declare them (docs/interfaces.md)


def figure_tracking(series: dict, pairs: list[tuple[str, str, str]], title: str, path: Path, ylabel_unit: str) -> None:
    """Reference vs actual per panel, CAS and NAS overlaid. pairs: (label, ref column, actual column)."""
    plt = _plt()
    fig, axes = plt.subplots(len(pairs), 1, figsize=(11, 2.3 * len(pairs) + 0.8), sharex=True, squeeze=False, layout="constrained")
    for ax, (label, ref, act) in zip(axes[:, 0], pairs):
        for scheme, s in series.items():
            if s is None or not s.has(act):
                continue
            # each closed loop has its own desired signal (the outer loops react to the inner one)
            if s.has(ref):
                ax.plot(s.t, s(ref), color=COLORS[scheme], linestyle="--", linewidth=0.9, alpha=0.7, label=f"{label} desired ({scheme.upper()} run)")
            ax.plot(s.t, s(act), color=COLORS[scheme], linewidth=1.1, label=f"{label} {scheme.upper()}")
        ax.set_ylabel(f"{label} [{ylabel_unit}]")
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_errors(series: dict, title: str, path: Path) -> None:
    """Fig 8: position and rate tracking errors (reference - actual), CAS and NAS."""
    plt = _plt()
    rows = [("x", "trajectory.x_ref", "plant.x", "m"), ("y", "trajectory.y_ref", "plant.y", "m"), ("z", "trajectory.z_ref", "plant.z", "m"),
            ("p", "attitude.p_ref", "plant.p", "rad/s"), ("q", "attitude.q_ref", "plant.q", "rad/s"), ("r", "attitude.r_ref", "plant.r", "rad/s")]
    fig, axes = plt.subplots(3, 2, figsize=(13, 7.5), sharex=True, layout="constrained")
    for k, (label, ref, act, unit) in enumerate(rows):
        ax = axes[k % 3, k // 3]
        for scheme, s in series.items():
            if s is not None and s.has(ref) and s.has(act):
                ax.plot(s.t, s(ref) - s(act), color=COLORS[scheme], linewidth=0.9, label=scheme.upper(), alpha=0.85)
        ax.set_ylabel(f"e_{label} [{unit}]")
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_estimates(series: dict, true_values: dict, title: str, path: Path, comp: str = "attitude", targets: dict | None = None) -> None:
    """Fig 9: effective (solid) and raw (dotted) estimates against the true values (dashed); the
    y axis shows the settled range (early transients may be clipped)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(11, 7.6), sharex=True, layout="constrained")
    for ax, p in zip(axes, PARAMS):
        for scheme, s in series.items():
            if s is None or not s.has(f"{comp}.{p}_eff"):
                continue
            ax.plot(s.t, s(f"{comp}.{p}_eff"), color=COLORS[scheme], linewidth=1.1, label=f"{scheme.upper()} effective")
            if scheme == "nas":
                ax.plot(s.t, s(f"{comp}.{p}_hat"), color=COLORS[scheme], linewidth=0.8, linestyle=":", label="NAS raw (hat)")
        ax.axhline(true_values[p], color="k", linestyle="--", linewidth=1.0, label=f"true {p} = {true_values[p]:g}")
        if targets and targets.get(p) is not None and targets[p] != true_values[p]:
            ax.axhline(targets[p], color="tab:green", linestyle="-.", linewidth=1.0, label=f"{p}/lambda = {targets[p]:g}")
        ax.set_ylabel(f"{p} [{ESTIMATE_UNITS[p]}]")
        _settled_ylim(ax, [s(f"{comp}.{p}_eff") for s in series.values() if s is not None and s.has(f"{comp}.{p}_eff")],
                      [s.t for s in series.values() if s is not None and s.has(f"{comp}.{p}_eff")],
                      [true_values[p]] + ([targets[p]] if targets and targets.get(p) is not None else []))
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _settled_ylim(ax, values: list, times: list, marks: list) -> None:
    """Zoom the y axis on the second half of each run and the marked values, so that a large
    early transient does not flatten the convergence the figure is about (transients are clipped)."""
    pts = list(marks)
    for v, t in zip(values, times):
        late = v[t >= t[-1] / 2] if len(t) else v
        late = late[np.isfinite(late)]
        if late.size:
            pts += [float(np.min(late)), float(np.max(late))]
    lo, hi = min(pts), max(pts)
    pad = 0.5 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
    ax.set_ylim(lo - pad, hi + pad)


def figure_fault_profiles(series_by_case: dict, manifest: dict, path: Path) -> None:
    """Fig 10: torque effectiveness applied in each fault case, measured from the runs as
    (torque the plant got) / (torque the controller commanded), with the scheduled profile."""
    plt = _plt()
    cases = [c for c in series_by_case if c != "nominal"]
    fig, axes = plt.subplots(len(cases), 1, figsize=(11, 2.6 * len(cases) + 0.6), sharex=True, squeeze=False, layout="constrained")
    for ax, case in zip(axes[:, 0], cases):
        s = series_by_case[case]
        sched = manifest["cases"][case]["effectiveness"]
        if s is not None and s.has("plant.tau_p") and s.has("attitude.tau_p"):
            clean, faulted = s("attitude.tau_p"), s("plant.tau_p")
            ok = np.abs(clean) > 1e-12
            ax.plot(s.t[ok], faulted[ok] / clean[ok], color="tab:orange", linewidth=5, alpha=0.5, label="measured: tau_p applied / commanded")
        t_end = float(s.t[-1]) if s is not None else 30.0
        ts = [p[0] for p in sched] + [t_end]
        ax.step(ts, [p[1] for p in sched] + [sched[-1][1]], where="post", color="k", linewidth=1.0, label="scheduled effectiveness")
        ax.set_ylim(-0.05, 1.1)
        ax.set_ylabel("effectiveness [-] (1 = no fault)")
        ax.set_title(manifest["cases"][case]["title"], fontsize=10)
        ax.grid(True, alpha=0.3)
        legend_outside(ax)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Fault profiles (Fig 10)")
    fig.savefig(path, dpi=100)
    plt.close(fig)


# --------------------------------------------------------------------------- the document
def window_rms(s: Series | None, column: str, window) -> float | None:
    if s is None or not s.has(column):
        return None
    m = (s.t >= window[0] - 1e-9) & (s.t <= window[1] + 1e-9)
    return float(np.sqrt(np.mean(s(column)[m] ** 2))) if m.any() else None


def claims(manifest: dict, by: dict, series: dict, setting: str) -> list[tuple[str, str, str]]:
    """(claim, verdict, evidence) from the numbers of one setting. by[(scheme, case)] -> ExperimentRun."""
    out = []
    tv = manifest["true_values"]

    def fit(scheme, case, axis="mean"):
        f = fitness_of(by.get((scheme, case)), manifest) if by.get((scheme, case)) else None
        return None if f is None else f.get(axis)

    def complete(scheme, case):
        r = by.get((scheme, case))
        return r is not None and r.status == "complete"

    # 1. tracking, nominal: Eq 43 per axis, and the well-conditioned absolute rate error
    if complete("cas", "nominal") and complete("nas", "nominal"):
        fp = (fit("cas", "nominal", "p"), fit("nas", "nominal", "p"))
        err = (rate_error_rms(by[("cas", "nominal")], manifest), rate_error_rms(by[("nas", "nominal")], manifest))
        better = [a for a in AXES if (fit("nas", "nominal", a) or -1e9) >= (fit("cas", "nominal", a) or -1e9)]
        if err[0] is not None and err[1] is not None:
            verdict = "supported" if err[1] <= err[0] else "not supported"
        else:
            verdict = "supported" if len(better) == 3 else ("partly" if better else "not supported")
        out.append(("NAS tracks the desired rates at least as well as CAS (Table 3)", verdict,
                    f"rms of |nu2d - nu2| over the whole run (window): NAS {fmt_g(err[1] and err[1][0])} ({fmt_g(err[1] and err[1][1])}) rad/s "
                    f"vs CAS {fmt_g(err[0] and err[0][0])} ({fmt_g(err[0] and err[0][1])}) rad/s; Eq 43 fitness of p NAS {fmt(fp[1])} vs CAS {fmt(fp[0])}; "
                    f"NAS's Eq 43 fitness is at least CAS's on {', '.join(better) or 'no axis'}"))
    # 2. NAS estimates converge nominally
    r = by.get(("nas", "nominal"))
    if r is not None and r.status == "complete":
        est = final_estimates(r, manifest)
        errs = {p: abs(est[f"{p}_eff"] - tv[p]) / abs(tv[p]) for p in PARAMS if est.get(f"{p}_eff") is not None}
        good = [p for p, e in errs.items() if e <= 0.05]
        verdict = "supported" if len(good) == 3 else ("partly" if good else "not supported")
        out.append(("NAS's estimates converge to the true values nominally (Fig 9)", verdict,
                    "final effective estimate error: " + ", ".join(f"{p} {100 * e:.1f} %" for p, e in errs.items())
                    + " (within 5 %: " + (", ".join(good) or "none") + ")"))
    # 3. CAS estimates do not converge
    r = by.get(("cas", "nominal"))
    if r is not None and r.status == "complete":
        est = final_estimates(r, manifest)
        errs = {p: abs(est[f"{p}_hat"] - tv[p]) / abs(tv[p]) for p in PARAMS if est.get(f"{p}_hat") is not None}
        converged = [p for p, e in errs.items() if e <= 0.05]
        verdict = "supported" if not converged else ("partly" if len(converged) < 3 else "not supported")
        out.append(("CAS's estimates do not converge to the true values (Fig 9)", verdict,
                    "final estimate error: " + ", ".join(f"{p} {100 * e:.1f} %" for p, e in errs.items())
                    + ("; converged nonetheless: " + ", ".join(converged) if converged else "")))
    out += _fault_claims(manifest, by, fit, complete)
    # 6. conditioning of the q and r fitness
    s = series.get(("nas", "nominal"))
    if s is not None:
        window = tuple((fitness_of(by[("nas", "nominal")], manifest) or {}).get("window", (15.0, 25.0)))
        rms = {a: window_rms(s, f"plant.{a}", window) for a in AXES}
        out.append(("(our check) q and r are excited enough in the window for Eq 43 to be meaningful", "not supported" if (rms["r"] or 0) < 0.1 * (rms["p"] or 1) else "supported",
                    "rms rate in the window: " + ", ".join(f"{a} {fmt_g(v)} rad/s" for a, v in rms.items())
                    + ("; r (and partly q) is tiny here, so a small absolute error gives a very low or negative Eq 43 fitness "
                       "(the paper's ~99 % on r implies a yaw-exciting trajectory it does not state)"
                       if (rms["r"] or 0) < 0.1 * (rms["p"] or 1) else "; all three rates move, so every column of Eq 43 is meaningful")))
    return out


def _fault_claims(manifest: dict, by: dict, fit, complete) -> list[tuple[str, str, str]]:
    """Claims 4 and 5: robustness under each fault case, and what NAS's estimates absorb."""
    out = []
    for case in ("fault10", "multifault"):
        if case not in manifest["cases"]:
            continue
        table = manifest["cases"][case]["table"]
        paper = manifest["paper"][f"table{table}"]
        cas_ok, nas_ok = complete("cas", case), complete("nas", case)
        fc, fn = fit("cas", case), fit("nas", case)
        pc, pn = fit("cas", case, "p"), fit("nas", case, "p")
        err_c = rate_error_rms(by.get(("cas", case)), manifest)
        err_n = rate_error_rms(by.get(("nas", case)), manifest)
        if not nas_ok:
            verdict = "not supported"
        elif not cas_ok:
            verdict = "supported"
        elif err_c is not None and err_n is not None:
            verdict = "supported" if err_n[0] < err_c[0] else "not supported"
        else:
            verdict = "supported" if (pn or -1e9) > (pc or -1e9) else "not supported"
        status = f"CAS run {by[('cas', case)].status}, NAS run {by[('nas', case)].status}" if cas_ok or nas_ok else "both runs failed"
        out.append((f"Under '{manifest['cases'][case]['title']}', NAS keeps tracking while CAS degrades (Table {table}, Fig 11)", verdict,
                    f"{status}; rms rate error over the run NAS {fmt_g(err_n and err_n[0])} vs CAS {fmt_g(err_c and err_c[0])} rad/s; "
                    f"p fitness NAS {fmt(pn)} vs CAS {fmt(pc)} (paper {paper['nas']['p']:.1f} vs {paper['cas']['p']:.1f}); "
                    f"average NAS {fmt(fn)} vs CAS {fmt(fc)}"))
        r = by.get(("nas", case))
        if r is not None and r.status == "complete":
            comp = compensating_values(manifest, case)
            est = final_estimates(r, manifest)
            out.append((f"NAS's estimates absorb the lost effectiveness in '{case}' (k_r/lambda, delta/lambda)", "observed",
                        f"lambda = {comp['lambda']:g}: k_r_eff {fmt_g(est['k_r_eff'])} vs {comp['k_r']:g}, delta_eff {fmt_g(est['delta_eff'])} vs {comp['delta']:g}"))
    return out


def run_timing(seconds: float, jobs: int, results: list[ExperimentRun]) -> dict:
    """What a report's runs took, as ``timing.json`` keeps it for later ``--reuse`` renderings."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"wall_s": seconds, "jobs": jobs, "cores": os.cpu_count(), "load_average_end": load,
            "finished": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "experiments": [r.experiment.name for r in results]}


def _took_note(timing: dict | None, results: list[ExperimentRun], *, reused: bool = False) -> str:
    """How long the command's runs took, on what machine, so a reader knows what to expect; a
    ``--reuse`` rendering quotes the runs it reused (their ``timing.json``) when it is theirs."""
    names = [r.experiment.name for r in results]
    if timing is None or sorted(timing.get("experiments", names)) != sorted(names):
        return (" This rendering (--reuse) reused earlier runs whose total time was not recorded; each run's own wall "
                "time is in the table below." if reused else "")
    load = timing.get("load_average_end")
    where = (f"{timing['wall_s'] / 60:.1f} min of wall time on {timing['cores']} cores"
             + (f" (load average {load:.1f} at the end)" if load is not None else ""))
    if reused:
        return (f" Its runs ({len(results)} experiments, {timing['jobs']} at a time) took {where}, finished "
                f"{timing['finished']}; this rendering (--reuse) reused them.")
    return f" It ran {len(results)} experiments, {timing['jobs']} at a time, in {where}."


def write_report(manifest: dict, results: list[ExperimentRun], out_dir: Path, *, command: str, step: float | None,
                 took: dict | None = None, reused: bool = False) -> Path:
    """``out_dir``/report.md with its figures; ``took``: the runs' :func:`run_timing` (``reused``:
    this rendering did not run them)."""
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# {manifest.get('title', 'Reproduction report')}", ""]
    lines += [f"Generated by `{command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
              f"{_git_note(out_dir)}. Every number in the tables is read from the runs' `metrics.json` "
              f"(in `runs/`); the figures are drawn from their `results.csv`. Model, corrections and gain "
              f"sets: [docs/model.md](../model.md).{_took_note(took, results, reused=reused)}", ""]
    lines += _runs_section(manifest, results)
    for setting, sdef in manifest["settings"].items():
        rs = [r for r in results if r.experiment.setting == setting]
        if not rs:
            continue
        by = {(r.experiment.scheme, r.experiment.case): r for r in rs}
        series = {}
        for key, r in by.items():
            path = r.out_dir / "results.csv"
            series[key] = Series(path) if path.is_file() and path.stat().st_size > 0 else None
        title = sdef["title"] + (f" (macro step overridden: {step:g} s)" if step and sdef.get("step_option") else "")
        lines += [f"## Setting: {title}", ""]
        lines += _fitness_tables(manifest, by)
        lines += _estimates_table(manifest, rs)
        lines += _figures(manifest, series, setting, fig_dir)
        lines += _claims_table(manifest, by, series, setting)
    lines += ["## Why our numbers differ from the paper's", "",
              "- The paper's alpha = 1000 is unstable under the Mambo's 5 ms zero-order hold; its simulations must have been "
              "continuous-time. The 5 ms setting therefore uses different, stable gains (docs/model.md, 'Gain sets'), and its "
              "tracking is limited by the sampling delay, not by the adaptive laws.",
              "- The paper does not state its trajectory, the angle-to-rate loop, k_f, or how rho1 was chosen (no rho1 satisfies "
              "Eq 36); our choices are documented with their reasons in docs/model.md. Its exact table values were not reproduced.",
              "- With psi_d = 0 the q and r rates in the [15, 25] s window are small, so their Eq 43 fitness is ill-conditioned "
              "(a small absolute error gives a low or negative percentage); p is the meaningful column, and the absolute rate "
              "error (rms of |nu2d - nu2|) is the measure the verdicts use. The yaw-excited setting, where it was run, shows "
              "what the q and r columns look like when those rates move.",
              ""]
    lines += ["## Reproduce", "", "```", command, "```", ""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path




def _runs_section(manifest: dict, results: list[ExperimentRun]) -> list[str]:
    lines: list[str] = []
    lines += ["## Runs", "", "Wall time and realtime factor are the run's own (metrics.json: loading, stepping, writing; "
              "two runs shared the machine's two cores).", "",
              "| experiment | setting | status | wall time [s] | realtime factor | max settled position error [m] |", "| --- | --- | --- | --- | --- | --- |"]
    for r in results:
        m = r.metrics or {}
        wall = m.get("wall_time_s", r.wall_s)
        lines.append(f"| `{r.experiment.name}` | {r.experiment.setting} | {r.status} | {fmt(wall, 1)} | {fmt(m.get('realtime_factor'), 1)} | {fmt_g(settled_max_error(r, manifest))} |")
    failed = [r for r in results if r.status != "complete"]
    if failed:
        lines += ["", "Runs that did not complete (the tables use what they computed up to the failure, when any):", ""]
        for r in failed:
            msg = (r.metrics or {}).get("message") or (r.stderr.splitlines()[-1] if r.stderr else "")
            lines.append(f"- `{r.experiment.name}`: {r.status}: {msg[:400]}")
    lines.append("")

    return lines


def _fitness_tables(manifest: dict, by: dict) -> list[str]:
    """Tables 3-5: rate fitness per case, ours beside the paper's."""
    lines: list[str] = []
    for case, cdef in manifest["cases"].items():
        paper = manifest["paper"].get(f"table{cdef['table']}")
        lines += [f"### Table {cdef['table']}: rate fitness (%), {cdef['title']}", "",
                  "| variable | CAS (ours) | CAS (paper) | Δ | NAS (ours) | NAS (paper) | Δ |", "| --- | --- | --- | --- | --- | --- | --- |"]
        for axis in (*AXES, "mean"):
            row = [axis if axis != "mean" else "average"]
            for scheme in manifest["schemes"]:
                f = fitness_of(by[(scheme, case)], manifest) if (scheme, case) in by else None
                ours = None if f is None else f.get(axis)
                theirs = paper[scheme][axis] if paper else None
                diff = None if ours is None or theirs is None else ours - theirs
                status = by[(scheme, case)].status if (scheme, case) in by else "missing"
                mark = "" if status == "complete" else f" ({status})"
                row += [fmt(ours) + mark, fmt(theirs), fmt(diff)]
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    return lines


def _estimates_table(manifest: dict, rs: list[ExperimentRun]) -> list[str]:
    tv = manifest["true_values"]
    lines: list[str] = []
    lines += ["### Final estimates", "", f"True values: I_R = {tv['I_R']:g} kg m², k_r = {tv['k_r']:g} N m s, delta = {tv['delta']:g} rad/s². "
              "Under a fault the values that compensate the lost effectiveness lambda are p/lambda (last column).", "",
              "| experiment | I_R hat | I_R eff | k_r hat | k_r eff | delta hat | delta eff | error of eff vs true (vs /lambda) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rs:
        est = final_estimates(r, manifest)
        comp = compensating_values(manifest, r.experiment.case)
        errs = []
        for p in PARAMS:
            e = est.get(f"{p}_eff")
            if e is None:
                errs.append(f"{p} —")
                continue
            text = f"{p} {100 * (e - tv[p]) / tv[p]:+.1f} %"
            if comp["lambda"] != 1.0:
                text += f" ({100 * (e - comp[p]) / comp[p]:+.1f} %)"
            errs.append(text)
        name = f"`{r.experiment.name}`" + ("" if r.status == "complete" else f" ({r.status}: values at the failure)")
        lines.append(f"| {name} | " + " | ".join(fmt_g(est[f"{p}_{k}"]) for p in PARAMS for k in ("hat", "eff")) + " | " + "; ".join(errs) + " |")
    lines.append("")
    return lines


def _figures(manifest: dict, series: dict, setting: str, fig_dir: Path) -> list[str]:
    """Figs 5-11 of the paper, drawn from the runs' results.csv."""
    tv = manifest["true_values"]
    lines: list[str] = []
    tag = setting
    nominal = {scheme: series.get((scheme, "nominal")) for scheme in manifest["schemes"]}
    figs = []
    f = fig_dir / f"{tag}_fig5_positions.png"
    figure_tracking(nominal, [(a, f"trajectory.{a}_ref", f"plant.{a}") for a in "xyz"], f"Positions, nominal (Fig 5) — {tag}", f, "m")
    figs.append(("Fig 5: positions vs reference, nominal", f))
    f = fig_dir / f"{tag}_fig6_angles.png"
    figure_tracking(nominal, [(a, f"position.{a}_ref", f"plant.{a}") for a in ("phi", "theta", "psi")], f"Euler angles, nominal (Fig 6) — {tag}", f, "rad")
    figs.append(("Fig 6: Euler angles vs desired, nominal", f))
    f = fig_dir / f"{tag}_fig7_rates.png"
    figure_tracking(nominal, [(a, f"attitude.{a}_ref", f"plant.{a}") for a in AXES], f"Body rates, nominal (Fig 7) — {tag}", f, "rad/s")
    figs.append(("Fig 7: body rates vs desired, nominal", f))
    f = fig_dir / f"{tag}_fig8_errors.png"
    figure_errors(nominal, f"Tracking errors, nominal (Fig 8) — {tag}", f)
    figs.append(("Fig 8: tracking errors, nominal", f))
    f = fig_dir / f"{tag}_fig9_estimates.png"
    figure_estimates(nominal, tv, f"Parameter estimates, nominal (Fig 9) — {tag}", f)
    figs.append(("Fig 9: effective estimates converging to the true values (dashed), nominal", f))
    f = fig_dir / f"{tag}_fig10_faults.png"
    figure_fault_profiles({case: series.get(("nas", case)) for case in manifest["cases"]}, manifest, f)
    figs.append(("Fig 10: fault profiles (scheduled, and measured from the NAS runs)", f))
    for case, label in (("fault10", "a"), ("multifault", "b")):
        if case not in manifest["cases"]:
            continue
        faulted = {scheme: series.get((scheme, case)) for scheme in manifest["schemes"]}
        f = fig_dir / f"{tag}_fig11{label}_rates_{case}.png"
        figure_tracking(faulted, [(a, f"attitude.{a}_ref", f"plant.{a}") for a in AXES], f"Body rates, {manifest['cases'][case]['title']} (Fig 11{label}) — {tag}", f, "rad/s")
        figs.append((f"Fig 11{label}: body rates under '{manifest['cases'][case]['title']}'", f))
        f = fig_dir / f"{tag}_estimates_{case}.png"
        figure_estimates(faulted, tv, f"Parameter estimates, {manifest['cases'][case]['title']} — {tag}", f,
                         targets=compensating_values(manifest, case))
        figs.append((f"Estimates under '{manifest['cases'][case]['title']}' (green: the values that compensate lambda)", f))
    lines += ["### Figures", ""]
    for caption, path in figs:
        lines += [f"**{caption}**", "", f"![{caption}](figures/{path.name})", ""]
    return lines


def _claims_table(manifest: dict, by: dict, series: dict, setting: str) -> list[str]:
    lines: list[str] = []
    lines += ["### What the runs support", "", "| claim of the paper | verdict | evidence (from the numbers above) |", "| --- | --- | --- |"]
    for claim, verdict, evidence in claims(manifest, by, series, setting):
        lines.append(f"| {claim} | **{verdict}** | {evidence} |")
    lines.append("")

    return lines


def _git_note(own_output: Path | None = None) -> str:
    """Which commit the report came from, and whether the tree had changes. Files under
    ``own_output`` (the report's own folder, which it is rewriting) do not count as changes."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5)
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True, timeout=5)
        if rev.returncode == 0:
            changed = [line[3:] for line in dirty.stdout.splitlines() if line.strip()]
            if own_output is not None and top.returncode == 0:
                own = Path(own_output).resolve()
                changed = [c for c in changed if not (Path(top.stdout.strip()) / c).resolve().is_relative_to(own)]
            if not changed:
                return f" from commit `{rev.stdout.strip()}` (a clean tree)"
            shown = ", ".join(f"`{c}`" for c in changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5 else "")
            return (f" from commit `{rev.stdout.strip()}` **with uncommitted changes** to {shown}: that commit alone "
                    f"may not reproduce it")
    except (OSError, subprocess.SubprocessError):
        pass
    return ""
