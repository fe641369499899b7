"""Every command and file a user can copy from README.md and docs/*.md is executed here.

Each Markdown file is one test (new files in docs/ are picked up by the glob): its code blocks, in
order, in a workspace of its own that looks like the repository (symlinks to its top-level
folders, a results/ of its own), as a user would paste them one after the other:

* a command line (``uavcosim ...``, ``python ...``, ``pip ...``, ``dask ...``) runs and must exit 0;
* a TOML block must parse; a whole scenario is validated, a campaign file is run;
* a Python block runs;
* a synopsis (``uavcosim run SCENARIO [--out DIR]``: placeholders, brackets, ``...``) cannot run,
  so each option it names must be one the command accepts (its ``--help``), in test_synopses.

The few commands that are not run as written are in :data:`REPLACED`, each with the smaller
equivalent that runs instead (or None: not run here) and why. A command that is neither runnable
nor listed fails the test, so a new example in the docs is covered or reviewed, never skipped.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from _e2e import ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PROGRAMS = ("uavcosim", "python", "python3", "pip", "pytest", "dask", "ssh", "mavproxy.py", "apt-get", "sudo")
SUBCOMMANDS = ("init", "build", "run", "validate", "info", "check", "export-ssp", "report", "campaign")
EXAMPLE_CAMPAIGN = "scenarios/campaigns/example.toml"  # where docs/campaigns.md says to save its example

# command as written -> (what runs instead, or None for nothing; why). Reviewed: keep it short.
GAIN_STUDY = ("a stage of the flight gain study, 48-400 flights of 30 s (5-10 min each on 2 cores, 270 s of this test "
              "even when shortened); tests/e2e/test_flight_gains.py loads every point of every stage's file and flies "
              "the chosen set and the 5 ms set; the campaign command itself is tested in tests/campaign")
REPLACED: dict[str, tuple[str | None, str]] = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -q -e . && uavcosim run scenarios/paper/nas_nominal.toml":
        ("uavcosim run scenarios/paper/nas_nominal.toml",
         "the tests run in the environment .ci/run sets up with the same venv and pip install; the main job runs "
         "as written (test_the_readme_main_job_prints_the_numbers_the_readme_gives compares its output)"),
    "apt-get update -q && apt-get install -y -q python3-venv chromium libtbb12 valgrind && python3 -m venv .venv && . .venv/bin/activate && pip install -q -e '.[test,external]' && pip install -q --no-deps mavproxy pyserial && pytest -q":
        (None, "the test suite itself: .ci/run runs exactly this command (tests/wheel/test_packaging.py checks the two agree)"),
    "python -m pip install build && python -m build":
        (None, "builds the sdist and the wheel: tests/wheel/smoke.sh (run by .ci/run) builds them, checks them with twine "
               "and uses the wheel from an empty folder on each supported Python"),
    "pip install dist/uavcosim-*.whl":
        (None, "tests/wheel/smoke.sh installs the wheel it built into a fresh venv (the tests themselves run on the editable install)"),
    "apt-get install -y libtbb12":
        (None, "a system package: the README's test command installs it (the external-engine tests need it), and .ci/run runs that command"),
    "pip install .[external]":
        (None, "installed by .ci/run (pip install -e '.[test,external]') before these tests"),
    "uavcosim report --out results/report":
        ("uavcosim report --setting sampled --out results/report",
         "all settings take about 9 min on 2 cores; the sampled setting runs the same code path on 6 of the runs"),
    "uavcosim report --out results/report --reuse":
        ("uavcosim report --setting sampled --out results/report --reuse", "re-renders the runs the line before made"),
    "uavcosim report --setting sampled":
        (None, "the same runs as the replacement two lines above (another minute of CPU for nothing new)"),
    "uavcosim campaign scenarios/campaigns/flight_gains_stage1_nas.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_stage1_cas.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_adapt_nas.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_adapt_cas.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_structure.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_fault10.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim campaign scenarios/campaigns/flight_gains_fault_level.toml --workers 2":
        (None, GAIN_STUDY),
    "uavcosim report --setting flight":
        (None, "608 flights, about 18 min on 2 cores; tests/e2e/test_flight_report.py runs the same command at --seeds 1 "
               "(24 flights) end to end and checks its tables, replay and figures"),
    "uavcosim report --setting flight --out docs/report":
        (None, "rewrites the checked-in report (18 min); the command is the one above with --out"),
    "uavcosim report --setting flight --seeds 20":
        (None, "test_flight_report.py runs --seeds 1, the same path at the smallest size"),
    "uavcosim report --setting flight --reuse":
        (None, "test_flight_report.py runs --reuse after its --seeds 1 report"),
    "uavcosim report --setting flight-faults":
        (None, "4800+ flights, about an hour on 2 idle cores (docs/flight-test.md); tests/e2e/test_envelope_report.py runs "
               "the same command at --seeds 1 on a cut-down copy of its manifest (64 flights) and checks its tables and a replay"),
    "uavcosim report --setting flight-faults --out docs/report":
        (None, "rewrites the checked-in fault envelope; the command is the one above with --out"),
    "uavcosim report --setting flight-faults --seeds 1":
        (None, "240 flights; test_envelope_report.py runs --seeds 1 on the cut-down manifest, the same path"),
    "uavcosim report --setting flight-faults --reuse":
        (None, "test_envelope_report.py runs --reuse after its --seeds 1 report"),
    "uavcosim campaign scenarios/campaigns/fault_envelope.toml":
        (f"uavcosim campaign {EXAMPLE_CAMPAIGN}",
         "the 84-run map is regenerated by hand and checked in (docs/campaigns/); the same command runs on the "
         "documentation's own 8-run example"),
    "dask scheduler --port 8786":
        (None, "another machine: tests/campaign/test_cluster.py starts a scheduler and two workers on loopback"),
    "dask worker tcp://SCHEDULER:8786 --nworkers auto --nthreads 1":
        (None, "another machine: tests/campaign/test_cluster.py"),
    "uavcosim campaign scenarios/campaigns/fault_envelope.toml --scheduler tcp://SCHEDULER:8786":
        (None, "another machine: tests/campaign/test_cluster.py runs a campaign with --scheduler on loopback"),
    "uavcosim run scenarios/paper/nas_nominal.toml --realtime":
        ("uavcosim run scenarios/paper/nas_nominal.toml --realtime --stop-time 1 --no-plots",
         "30 s of wall time by design; the same pacing for 1 s (tests/e2e/test_realtime_runs.py checks paced runs' timing)"),
    "uavcosim run scenarios/paper/nas_nominal.toml --realtime --mavlink udpout:127.0.0.1:14550":
        ("uavcosim run scenarios/paper/nas_nominal.toml --realtime --mavlink udpout:127.0.0.1:14550 --stop-time 1 --no-plots",
         "30 s of wall time by design; the same paced telemetry for 1 s (tests/e2e/test_mavlink_stream.py has a ground station receive it)"),
    "mavproxy.py --master=udpin:127.0.0.1:14550":
        (None, "a ground station that listens until it is stopped: tests/e2e/test_mavlink_stream.py starts it with "
               "--daemon --non-interactive --logfile and checks its log against results.csv"),
    "python tests/external/check_omsimulator.py --omsimulator /work/omsim/install/bin/OMSimulator --testsuite /work/omsim/src/testsuite/resources":
        (None, "needs OMSimulator built from source (7+ min, not on PyPI offline; ../shared/notes/omsimulator.md); the "
               "integrator runs it where built. libcosim and Ecos are compared by tests/external/test_external_engines.py"),
    "uavcosim run scenarios/paper/nas_nominal_fine.toml --live":
        ("uavcosim run scenarios/paper/nas_nominal_fine.toml --live 0 --stop-time 0.05 --no-plots",
         "the fine-step run takes minutes and port 5006 may be taken by another test; "
         "tests/e2e/test_live_view.py watches a long one in a browser"),
}


def code_blocks(path: Path) -> list[tuple[int, str, str]]:
    """(line, kind, text) of each fenced block (kind: its language, 'sh' if none) and each
    indented block (kind 'sh'), in order."""
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            kind, start, body = line[3:].strip() or "sh", i + 1, []
            i += 1
            while i < len(lines) and not lines[i].startswith("```"):
                body.append(lines[i])
                i += 1
            out.append((start + 1, kind, "\n".join(body)))
        elif line.startswith("    ") and line.strip() and (i == 0 or not lines[i - 1].strip()):
            start, body = i + 1, []
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                body.append(lines[i][4:])
                i += 1
            out.append((start, "sh", "\n".join(body).rstrip()))
            continue
        i += 1
    return out


def command_lines(block: str) -> list[str]:
    """The lines of a shell block that are commands (not output, not comments), comments cut."""
    out = []
    for raw in block.splitlines():
        line = raw.strip().removeprefix("$ ")
        if not line.startswith(PROGRAMS) or line.startswith(("uavcosim:", "uavcosim run:")):
            continue
        words = line.split()
        if words[0] == "uavcosim" and (len(words) < 2 or words[1] not in SUBCOMMANDS):
            continue  # output such as "uavcosim campaign: error: ..."
        out.append(re.sub(r"\s+#.*$", "", line).strip())
    return out


def is_synopsis(command: str) -> bool:
    """A usage line, not a command: placeholders (SCENARIO, OUT.ssp, T[,T...]), brackets or '...'."""
    words = shlex.split(command.replace("'", '"'), posix=False)
    return (" ..." in command or "[--" in command or "|" in command
            or any(re.fullmatch(r"[A-Z][A-Z_]+(\.\w+)?(\[.*)?", w) for w in words[1:]))


def _workspace(tmp_path: Path) -> Path:
    ws = tmp_path / "ws"
    ws.mkdir()
    for entry in ROOT.iterdir():
        if entry.name not in ("results", ".git", ".venv") and not entry.name.startswith("."):
            (ws / entry.name).symlink_to(entry)
    # scenarios/ is a folder of links, so that a file saved into it stays in the workspace
    (ws / "scenarios").unlink()
    (ws / "scenarios").mkdir()
    for entry in (ROOT / "scenarios").iterdir():
        if entry.name != "campaigns":
            (ws / "scenarios" / entry.name).symlink_to(entry)
    (ws / "scenarios" / "campaigns").mkdir()
    for entry in (ROOT / "scenarios" / "campaigns").iterdir():
        (ws / "scenarios" / "campaigns" / entry.name).symlink_to(entry)
    return ws


def _shell(command: str, ws: Path, where: str, timeout: float = 900) -> subprocess.CompletedProcess:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(["bash", "-c", command], cwd=ws, env=env, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, f"{where}: `{command}` exited {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _toml(text: str, ws: Path, where: str) -> None:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AssertionError(f"{where}: the TOML block does not parse: {exc}") from None
    if "scenarios" in doc:  # a campaign file: saved where the docs say, and run
        (ws / EXAMPLE_CAMPAIGN).write_text(text)
        _shell(f"uavcosim campaign {EXAMPLE_CAMPAIGN} --out results/doc-campaign --dashboard none", ws, where)
    elif "components" in doc and "connections" in doc:  # a whole scenario
        path = ws / f"doc_scenario_{where.rsplit(':', 1)[1]}.toml"
        path.write_text(text)
        _shell(f"uavcosim validate {path.name}", ws, where)


@pytest.mark.parametrize("doc", DOCS, ids=[p.name for p in DOCS])
def test_every_example_in_the_file_runs(doc: Path, tmp_path):
    ws = _workspace(tmp_path)
    for line, kind, text in code_blocks(doc):
        where = f"{doc.relative_to(ROOT)}:{line}"
        if kind == "toml":
            _toml(text, ws, where)
        elif kind == "python":
            script = ws / "doc_example.py"
            script.write_text(text)
            _shell(f"python {script.name}", ws, where)
        elif kind in ("sh", "bash", "console", "shell"):
            for command in command_lines(text):
                if command in REPLACED:
                    command = REPLACED[command][0]
                    if command is None:
                        continue
                elif is_synopsis(command):
                    continue  # test_synopses
                _shell(command, ws, where)


def test_synopses_name_only_options_the_commands_accept():
    """A usage line cannot run; each --option it shows must be one `uavcosim SUB --help` lists."""
    helps: dict[str, str] = {}
    checked = 0
    for doc in DOCS:
        for line, _kind, text in code_blocks(doc):
            for command in command_lines(text):
                if command in REPLACED or not is_synopsis(command) or not command.startswith("uavcosim "):
                    continue
                sub = command.split()[1]
                if sub not in helps:
                    helps[sub] = subprocess.run([sys.executable, "-m", "uavcosim.cli", sub, "--help"], capture_output=True,
                                                text=True, cwd=ROOT).stdout
                for option in re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", command):
                    assert option in helps[sub], f"{doc.name}:{line}: `uavcosim {sub}` has no option {option}"
                    checked += 1
    assert checked > 20


def test_every_replaced_command_is_still_in_the_docs():
    """The list is reviewed: an entry whose command left the docs must go too."""
    written = {c for doc in DOCS for _l, _k, text in code_blocks(doc) for c in command_lines(text)}
    assert sorted(set(REPLACED) - written) == []


def test_the_readme_main_job_prints_the_numbers_the_readme_gives(tmp_path):
    """The README's main job and the metrics lines it quotes (and its headline numbers) agree."""
    readme = (ROOT / "README.md").read_text()
    quoted = [line.strip() for line in readme.split("Its summary ends with these metrics", 1)[1].split("\n\n", 2)[1].splitlines()]
    assert len(quoted) >= 8
    ws = _workspace(tmp_path)
    printed = {line.strip() for line in _shell("uavcosim run scenarios/paper/nas_nominal.toml --no-plots", ws, "README.md").stdout.splitlines()}
    assert [q for q in quoted if q not in printed] == []
    values = {q.split()[0] if not q.startswith("final") else q.split()[1]: q.split()[-1] for q in quoted}
    glance = readme.split("## Results at a glance", 1)[1].split("From the checked-in report", 1)[0]
    p, q = (float(values[f"rate_fitness.{a}"]) for a in "pq")
    assert f"p/q {p:.2f}/{q:.2f} %" in glance and f"{float(values['rate_fitness.r']):.2f} %" in glance
    assert f"{float(values['attitude.k_r_eff']):.3g} and {float(values['attitude.delta_eff']):.4g}" in glance
    r_rms = next(q for q in quoted if q.startswith("rate_error.r")).split()[2]
    assert f"{float(r_rms):.3g} rad/s" in glance
