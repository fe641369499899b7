"""``uavcosim run SCENARIO``: run a scenario and write results.csv, metrics.json, fault events and plots.

Parses the arguments, calls :func:`uavcosim.api.run_scenario`, prints the summary. Exit codes:
0 complete or terminated (a component ended the simulation), 1 failed (an FMU error, results not
written), 3 diverged (a value beyond the bound, or a component reporting its divergence), 2 bad input
(or the output folder in use by another run), 128 + N interrupted by signal N (130 SIGINT, 143
SIGTERM, 129 SIGHUP).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import api
from .cmd_build import cli_builder
from .errors import RunError, UavcosimError
from .interrupts import STOP, Interrupted
from .model import COUPLINGS, ISOLATIONS, parse_mavlink_url
from .outcome import ending, message_parts
from .problems import raise_if_errors

EXIT_DIVERGED = 3
LIVE_PORT = 5006  # Bokeh's own default port


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (.toml) or SSP package (.ssp)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: results/<scenario's folder>/<scenario-stem>/, "
                                               "e.g. results/paper/nas_nominal/)")
    p.add_argument("--set", action="append", default=[], metavar="COMP.VAR=VALUE",
                   help="override a parameter/start value (repeatable); VALUE is a TOML value; also "
                        "simulation.KEY=VALUE and faults.NAME.PARAM=VALUE")
    p.add_argument("--step", type=float, metavar="H", help="macro step in s (overrides simulation.step)")
    p.add_argument("--stop-time", type=float, metavar="T", help="stop time in s (overrides simulation.stop_time)")
    p.add_argument("--coupling", choices=COUPLINGS, help="coupling algorithm (overrides simulation.coupling)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where bare-named components are found (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the per-user cache)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary (errors still go to stderr)")
    p.add_argument("--profile", action="store_true", help="measure time inside FMI calls vs the master's own overhead")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--allow-large-output", action="store_true",
                   help="run even if results.csv is expected beyond the limit (1 GB)")
    p.add_argument("--isolation", choices=ISOLATIONS,
                   help="run every component's FMU in this process (none) or each in a worker process of its own "
                        "(process), whatever the scenario says")
    p.add_argument("--save-state-at", action="append", default=[], type=_times, metavar="T[,T...]",
                   help="write a checkpoint of the whole run at time T (s, on the macro grid) to "
                        "OUT/checkpoint_<T>s.zip; repeatable, or a comma-separated list")
    p.add_argument("--realtime", nargs="?", const=1.0, type=_factor_arg, metavar="FACTOR",
                   help="pace the run to the wall clock: FACTOR simulated seconds per second (default 1); "
                        "overrides simulation.realtime (docs/live.md)")
    p.add_argument("--mavlink", type=_mavlink_arg, metavar="udpout:HOST:PORT",
                   help="send MAVLink telemetry (HEARTBEAT, ATTITUDE, LOCAL_POSITION_NED, estimates as "
                        "NAMED_VALUE_FLOAT) to a ground station there; overrides mavlink.url (docs/live.md)")
    p.add_argument("--live", nargs="?", type=_port_arg, const=LIVE_PORT, metavar="PORT",
                   help=f"serve live plots of the run's [[plots]] at http://127.0.0.1:PORT/ while it goes (default port "
                        f"{LIVE_PORT}; 0: a free one); afterwards OUT/live.html is the page as it ended, and the server stays until "
                        "Enter on a terminal, elsewhere until the open pages have shown the end (docs/live.md)")
    p.add_argument("--resume-from", metavar="CHECKPOINT",
                   help="continue the run from a checkpoint of the same scenario and FMUs, bit-identically "
                        "(results.csv and metrics cover the whole run)")


def _open_live(system, port: int | None):
    """The live view (``--live``), its address printed before the run starts."""
    if port is None:
        return None
    from .live import open_live_view

    live = open_live_view(system, port)
    print(f"uavcosim run: live view at {live.url}", file=sys.stderr, flush=True)
    return live


def _linger(live) -> None:
    """After the summary, the end of the run must reach the open pages: on a terminal the page
    stays until Enter (a fast run can be looked at); elsewhere (scripts, services, CI) the server
    keeps serving until every open page has shown the end (one that shows nothing new for
    ``live.LINGER_S`` seconds is given up)."""
    from .live import LINGER_S

    try:
        if sys.stdin is not None and sys.stdin.isatty():
            input(f"uavcosim run: the live view stays at {live.url}; press Enter to close it ")
    except EOFError:
        pass
    finally:
        if not live.close(wait=LINGER_S):
            print(f"uavcosim run: an open live page showed nothing new for {LINGER_S:g} s and was given up before it "
                  "showed the end of the run; the final page is in the run's folder", file=sys.stderr)


def _save_page(live, out: Path) -> None:
    """The page as it ended, OUT/live.html (readable once the server is gone), its path said."""
    try:
        path = live.save(out)
    except OSError as exc:
        print(f"uavcosim run: warning: the live view's final page could not be written: {exc}", file=sys.stderr)
        return
    print(f"uavcosim run: the live view's final page: {path}", file=sys.stderr, flush=True)


def _times(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time in s or a comma-separated list of times, got {text!r}") from None


def _factor_arg(text: str) -> float:
    try:
        f = float(text)
    except ValueError:
        f = float("nan")
    if not (f > 0 and f != float("inf")):
        hint = " (a bare --realtime takes the next word as its FACTOR: put it after the scenario)" if text.endswith((".toml", ".ssp")) else ""
        raise argparse.ArgumentTypeError(f"expected a realtime factor > 0 (simulated seconds per wall second), got {text!r}{hint}")
    return f


def _port_arg(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        hint = " (a bare --live takes the next word as its PORT: put it after the scenario)" if text.endswith((".toml", ".ssp")) else ""
        raise argparse.ArgumentTypeError(f"expected a TCP port 0-65535 (0: a free one), got {text!r}{hint}")
    return port


def _mavlink_arg(text: str) -> str:
    try:
        parse_mavlink_url(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def cli_overrides(args) -> list[str]:
    """``--set`` and the options that write a scenario key (``--realtime``, ``--mavlink``), as overrides:
    validated with the scenario, exactly as if the file had said them."""
    extra = []
    if args.realtime is not None:
        extra.append(f"simulation.realtime={args.realtime!r}")
    if args.mavlink is not None:
        extra.append(f"mavlink.url={json.dumps(args.mavlink)}")
    return list(args.set) + extra


def _step_response_line(v: dict) -> str:
    """One step of [[metrics.step_response]]: rise times to each level and the peak time, from the
    step (s), and the overshoot (% of the step)."""
    rises = "  ".join(f"rise {k[5:]} % {_fmt(x)} s" for k, x in v.items() if k.startswith("rise_"))
    return (f"{rises}  peak {_fmt(v.get('peak_time'))} s  overshoot {_fmt(v.get('overshoot'))} %"
            f"  (step {_fmt(v.get('step'))} at {_fmt(v.get('start'))} s)")


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _factor(x) -> str:
    return "—" if x is None else f"{x:.1f}x"


def summary(data: dict, out_dir: Path) -> str:
    """The run's summary (stdout). A run that did not complete says what happened on its status
    line and ends with the FMU's own words on it (its last logged lines): the reason is the last
    thing printed, before any prompt."""
    head, fmu_log = message_parts(data.get("message") or "")
    lines = [
        f"scenario   {data['name']}  ({data['scenario']})",
        f"status     {data['status']}" + (f": {' '.join(head.split())}" if head and data["status"] != "complete" else ""),
        f"simulated  {data['simulated_time_s']:.6g} s in {data['steps']} steps of {data['step_s']:g} s ({data['coupling']}; order {', '.join(data['order'])})",
        f"wall time  {data['wall_time_s']:.3f} s   realtime factor {_factor(data['realtime_factor'])}"
        f" (stepping loop alone: {data['loop_time_s']:.3f} s, {_factor(data['realtime_factor_loop'])})",
    ]
    if data.get("delayed_connections") and data["coupling"] == "gauss-seidel":
        lines.append(f"delayed    {'; '.join(data['delayed_connections'])} (one macro step each)")
    m = data.get("metrics") or {}
    rows: list[tuple[str, str]] = []
    for group, vals in m.items():
        if group == "final":
            for k, v in vals.items():
                rows.append((f"final {k}", _fmt(v)))
            continue
        for k, v in vals.items():
            if k in ("window", "samples", "error_to_signal"):
                continue
            if isinstance(v, dict) and "peak_time" in v:  # [[metrics.step_response]]: Table 7's figures
                rows.append((f"{group}.{k}", _step_response_line(v)))
            elif isinstance(v, dict):  # one line per pair: whole run, then the max in each window
                windows = "".join(f"  [{w['window'][0]:g}, {w['window'][1]:g}] max {_fmt(w['max'])}" for w in v.get("windows", []))
                rows.append((f"{group}.{k}", f"rms {_fmt(v.get('rms'))}  max {_fmt(v.get('max'))}" + (f"  |{windows}" if windows else "")))
            else:
                rows.append((f"{group}.{k}", _fmt(v)))
    if rows:
        width = max(len(a) for a, _ in rows)
        lines.append("metrics")
        lines += [f"  {a.ljust(width)}  {b}" for a, b in rows]
    lines += ill_conditioned_notes(m)
    if data.get("profile"):
        p = data["profile"]
        lines.append(f"profile    FMU calls {p['fmu_us_per_step']:.1f} us/step, master overhead {p['overhead_us_per_step']:.1f} us/step")
    if data.get("realtime"):
        lines.append(realtime_line(data["realtime"]))
    if data.get("mavlink"):
        m = data["mavlink"]
        lines.append(f"mavlink    {m['url']}: {m['messages']} messages ({m['rows']} rows at {m['rate_hz']:g} Hz simulated), "
                     f"{m['send_failures']} failed sends")
    if data.get("resumed_from"):
        lines.append(f"resumed    from {data['resumed_from']['checkpoint']} at t = {data['resumed_from']['time']:g} s")
    for path in data.get("checkpoints") or []:
        lines.append(f"checkpoint {path}")
    lines.append(f"output     {out_dir}")
    if data["status"] != "complete":
        lines += [f"{'FMU log' if i == 0 else ''}".ljust(11) + line for i, line in enumerate(fmu_log)]
    return "\n".join(lines)


def ill_conditioned_notes(metrics: dict) -> list[str]:
    """A note per Eq 43 column whose signal barely moves against its error (metrics.ILL_CONDITIONED),
    naming the tracking column with the same pair to read instead (absolute error, well conditioned)."""
    from .metrics import ILL_CONDITIONED

    notes = []
    for group, vals in metrics.items():
        ratios = vals.get("error_to_signal") if isinstance(vals, dict) else None
        if not isinstance(ratios, dict):
            continue
        bad = [k for k, r in ratios.items() if r is not None and r > ILL_CONDITIONED]
        if not bad:
            continue
        w = vals.get("window") or []
        where = f" over [{w[0]:g}, {w[1]:g}] s" if len(w) == 2 else ""
        for k in bad:
            instead = next((f"{g}.{k}" for g, v in metrics.items() if g != group and isinstance(v, dict)
                            and isinstance(v.get(k), dict) and "rms" in v[k]), None)
            notes.append(f"note       {group}.{k} = {_fmt(vals.get(k))} % is ill-conditioned: its error is "
                         f"{ratios[k]:.3g} x the signal's own norm{where} (Eq 43 = 100 (1 - ||ref - {k}|| / ||{k}||); "
                         f"{k} barely moves), so it says little about tracking"
                         + (f"; read {instead} (absolute error, rms and max) instead" if instead else ""))
        good = [k for k in ratios if k not in bad and k != "mean"]
        notes.append(f"note       {group}.mean averages {', '.join(bad)} in: read "
                     + (f"{', '.join(f'{group}.{k}' for k in good)} for Eq 43" if good else "the absolute errors"))
    return notes


def realtime_line(r: dict) -> str:
    """The summary's line about a paced run."""
    ms = lambda x: f"{1e3 * x:.3f}"  # noqa: E731
    kept = ("kept up" if not r["steps_late"] and r["busy_per_step_s"] <= r["budget_per_step_s"] else
            f"did NOT keep up: {r['steps_late']} steps late (> {ms(r['late_threshold_s'])} ms)")
    return (f"realtime   x{r['factor']:g}: {r['steps']} steps released, {kept}; lateness p50 {ms(r['lateness_p50_s'])} ms, "
            f"p99 {ms(r['lateness_p99_s'])} ms, max {ms(r['lateness_max_s'])} ms; {r['overruns']} overruns; "
            f"{r['elapsed_s']:.3f} s for {r['expected_s']:.3f} s expected (end {ms(r['end_error_s'])} ms off); "
            f"busy {1e6 * r['busy_per_step_s']:.0f} of {1e6 * r['budget_per_step_s']:.0f} us per step")


def run(args) -> int:
    from .progress import Progress
    from .run_outputs import default_out_dir

    out = Path(args.out) if args.out else default_out_dir(args.scenario)
    quiet = args.quiet
    prog = Progress(label=Path(args.scenario).stem, enabled=not quiet)  # its step once the scenario is loaded
    warn = None if quiet else (lambda msg: print(f"uavcosim run: warning: {msg}", file=sys.stderr))
    import faulthandler

    try:
        faulthandler.enable()  # an FMU that crashes this process: at least the Python stack on stderr
    except (AttributeError, ValueError, OSError):  # stderr without a file descriptor (captured)
        pass
    api.check_fmu_dir_option(args.fmu_dir)
    # what validate would say, its warnings too (the plan's come from the run itself)
    v = api.check_scenario(args.scenario, fmu_dir=args.fmu_dir, overrides=cli_overrides(args), step=args.step, stop_time=args.stop_time,
                           coupling=args.coupling, builder=cli_builder, allow_large_output=args.allow_large_output,
                           isolation=args.isolation)
    raise_if_errors(v.problems, f"{args.scenario}: invalid scenario")
    sc = v.scenario
    prog.step = sc.step
    if not quiet:
        for p in v.problems:
            print(f"uavcosim run: {p}", file=sys.stderr)
    live = _open_live(v.system, args.live)
    res = None

    def abandoned(res) -> int:  # the watchdog's thread, the run's own hanging in an FMU call (api.run_scenario)
        prog.close()
        if live is not None:
            live.finished(ending(res.status, res.message))
        try:
            return report(res, out, quiet, live, linger=False)  # no lingering: the process ends when this returns
        except UavcosimError as exc:
            print(f"uavcosim run: error: {exc}", file=sys.stderr)
            return exc.exit_code

    try:
        options = api.RunOptions(fmu_dir=args.fmu_dir, builder=cli_builder, plots=not args.no_plots, profile=args.profile,
                                 allow_large_output=args.allow_large_output,
                                 save_state_at=[t for ts in args.save_state_at for t in ts], resume_from=args.resume_from,
                                 progress=prog, warn=warn, observer=live.feed if live else None, on_abandon=abandoned,
                                 command=["uavcosim", *getattr(args, "argv", ["run", args.scenario])],
                                 warnings=[str(p).removeprefix("warning: ") for p in v.problems if p.severity == "warning"])
        res = api.run_scenario(sc, out, options)
    except BaseException as exc:
        prog.close()
        if live is not None:  # the page says so too, and gets the time to show it
            from .live import LINGER_S

            live.finished(f"failed: ended by an error: {type(exc).__name__}: {exc}")
            live.close(wait=LINGER_S)
        raise
    prog.close()
    if live is not None:
        live.finished(ending(res.status, res.message))
    return report(res, out, quiet, live)


def _kept(res, out: Path, what: str = "") -> str:
    """'results up to t = <the last row's time> s are in OUT' (or that no row was recorded)."""
    t = res.execution.last_row_time
    if t is None:
        return f"no rows were recorded (outputs in {out})"
    return f"results up to t = {t:g} s{what} are in {out}"


def report(res, out: Path, quiet: bool, live=None, linger: bool = True) -> int:
    """The summary and the outcome of a run; its exit code (a failed run raises RunError). Every
    word about the outcome is printed before the live view's prompt or wait (``live``: the run's
    live view, its final page saved into ``out``; ``linger=False``: the process ends now)."""
    if not quiet:
        print(summary(res.metrics, out), flush=True)
    try:
        return _outcome(res, out)
    finally:
        sys.stderr.flush()
        if live is not None:
            _save_page(live, out)
            if linger:
                _linger(live)


def _outcome(res, out: Path) -> int:
    if res.status == "failed":
        raise RunError(f"{res.message}\n({_kept(res, out)}; metrics.json says status 'failed')")
    if res.status == "terminated":
        print(f"uavcosim run: {res.message}; {_kept(res, out)}", file=sys.stderr)
    if res.status == "diverged":
        print(f"uavcosim run: {res.message}; {_kept(res, out, ' (the divergence)')}", file=sys.stderr)
        return EXIT_DIVERGED
    if res.status == "interrupted" or STOP.signum:  # a signal after the loop: the outputs are complete
        exc = Interrupted(STOP.signum)
        print(f"uavcosim run: {res.message if res.status == 'interrupted' else exc}; {_kept(res, out)} "
              f"(metrics.json says status '{res.status}')", file=sys.stderr)
        return exc.exit_code
    return 0
