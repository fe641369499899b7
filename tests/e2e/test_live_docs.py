"""docs/live.md, sections "Real-time pacing" and "MAVLink telemetry": every command a user can copy
runs (at a small size: --stop-time 0.5 appended), and the [mavlink] example is a valid section.
The MAVProxy command is run, with its log options, by test_mavlink_stream.py."""
import re
import shlex
import shutil
import subprocess
import sys

from _e2e import ROOT, uavcosim

from uavcosim.api import load_scenario

DOC = (ROOT / "docs" / "live.md").read_text()


def section(title: str) -> str:
    start = DOC.index(f"## {title}")
    end = DOC.find("\n## ", start + 1)
    return DOC[start:end if end > 0 else None]


def commands(text: str) -> list[str]:
    """The indented (code) lines that start a program, without trailing comments."""
    found = []
    for line in text.splitlines():
        if line.startswith("    ") and re.match(r"\s+(uavcosim|chrt|mavproxy\.py) ", line):
            found.append(line.split("  #")[0].strip())
    return found


PACING, MAVLINK = section("Real-time pacing"), section("MAVLink telemetry")


def test_the_sections_have_the_commands_this_test_runs():
    assert len(commands(PACING)) == 3 and len(commands(MAVLINK)) == 2
    assert commands(MAVLINK)[1].startswith("mavproxy.py --master=udpin:127.0.0.1:14550")


def run_small(cmd: str, tmp_path, i: int):
    """The command with --stop-time 0.5; `chrt -f 10 uavcosim ...` as written where SCHED_FIFO is
    allowed (root or CAP_SYS_NICE), else its uavcosim part (the scheduling is the only difference)."""
    argv = shlex.split(cmd) + ["--stop-time", "0.5", "--out", str(tmp_path / f"run{i}"), "--no-plots"]
    if argv[0] == "chrt":
        assert argv[:4] == ["chrt", "-f", "10", "uavcosim"], cmd
        proc = subprocess.run(argv[:3] + [sys.executable, "-m", "uavcosim.cli"] + argv[4:], cwd=ROOT, capture_output=True, text=True)
        if not (proc.returncode and "not permitted" in proc.stderr):
            return proc
        argv = argv[3:]
    assert argv[0] == "uavcosim", cmd
    return uavcosim(*argv[1:])


def test_pacing_and_telemetry_commands_run(tmp_path):
    assert shutil.which("chrt"), "chrt (util-linux) is what docs/live.md proposes for SCHED_FIFO"
    for i, cmd in enumerate(commands(PACING) + commands(MAVLINK)[:1]):
        proc = run_small(cmd, tmp_path, i)
        assert proc.returncode == 0, (cmd, proc.stderr)
        assert "realtime   x" in proc.stdout, (cmd, proc.stdout)
    assert "mavlink    udpout:127.0.0.1:14550" in proc.stdout


def test_the_mavlink_example_is_a_valid_section(tmp_path):
    block = MAVLINK[MAVLINK.index("```toml") + len("```toml"):MAVLINK.index("```", MAVLINK.index("```toml") + 3)]
    path = tmp_path / "with_mavlink.toml"
    path.write_text(f'extends = "{ROOT / "scenarios" / "paper" / "nas_nominal.toml"}"\n{block}')
    sc = load_scenario(path)
    assert sc.mavlink.url == "udpout:127.0.0.1:14550" and sc.mavlink.rate_hz == 25.0 and sc.mavlink.system_id == 1
    assert sc.mavlink.pose["psi"] == "plant.psi" and sc.mavlink.estimates is None


def test_the_benchmark_the_section_quotes_runs_and_prints_its_figures():
    assert "python benchmarks/bench_realtime.py" in PACING
    proc = subprocess.run([sys.executable, "benchmarks/bench_realtime.py", "--stop-time", "0.5", "--factor", "10"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr  # 1: the targets were not met (a loaded machine), said on stdout
    out = proc.stdout
    assert "x10    complete: 101 rows released in" in out and "lateness p50" in out and "busy" in out, out
    assert ("targets met" in out) == (proc.returncode == 0)
