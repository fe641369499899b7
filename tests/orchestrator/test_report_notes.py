"""The report's first paragraph says how long its command ran, and whether the tree it came from
had uncommitted changes (naming them)."""
import subprocess

from uavcosim.paper.report import _git_note, _took_note, run_timing


def _git(*args, cwd):
    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True)


def test_the_git_note_says_clean_or_names_the_uncommitted_changes(tmp_path, monkeypatch):
    _git("init", "-q", cwd=tmp_path)
    (tmp_path / "a.txt").write_text("1")
    _git("add", "a.txt", cwd=tmp_path)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x", cwd=tmp_path)
    monkeypatch.chdir(tmp_path)
    assert _git_note().endswith("(a clean tree)")
    (tmp_path / "a.txt").write_text("2")
    note = _git_note()
    assert "**with uncommitted changes** to `a.txt`" in note and "may not reproduce it" in note


class _Run:
    def __init__(self, name):
        self.experiment = type("E", (), {"name": name})()


def test_the_run_time_is_stated_and_a_re_rendering_quotes_the_runs_it_reused():
    runs = [_Run(f"e{i}") for i in range(18)]
    timing = run_timing(1440.0, 2, runs)
    assert timing["experiments"] == [f"e{i}" for i in range(18)] and timing["cores"] and timing["finished"]
    assert _took_note(timing, runs).startswith(" It ran 18 experiments, 2 at a time, in 24.0 min of wall time on ")
    reused = _took_note(timing, runs, reused=True)
    assert reused.startswith(" Its runs (18 experiments, 2 at a time) took 24.0 min of wall time on ")
    assert f"finished {timing['finished']}; this rendering (--reuse) reused them." in reused
    # no timing.json, or one of other runs: the rendering says it cannot tell the total
    for other in (None, run_timing(60.0, 2, runs[:3])):
        assert "whose total time was not recorded" in _took_note(other, runs, reused=True)
    assert _took_note(None, runs) == ""


def test_the_report_rewriting_its_own_checked_in_folder_is_no_change(tmp_path, monkeypatch):
    _git("init", "-q", cwd=tmp_path)
    (tmp_path / "report").mkdir()
    for f in ("a.txt", "report/report.md"):
        (tmp_path / f).write_text("1")
    _git("add", ".", cwd=tmp_path)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "x", cwd=tmp_path)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "report" / "report.md").write_text("2")  # the report being regenerated in place
    assert _git_note(tmp_path / "report").endswith("(a clean tree)")
    assert "`report/report.md`" in _git_note()  # without its folder named, it is a change
    (tmp_path / "a.txt").write_text("2")
    assert "to `a.txt`:" in _git_note(tmp_path / "report")
