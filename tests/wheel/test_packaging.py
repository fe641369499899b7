"""The package as it is published and tested: CI runs the README's test command word for word and
the wheel smoke test on the Pythons the metadata and the README name."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
README = (REPO / "README.md").read_text()
CI = (REPO / ".ci" / "run").read_text()
PROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _readme_command(after: str) -> str:
    """The indented command line that follows the paragraph starting with ``after``."""
    block = README.split(after, 1)[1].split("\n\n", 2)[1]
    lines = [line.strip() for line in block.splitlines()]
    assert len(lines) == 1 and lines[0], block
    return lines[0]


def test_ci_runs_the_readmes_test_command_as_written_then_the_wheel_smoke_test():
    command = _readme_command("Set up and pass the tests")
    assert command.endswith("pytest -q") and "apt-get install" in command and "mavproxy" in command
    ci_lines = [line for line in CI.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    assert command in ci_lines
    assert ci_lines.index(command) < next(i for i, line in enumerate(ci_lines) if "tests/wheel/smoke.sh" in line)


def test_the_system_packages_of_the_suite_are_in_the_command():
    command = _readme_command("Set up and pass the tests")
    for package in ("chromium", "libtbb12", "valgrind"):
        assert re.search(rf"apt-get install [^&]*\b{package}\b", command), package


def test_the_readme_states_the_supported_pythons_the_metadata_declares():
    classified = [c.rsplit(" ", 1)[1] for c in PROJECT["classifiers"] if re.fullmatch(r"Programming Language :: Python :: 3\.\d+", c)]
    assert PROJECT["requires-python"] == f">={classified[0]}"
    assert f"CPython {', '.join(classified[:-1])} or {classified[-1]}" in README
    tried = re.search(r"^for minor in ([\d ]+); do", CI, re.M).group(1).split()  # .ci/run's smoke test, beside python3
    assert [f"3.{m}" for m in tried] == classified[1:]


def test_the_metadata_names_the_license_file():
    assert PROJECT["license"] == "MIT" and PROJECT["license-files"] == ["LICENSE"]
    assert (REPO / "LICENSE").read_text().startswith("MIT License")


def test_the_smoke_tests_metrics_comparison_forgives_last_bits_only():
    import importlib.util

    spec = importlib.util.spec_from_file_location("same_metrics", Path(__file__).with_name("same_metrics.py"))
    same = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(same)
    a = {"rate_error": {"p": {"rms": 0.0006296506335666954, "windows": [{"max": 1.0}]}}, "status": "complete"}
    assert same.differences(a, {"rate_error": {"p": {"rms": 0.0006296506335666956, "windows": [{"max": 1.0}]}}, "status": "complete"}) == []
    assert same.differences(a, {"rate_error": {"p": {"rms": 0.00062966, "windows": [{"max": 1.0}]}}, "status": "complete"}) \
        == ["rate_error.p.rms: 0.0006296506335666954 != 0.00062966"]
    assert same.differences(a, {"rate_error": {"p": {"rms": 0.0006296506335666954}}, "status": "crashed"}) \
        == ["rate_error.p.windows[0].max: only in one", "status: 'complete' != 'crashed'"]
