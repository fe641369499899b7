"""engine/checkpoint.py without real FMUs: every fault type's state survives the file's JSON, the
recorder continues where it stopped, save times and files are checked with clear messages, and an
FMU that cannot serialise its state is named. (Whole runs: tests/e2e/test_checkpoints.py.)"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uavcosim import faults as F
from uavcosim.engine import checkpoint as C
from uavcosim.engine.observers import Recorder
from uavcosim.errors import InputError

PARAMS = {"gain": {"k": 0.5}, "bias": {"b": 0.1}, "stuck": {}, "drift": {"rate": 0.2}, "noise": {"sigma": 0.3},
          "delay": {"steps": 3}, "dropout": {"probability": 0.5}}


def _fault(type_):
    # on at step 5, a parameter change at step 20 (delay: a longer one), off at 60
    change = {"steps": 5} if type_ == "delay" else {k: 2 * v for k, v in PARAMS[type_].items()}
    sched = [F.Event(5, True, {}), F.Event(20, True, change), F.Event(60, False, {})]
    return F.make_fault(type_, f"{type_}_f", "c.u", PARAMS[type_], sched, seed=7, sample_dt=0.01)


def _drive(f, ks):
    return [f.apply(k, 0.01 * k, math.sin(0.3 * k)) for k in ks]


@pytest.mark.parametrize("type_", sorted(F.FAULT_CLASSES))
def test_every_fault_type_continues_bit_identically_from_its_saved_state(type_):
    a, b = _fault(type_), _fault(type_)
    _drive(a, range(0, 30))
    saved = json.loads(json.dumps(C.fault_states([a])))  # as the file holds it
    C.restore_fault_states([b], saved, "test")
    later = range(30, 80)
    assert _drive(b, later) == _drive(a, later)
    assert b.log == a.log and len(a.log) == 3


def test_noise_keeps_the_generators_cached_gaussian():
    a, b = _fault("noise"), _fault("noise")
    _drive(a, range(0, 8))  # 3 draws at steps 5, 6, 7: gauss() caches every second value
    assert a.rng.getstate()[2] is not None
    C.restore_fault_states([b], json.loads(json.dumps(C.fault_states([a]))), "test")
    assert _drive(b, range(8, 12)) == _drive(a, range(8, 12))


def test_a_fault_attribute_that_cannot_be_saved_is_named():
    f = _fault("gain")
    f.cache = object()
    with pytest.raises(TypeError, match="fault 'gain_f' attribute cache: a object cannot be checkpointed"):
        C.fault_states([f])


def test_faults_of_another_scenario_are_refused():
    saved = C.fault_states([_fault("gain")])
    with pytest.raises(InputError, match="the checkpoint's faults"):
        C.restore_fault_states([_fault("bias")], saved, "x.zip")


class _Writer:
    def __init__(self):
        self.blocks = []

    def write_block(self, blk):
        self.blocks.append(blk.copy())


def _fill(rec, rows, start):
    for i in range(rows):
        rec.tcol[rec.nb] = start + i
        rec.rows[rec.nb][:] = [start + i, -(start + i)]
        rec.nb += 1
        if rec.nb - rec.checked >= rec.CHECK_ROWS:
            assert rec.check() is None
            if rec.nb == rec.size:
                rec.flush()


def test_the_recorder_continues_where_the_snapshot_was_taken():
    cols = ["time", "a", "b"]
    whole, w_whole = Recorder(cols, 2, 1e9, None), None
    whole.writer = w_whole = _Writer()
    _fill(whole, 530, 0)  # one flush of 500, 30 pending, 25 of them checked
    rows, pending, checked = whole.snapshot()
    assert (len(rows), pending, checked) == (530, 30, 25)
    resumed = Recorder(cols, 2, 1e9, _Writer())
    resumed.restore(rows, pending, checked)
    for rec in (whole, resumed):
        _fill(rec, 600, 530)
        rec.check_and_flush()
    assert np.array_equal(resumed.data(), whole.data()) and len(whole.data()) == 1130
    assert np.array_equal(np.vstack(resumed.writer.blocks), np.vstack(w_whole.blocks))
    with pytest.raises(Exception, match="do not fit"):
        Recorder(["time", "a"], 1, 1e9, None).restore(rows, pending, checked)


class _Sc:
    path, start_time, step, stop_time = "s.toml", 0.0, 0.005, 30.0
    n_steps = 6000


def test_save_times_must_lie_on_the_grid_inside_the_run():
    assert C.save_indices(_Sc, [12.0, 0.0, 12.000000001, 29.995]) == [0, 2400, 5999]
    for t, text in ((12.003, "--save-state-at 12.003: not on the macro-step grid of s.toml (start 0 s, step 0.005 s); "
                              "expected start + k*step, e.g. 12 or 12.005"),
                    (30.0, "--save-state-at 30: outside the run of s.toml: expected 0 <= T < stop time 30 s"),
                    (-1.0, "outside the run"), (math.nan, "expected a time in s")):
        with pytest.raises(InputError) as e:
            C.save_indices(_Sc, [t])
        assert text in str(e.value)
    with pytest.raises(InputError, match="not after the checkpoint the run resumes from"):
        C.save_indices(_Sc, [10.0], after=2400)


def test_a_file_that_is_not_a_checkpoint_is_refused_naming_it(tmp_path):
    bad = tmp_path / "c.zip"
    bad.write_text("no zip")
    with pytest.raises(InputError, match=f"{bad}: not a readable checkpoint"):
        C.read(bad)
    with pytest.raises(InputError, match="checkpoint file not found"):
        C.read(tmp_path / "none.zip")
    import zipfile

    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("manifest.json", json.dumps({"format": "something else", "version": 1}))
    with pytest.raises(InputError, match="not a uavcosim-checkpoint version 1 file"):
        C.read(bad)


def test_saving_with_fmus_that_cannot_serialise_their_state_names_them(write_scenario, tmp_path):
    from test_master import FAULT_BASE  # three plain pythonfmu FMUs, which declare no state capabilities

    from uavcosim.api import RunOptions, run_scenario

    p = write_scenario(FAULT_BASE)
    with pytest.raises(InputError) as e:
        run_scenario(p, tmp_path / "o", RunOptions(plots=False, save_state_at=[0.05]))
    msg = str(e.value)
    assert msg.startswith("--save-state-at: ") and "component 's'" in msg and "component 'a'" in msg
    assert 'canGetAndSetFMUstate="false" and canSerializeFMUstate="false"' in msg
    assert not (tmp_path / "o" / "results.csv").exists()


def test_an_instance_that_cannot_carry_fmu_states_is_named_before_the_loop():
    from uavcosim.errors import RunError

    class _System:
        components: dict = {}
        scenario = _Sc

    ck = C.Checkpointing(_System, [10], None, None)
    with pytest.raises(RunError, match="the instance of component\\(s\\) worker cannot save or restore FMU states"):
        ck.attach(None, {"worker": object()}, np.zeros(1), [], None)
