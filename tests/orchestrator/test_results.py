"""The results writers: the forked background writer and the in-process one write the same file."""
import os

import numpy as np
import pytest

from uavcosim.results import BackgroundCsvWriter, open_writer, read_results


def _write(writer, blocks):
    writer.start(["time", "a.x", "b.y"])
    for b in blocks:
        writer.write_block(b)
    writer.close()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_background_and_in_process_writers_agree(tmp_path):
    rng = np.random.default_rng(1)
    blocks = [np.column_stack([np.arange(5) * 0.1 + i, rng.standard_normal((5, 2))]) for i in range(3)]
    blocks[1][2, 1] = np.nan
    w1 = open_writer(tmp_path / "bg.csv", background=True)
    assert isinstance(w1, BackgroundCsvWriter)
    _write(w1, blocks)
    _write(open_writer(tmp_path / "fg.csv", background=False), blocks)
    assert (tmp_path / "bg.csv").read_bytes() == (tmp_path / "fg.csv").read_bytes()
    cols, data = read_results(tmp_path / "bg.csv")
    assert cols == ["time", "a.x", "b.y"]
    assert np.array_equal(data, np.vstack(blocks), equal_nan=True)  # exact round trip


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_no_file_when_the_run_fails_before_the_header(tmp_path):
    w = open_writer(tmp_path / "none.csv", background=True)
    w.close()
    assert not (tmp_path / "none.csv").exists()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_the_forked_writer_runs_at_the_lowest_priority(tmp_path):
    """The run must never wait for its writer: a paced run's wake-ups came late at every hand-over."""
    from uavcosim.results import WRITER_NICENESS

    w = open_writer(tmp_path / "bg.csv", background=True)
    w.start(["time"])  # returns once the child has the file open, long after it reniced itself
    try:
        assert os.getpriority(os.PRIO_PROCESS, w._pid) == min(19, os.getpriority(os.PRIO_PROCESS, 0) + WRITER_NICENESS)
    finally:
        w.close()
