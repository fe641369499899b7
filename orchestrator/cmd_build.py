"""``uavcosim build [--out DIR] [--force]``: build every component FMU (cached).

The build itself lives in ``uavcosim_fmus.build``; this module is the one place that adapts it,
and it is imported only inside functions, so the orchestrator stays independent of our
components (it runs any FMI 2.0 CS system). :func:`ensure_built` is the
:data:`uavcosim.api.ComponentBuilder` the other commands hand to the API.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from .errors import UavcosimError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR",
                        help="where to write the FMUs (default: $UAVCOSIM_FMU_DIR, else a checkout's build/fmus, else the "
                             "per-user cache, ~/.cache/uavcosim/fmus/KEY on Linux: docs/install.md)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even FMUs whose sources have not changed")
    parser.add_argument("--no-thirdparty", action="store_true",
                        help="skip the Simulink-style C twins (thirdparty/simulink_pd and its FMI 3.0 twin thirdparty/fmi3_pd, built into DIR/thirdparty "
                             "with the system C compiler when the source tree is present)")


def run(args: argparse.Namespace) -> int:
    from .fmu_home import resolve_fmu_dir

    try:
        from uavcosim_fmus import build
    except ImportError as exc:  # pragma: no cover - broken installation
        raise UavcosimError(f"cannot import the component package uavcosim_fmus: {exc}") from None
    out = resolve_fmu_dir(args.out)  # where run and validate look for them

    def report(result) -> None:
        if result.status != "failed":
            print(f"{result.identifier:<20} {result.status:<10} {result.path}  {result.seconds:.2f} s", flush=True)

    _build(build, build.COMPONENTS, out, force=args.force, report=report, failure="build failed")
    if not args.no_thirdparty:
        build_thirdparty(Path(build.__file__).resolve().parents[1], out / "thirdparty", args.force)
    return 0


# the C twins of the PD controller: FMI 2.0 and FMI 3.0 (scenarios/thirdparty/ use both)
THIRDPARTY_TWINS = (("simulink_pd", "PositionPD_slx"), ("fmi3_pd", "PositionPD_slx3"))


def build_thirdparty(repo: Path, out_dir: Path, force: bool) -> None:
    """The C twins are not part of the installed package: build them only from a source checkout."""
    for folder, name in THIRDPARTY_TWINS:
        script = repo / "thirdparty" / folder / "build.py"
        if not script.is_file():
            continue
        cmd = [sys.executable, "-P", str(script), "--out", str(out_dir)] + (["--force"] if force else [])
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise UavcosimError(f"building the third-party C FMU failed ({' '.join(cmd)}):\n{proc.stderr.strip() or proc.stdout.strip()}")
        print(f"{name:<20} {'(C twin)':<10} {proc.stdout.strip() or out_dir}", flush=True)


def ensure_built(names, out_dir: Path, report: Callable[[str], None] | None = None) -> None:
    """Build (or find up to date) those of ``names`` that are our components, into ``out_dir``.

    Called by ``uavcosim run``/``validate`` for scenarios that name built components, so a
    newcomer's first run needs no separate build step and a stale FMU is never run. Names that
    are not ours are left alone: the caller reports them as missing files. ``report`` gets a
    line per component actually built (nothing is printed otherwise).
    """
    try:
        from uavcosim_fmus import build
    except ImportError:  # the orchestrator installed without our components: nothing to build
        return
    ours = {name: build.COMPONENTS[name] for name in names if name in build.COMPONENTS}
    if not ours:
        return
    # `uavcosim run` asks twice (its validation, then the run): the second time, FMUs found up to
    # date moments before in this process, and not touched since, are not checked again (the
    # check parses every bundled source, ~0.1 s per component)
    seen = (tuple(sorted(ours)), str(Path(out_dir).resolve()), _stamps(ours, Path(out_dir)))
    if seen in _UP_TO_DATE:
        return

    def on_result(result) -> None:
        if result.status == "built" and report is not None:
            report(f"built {result.identifier} -> {result.path} ({result.seconds:.2f} s)")

    _build(build, ours, Path(out_dir), force=False, report=on_result, failure="building the scenario's components failed")
    _UP_TO_DATE.add((seen[0], seen[1], _stamps(ours, Path(out_dir))))


_UP_TO_DATE: set = set()  # what ensure_built found (or made) up to date in this process


def _stamps(ours: dict, out_dir: Path) -> tuple:
    """(size, modification time) of each component's FMU file in ``out_dir`` (None if missing)."""
    stamps = []
    for name in sorted(ours):
        try:
            st = (out_dir / f"{name}.fmu").stat()
            stamps.append((st.st_size, st.st_mtime_ns))
        except OSError:
            stamps.append(None)
    return tuple(stamps)


def cli_builder(names, out_dir: Path) -> None:
    """:func:`ensure_built` telling the user (on stdout) what it built: the builder of the CLI commands."""
    ensure_built(names, out_dir, report=lambda line: print(line, flush=True))


def _build(build, components: dict, out_dir: Path, *, force: bool, report, failure: str) -> None:
    """uavcosim_fmus.build.build_components, with a build failure turned into a user message."""
    try:
        build.build_components(components, out_dir, force=force, report=report)
    except build.BuildError as exc:
        raise UavcosimError(f"{failure}:\n{exc}") from None
