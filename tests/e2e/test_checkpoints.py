"""Checkpoints on the real system: `run --save-state-at T` and `--resume-from CHECKPOINT` continue a
run bit for bit (faults with state active: noise, delay, dropout, stuck; multi-rate; Jacobi), and
a resume against another scenario or FMU, or a save with an FMU that cannot serialise its state,
is refused naming what differs (docs/checkpoints.md)."""
from __future__ import annotations

import json
import shutil
import zipfile

import numpy as np
import pytest
from _e2e import ROOT, uavcosim

from uavcosim.api import RunOptions, load_scenario, read_checkpoint, run_scenario
from uavcosim.cmd_build import ensure_built
from uavcosim.errors import InputError

FMU_DIR = ROOT / "build" / "fmus"
CATALOGUE = ROOT / "scenarios" / "examples" / "fault_catalogue.toml"


def _run(scenario, out, **kw):
    stop = kw.pop("stop_time")
    sc = load_scenario(scenario, stop_time=stop, overrides=kw.pop("overrides", ()))
    res = run_scenario(sc, out, RunOptions(fmu_dir=kw.pop("fmu_dir", FMU_DIR), plots=False, builder=ensure_built, **kw))
    assert res.status == "complete", res.message
    return res


def _rows_from(res, t):
    data = res.execution.data
    return data[data[:, 0] >= t - 1e-9]


def _same_outputs(a, b) -> None:
    """results.csv, fault_events.csv and the metrics of two runs equal (the text, so bit for bit)."""
    for name in ("results.csv", "fault_events.csv"):
        assert (a.out_dir / name).read_bytes() == (b.out_dir / name).read_bytes(), name
    assert a.metrics["metrics"] == b.metrics["metrics"]


@pytest.fixture(scope="module")
def catalogue_runs(tmp_path_factory):
    """fault_catalogue to 20 s: uninterrupted; the same saving at 12 s and 19 s; resumed from each."""
    d = tmp_path_factory.mktemp("ckpt")
    plain = _run(CATALOGUE, d / "plain", stop_time=20.0)
    saving = _run(CATALOGUE, d / "saving", stop_time=20.0, save_state_at=[12.0, 19.0])
    resumed = {t: _run(CATALOGUE, d / f"resumed_{t:g}", stop_time=20.0, resume_from=d / "saving" / f"checkpoint_{t:g}s.zip")
               for t in (12.0, 19.0)}
    return plain, saving, resumed


def test_saving_checkpoints_changes_nothing_in_the_run(catalogue_runs):
    plain, saving, _ = catalogue_runs
    assert [p.rsplit("/", 1)[-1] for p in saving.metrics["checkpoints"]] == ["checkpoint_12s.zip", "checkpoint_19s.zip"]
    _same_outputs(plain, saving)


@pytest.mark.parametrize("t", [12.0, 19.0])
def test_a_run_resumed_with_faults_active_equals_the_uninterrupted_run_bit_for_bit(catalogue_runs, t):
    plain, _, resumed = catalogue_runs
    res = resumed[t]
    after = _rows_from(res, t)
    assert len(after) == round((20.0 - t) / 0.005) + 1 and after[0, 0] == t
    assert np.array_equal(after, _rows_from(plain, t))  # the rows computed after the restore
    # the faults with state were active across the checkpoint: noise all along, delay from 12 s,
    # dropout in [18, 22) s; so were the adaptive estimates (the CAS's k_r_hat moves)
    events = {(e["fault"], e["active"]) for e in plain.execution.fault_events if e["time"] <= t}
    assert {("p_noise", True), ("q_delay", True)} <= events and (("r_dropout", True) in events) == (t > 18)
    k_r = res.execution.column("attitude.k_r_hat")
    assert k_r[-1] != k_r[res.execution.data[:, 0] >= t][0]
    _same_outputs(plain, res)  # whole files: the rows before t come from the checkpoint
    assert res.metrics["resumed_from"]["time"] == t and res.metrics["steps"] == plain.metrics["steps"]


def test_the_manifest_names_the_scenario_the_fmus_and_the_states(catalogue_runs):
    _, saving, _ = catalogue_runs
    path = saving.out_dir / "checkpoint_12s.zip"
    m = read_checkpoint(path)
    assert (m["format"], m["version"], m["time"], m["step_index"]) == ("uavcosim-checkpoint", 1, 12.0, 2400)
    assert set(m["components"]) == {"trajectory", "position", "attitude", "plant"}
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        for name, c in m["components"].items():
            assert len(c["guid"]) > 0 and len(c["sha256"]) == 64 and c["state"] in names
            assert len(z.read(c["state"])) == c["state_bytes"] > 0
        faults = json.loads(z.read("faults.json"))
    assert sorted(f["name"] for f in faults) == sorted(f.name for f in load_scenario(CATALOGUE).faults)
    assert m["recorder"]["rows"] == 2400 and m["scenario"]["document"]["name"] == "fault_catalogue"


@pytest.mark.parametrize("scenario, stop, t", [
    ("examples/nas_nominal_pd_10ms.toml", 3.0, 2.505),  # an odd step: the 10 ms PD's outputs are held, its next pending
    ("external/nas_nominal_jacobi.toml", 3.0, 2.5),  # Jacobi: every feedthrough connection delayed by one step
])
def test_multi_rate_and_jacobi_runs_resume_bit_for_bit(tmp_path, scenario, stop, t):
    path = ROOT / "scenarios" / scenario
    plain = _run(path, tmp_path / "plain", stop_time=stop, save_state_at=[t])
    resumed = _run(path, tmp_path / "resumed", stop_time=stop, resume_from=tmp_path / "plain" / f"checkpoint_{t:g}s.zip")
    assert np.array_equal(_rows_from(resumed, t), _rows_from(plain, t)) and len(_rows_from(plain, t)) > 50
    _same_outputs(plain, resumed)


def test_a_resume_against_another_scenario_or_fmu_is_refused_naming_it(catalogue_runs, tmp_path):
    _, saving, _ = catalogue_runs
    ckpt = saving.out_dir / "checkpoint_12s.zip"
    with pytest.raises(InputError) as e:
        _run(CATALOGUE, tmp_path / "a", stop_time=20.0, resume_from=ckpt, overrides=["faults.p_noise.sigma=0.002"])
    assert str(ckpt) in str(e.value) and "faults.p_noise.params.sigma: checkpoint 0.001, this run 0.002" in str(e.value)
    with pytest.raises(InputError) as e:
        _run(CATALOGUE, tmp_path / "b", stop_time=25.0, resume_from=ckpt)
    assert "stop_time: checkpoint 20.0, this run 25.0" in str(e.value)
    # the same names, another file: a copy of the FMUs with one of them altered (a zip comment)
    other = tmp_path / "fmus"
    shutil.copytree(FMU_DIR, other, ignore=shutil.ignore_patterns("thirdparty", "zoo"))
    with zipfile.ZipFile(other / "AttitudeCAS.fmu", "a") as z:
        z.comment = b"another build"
    with pytest.raises(InputError) as e:
        run_scenario(load_scenario(CATALOGUE, stop_time=20.0), tmp_path / "c", RunOptions(fmu_dir=other, plots=False, resume_from=ckpt))
    assert "component 'attitude'" in str(e.value) and "file SHA-256" in str(e.value)
    assert not (tmp_path / "c" / "results.csv").exists()  # refused before anything ran


def test_the_command_line_saves_resumes_and_refuses(tmp_path):
    base = ("run", CATALOGUE, "--stop-time", 1.0, "--no-plots", "--quiet")
    proc = uavcosim(*base, "--out", tmp_path / "a", "--save-state-at", "0.5,0.75", "--save-state-at", 0.9)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "a").glob("checkpoint_*")) == ["checkpoint_0.5s.zip", "checkpoint_0.75s.zip", "checkpoint_0.9s.zip"]
    proc = uavcosim(*base, "--out", tmp_path / "b", "--resume-from", tmp_path / "a" / "checkpoint_0.5s.zip", "--save-state-at", 0.75)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "a" / "results.csv").read_bytes() == (tmp_path / "b" / "results.csv").read_bytes()
    # the resumed run's own checkpoint holds what the uninterrupted run's holds: the restore was complete
    with zipfile.ZipFile(tmp_path / "a" / "checkpoint_0.75s.zip") as za, zipfile.ZipFile(tmp_path / "b" / "checkpoint_0.75s.zip") as zb:
        assert sorted(za.namelist()) == sorted(zb.namelist())
        assert all(za.read(n) == zb.read(n) for n in za.namelist())
    proc = uavcosim(*base, "--out", tmp_path / "c", "--resume-from", tmp_path / "a" / "checkpoint_0.75s.zip", "--set", "attitude.alpha=250")
    assert proc.returncode == 2 and "components.attitude.parameters.alpha: checkpoint 300.0, this run 250.0" in proc.stderr
    proc = uavcosim(*base, "--out", tmp_path / "d", "--save-state-at", 0.0025)
    assert proc.returncode == 2 and "--save-state-at 0.0025: not on the macro-step grid" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_saving_with_an_fmu_that_cannot_serialise_its_state_is_an_input_error_naming_it(tmp_path):
    scenario = ROOT / "scenarios" / "thirdparty" / "cas_nominal_simulink_pd.toml"
    built = uavcosim("build")  # the scenario names build/fmus/thirdparty/PositionPD_slx.fmu; a fresh clone has none
    assert built.returncode == 0, built.stderr
    proc = uavcosim("run", scenario, "--stop-time", 1.0, "--out", tmp_path, "--no-plots", "--save-state-at", 0.5)
    assert proc.returncode == 2, proc.stderr
    assert "component 'position'" in proc.stderr and 'canSerializeFMUstate="false"' in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "results.csv").exists()


def test_a_save_time_the_run_does_not_reach_is_reported(tmp_path):
    warnings = []
    # A divergence bound of 0.7 that z_ref passes at 2.445 s ends the run early; only the
    # positions are recorded (and checked against it): the plant's acc_z reads g from the start.
    scenario = tmp_path / "catalogue_positions.toml"
    scenario.write_text(f'extends = "{CATALOGUE.as_posix()}"\n[record]\nvariables = ["trajectory.z_ref", "plant.z"]\n')
    sc = load_scenario(scenario, stop_time=3.0, overrides=["simulation.divergence_bound=0.7"])
    res = run_scenario(sc, tmp_path, RunOptions(fmu_dir=FMU_DIR, plots=False, builder=ensure_built, save_state_at=[1.0, 2.9], warn=warnings.append))
    assert res.status == "diverged" and [p.rsplit("/", 1)[-1] for p in res.metrics["checkpoints"]] == ["checkpoint_1s.zip"]
    assert "no checkpoint at t = 2.9 s: the run ended at t = 2.445 s" in warnings
    assert not (tmp_path / "checkpoint_2.9s.zip").exists()
