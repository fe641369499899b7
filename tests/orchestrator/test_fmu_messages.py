"""Every message an FMU sends reaches the user: all log categories on, the level filtered on our
side (uavcosim.fmi.fmu_log), in process and in the isolated worker; a run that fails or ends
`terminated` quotes the FMU's last lines; a pythonfmu FMU whose do_step raised is never freed
(fmi2Fatal), so cleaning up after it cannot crash the run's process."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

from uavcosim.fmi.fmu_log import FmuLog

SCENARIO = """
connections = ["s.y -> r.u"]
[simulation]
stop_time = 0.1
step = 0.01
[components.s]
fmu = "{Source}"
[components.r]
fmu = "{%s}"
"""
RAISED = "RuntimeError('raiser: sensor table exhausted at t=0.05')"


def _cli(*args, **env):
    return subprocess.run([sys.executable, "-m", "uavcosim.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, **env})


def _metrics(out):
    return json.loads((out / "metrics.json").read_text())


def test_the_exception_a_pythonfmu_fmu_raised_in_do_step_is_in_the_message_in_process_and_isolated(
        write_scenario, tmp_path):
    for iso in ("", 'isolation = "process"\n'):
        p = write_scenario(SCENARIO % "Raiser" + iso, f"raiser{len(iso)}.toml")
        out = tmp_path / f"o{len(iso)}"
        proc = _cli("run", p, "--out", out, "--quiet", "--no-plots")
        assert proc.returncode == 1, proc.stderr
        assert "Fatal py exception encountered: [doStep]" in proc.stderr and RAISED in proc.stderr, proc.stderr
        assert "the FMU logged nothing" not in proc.stderr
        m = _metrics(out)
        assert m["status"] == "failed" and RAISED in m["message"], m


def test_a_terminating_fmus_last_words_are_in_the_message_and_in_metrics(write_scenario, tmp_path):
    """A safety monitor logs why (at OK and WARNING) and then discards with fmi2Terminated."""
    p = write_scenario(SCENARIO % "Monitor")
    proc = _cli("run", p, "--out", tmp_path / "o", "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    m = _metrics(tmp_path / "o")
    assert m["status"] == "terminated", m
    for line in ("[OK] crash flag 3 (altitude): z = -5 m below ground at t=0.05",
                 "[WARNING] crash flag 3 (altitude): ending the simulation"):
        assert line in m["message"] and line in proc.stderr, (line, m["message"])


def test_after_fmi2_fatal_the_run_ends_failed_every_time_and_never_crashes(write_scenario, tmp_path):
    """pythonfmu 0.7 releases the instance when do_step raises and again in fmi2FreeInstance.
    Under PYTHONMALLOC=debug freed memory is overwritten, so that second release crashes every
    time (it did: exit 139); without it, about 1 run in 9 crashed. Now the instance is never freed."""
    p = write_scenario(SCENARIO % "Raiser")
    for i in range(2):
        proc = _cli("run", p, "--out", tmp_path / f"debug{i}", "--quiet", "--no-plots", PYTHONMALLOC="debug")
        assert proc.returncode == 1 and RAISED in proc.stderr, (proc.returncode, proc.stderr[-2000:])

    def one(i):
        return _cli("run", p, "--out", tmp_path / f"o{i}", "--quiet", "--no-plots").returncode

    # without the debug allocator the old crash came about 1 run in 9: 20 runs would have shown it
    # with 90 % probability; the two runs above show it every time
    with ThreadPoolExecutor(2) as pool:
        codes = list(pool.map(one, range(20)))
    assert codes == [1] * 20, codes


def test_the_log_keeps_problems_that_chatter_would_push_out():
    log = FmuLog(3)
    log.append("[WARNING] w")
    log.append("[ERROR] e")
    for i in range(10):
        log.append(f"[OK] chatter {i}")
    assert list(log) == ["[WARNING] w", "[ERROR] e", "[OK] chatter 7", "[OK] chatter 8", "[OK] chatter 9"]
    assert next(reversed(log)) == "[OK] chatter 9" and log.problems() == ["[WARNING] w", "[ERROR] e"]
    assert len(log) == 5 and bool(log) and not FmuLog(3)
