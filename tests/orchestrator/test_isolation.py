"""Process isolation (``isolation = "process"``): the same numbers as in process, one worker
per isolated component, FMU errors and warnings reported as in process, the scenario keys
validated, and canBeInstantiatedOnlyOncePerProcess lifted for isolated components."""
from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

from uavcosim.api import load_scenario, validate
from uavcosim.engine import Execution
from uavcosim.errors import InputError
from uavcosim.system import load_system

LOOP = """
connections = ["s.y -> a.u", "a.y -> i.u", "f.n -> g.m", "f.odd -> g.flag"]
[simulation]
stop_time = 0.2
step = 0.01
{sim}
[components.s]
fmu = "{Source}"
parameters = {{ y0 = 1.5 }}
[components.a]
fmu = "{Copy}"
parameters = {{ gain = 2.0 }}
{a}
[components.i]
fmu = "{Integrator}"
{i}
[components.f]
fmu = "{IntBool}"
[components.g]
fmu = "{IntBool}"
{g}
[record]
add = ["g.m", "g.flag"]
"""


def _scenario(write_scenario, sim="", a="", i="", g="", name="s.toml"):
    text = LOOP.replace("{sim}", sim).replace("{a}", a).replace("{i}", i).replace("{g}", g)
    return write_scenario(text.replace("{{", "{").replace("}}", "}"), name)


def _run(path, out=None, force=None, overrides=()):
    sc = load_scenario(path, overrides=overrides)
    if force:
        sc.force_isolation(force)
    return Execution(load_system(sc), out).run()


def test_isolated_components_give_the_same_rows_bit_for_bit(write_scenario):
    inproc = _run(_scenario(write_scenario))
    iso = _run(_scenario(write_scenario, sim='isolation = "process"', name="iso.toml"))
    assert inproc.status == iso.status == "complete", (inproc.message, iso.message)
    assert inproc.columns == iso.columns
    assert np.array_equal(inproc.data, iso.data)
    mixed = _run(_scenario(write_scenario, a='isolation = "process"', g='isolation = "process"', name="mixed.toml"))
    assert np.array_equal(inproc.data, mixed.data)


def test_an_fmu_error_in_a_worker_reads_as_in_process(write_scenario):
    """fmi2DoStep's error status, the FMU's log and the time: the same message either way."""
    msgs = []
    for iso, name in (("", "a.toml"), ('isolation = "process"', "b.toml")):
        r = _run(_scenario(write_scenario, a=iso, name=name), overrides=["a.fail_at=0.1"])
        assert r.status == "failed" and r.steps_done == 10, r.message
        msgs.append(r.message)
    assert msgs[0] == msgs[1]
    assert "component 'a'" in msgs[0] and "fmi2DoStep(t = 0.1" in msgs[0] and "deliberate failure" in msgs[0]


def test_scenario_keys_are_validated_with_file_and_key(write_scenario):
    p = _scenario(write_scenario, sim='isolation = "proces"\nstep_timeout = -1', a='isolation = 1')
    with pytest.raises(InputError) as e:
        load_scenario(p)
    text = str(e.value)
    assert "simulation.isolation: expected one of 'none', 'process', got 'proces' (did you mean 'process'?)" in text
    assert "simulation.step_timeout: expected a number > 0, got -1" in text
    assert "components.a.isolation: expected a string, got 1" in text
    assert str(p) in text


def _once_per_process(fmu, out):
    with zipfile.ZipFile(fmu) as zin:
        items = [(i, zin.read(i.filename)) for i in zin.infolist()]
    with zipfile.ZipFile(out, "w") as zout:
        for info, data in items:
            if info.filename == "modelDescription.xml":
                data = re.sub(rb'canBeInstantiatedOnlyOncePerProcess="false"', b'canBeInstantiatedOnlyOncePerProcess="true"', data)
            zout.writestr(info, data)
    return out


def test_isolation_lifts_can_be_instantiated_only_once_per_process(write_scenario, tfmus, tmp_path):
    once = _once_per_process(tfmus["Copy"], tmp_path / "Once.fmu")
    text = f"""
    connections = ["s.y -> a.u", "a.y -> b.u"]
    [simulation]
    stop_time = 0.05
    step = 0.01
    [components.s]
    fmu = "{{Source}}"
    [components.a]
    fmu = "{once}"
    [components.b]
    fmu = "{once}"
    """
    problems = validate(write_scenario(text, "twice.toml"))
    assert any("canBeInstantiatedOnlyOncePerProcess" in p.message and "isolation" in p.message for p in problems)
    r = _run(write_scenario(text + 'isolation = "process"\n', "isolated.toml"))
    assert r.status == "complete", r.message
    assert np.array_equal(r.column("b.y")[:-1], r.column("s.y")[:-1])


def test_a_simulink_style_export_declared_once_per_process_runs_twice_isolated(write_scenario, c_fmu, tmp_path):
    once = _once_per_process(c_fmu, tmp_path / "PositionPD_slx.fmu")
    text = f"""
    [simulation]
    stop_time = 0.05
    [components.p1]
    fmu = "{once}"
    [components.p2]
    fmu = "{once}"
    """
    assert any("canBeInstantiatedOnlyOncePerProcess" in p.message for p in validate(write_scenario(text, "slx.toml")))
    r = _run(write_scenario(text, "slx_iso.toml"), force="process")
    assert r.status == "complete" and r.steps_done == 10, r.message
    assert r.columns.count("p1.cmd.thrust") == r.columns.count("p2.cmd.thrust") == 1


def _second_build_of_copy(tmp_path):
    """The Copy test FMU built again from a changed source (same class, module and modelIdentifier):
    its y is gain*u + 100."""
    import fmu_tools

    src = (fmu_tools.FIXTURES / "Copy.py").read_text(encoding="utf-8")
    changed = src.replace("self.y = self.gain * self.u", "self.y = self.gain * self.u + 100.0")
    assert changed != src
    d = tmp_path / "second_build"
    d.mkdir()
    (d / "Copy.py").write_text(changed, encoding="utf-8")
    from pythonfmu import FmuBuilder

    return FmuBuilder.build_FMU(d / "Copy.py", dest=d)


def test_two_builds_of_one_fmu_run_side_by_side_when_isolated(write_scenario, tmp_path):
    second = _second_build_of_copy(tmp_path)
    text = f"""
    connections = ["s.y -> a.u", "s.y -> b.u"]
    [simulation]
    stop_time = 0.05
    step = 0.01
    isolation = "process"
    [components.s]
    fmu = "{{Source}}"
    [components.a]
    fmu = "{{Copy}}"
    [components.b]
    fmu = "{second}"
    """
    r = _run(write_scenario(text, "builds.toml"))
    assert r.status == "complete", r.message
    u = r.column("s.y")[:-1]
    assert np.array_equal(r.column("a.y")[:-1], u)  # each instance runs its own build's code
    assert np.array_equal(r.column("b.y")[:-1], u + 100.0)


def test_checkpoints_with_isolated_components_ask_only_for_the_state_capabilities(write_scenario, tmp_path):
    """An isolated FMU's state crosses its worker's socket; what is refused is an FMU that cannot
    serialise its state, isolated or not, before anything runs."""
    from uavcosim.api import RunOptions, run_scenario

    with pytest.raises(InputError) as e:
        run_scenario(_scenario(write_scenario, a='isolation = "process"'), tmp_path / "o", RunOptions(plots=False, save_state_at=[0.1]))
    msg = str(e.value)
    assert msg.startswith("--save-state-at: ") and "component 'a'" in msg and "isolation" not in msg
    assert 'canGetAndSetFMUstate="false" and canSerializeFMUstate="false"' in msg
    assert not (tmp_path / "o" / "results.csv").exists()


def test_fmu_states_cross_the_socket_in_chunks_and_resume_bit_for_bit(tmp_path, monkeypatch):
    """The paper's NAS loop with the plant and the attitude controller isolated: a checkpoint at
    0.1 s whose states came through the workers in 64-byte chunks (each about 1 kB: many packets each
    way), resumed, gives the uninterrupted in-process run's rows."""
    from pathlib import Path

    from uavcosim import api
    from uavcosim.fmi import isolated

    monkeypatch.setattr(isolated, "STATE_CHUNK", 64)
    repo = Path(__file__).resolve().parents[2]
    p = tmp_path / "n.toml"
    p.write_text(f'extends = "{repo / "scenarios/paper/nas_nominal.toml"}"\n[simulation]\nstop_time = 0.2\n'
                 '[components.plant]\nisolation = "process"\n[components.attitude]\nisolation = "process"\n')
    kw = {"fmu_dir": repo / "build" / "fmus", "plots": False}
    plain = api.run_scenario(api.load_scenario(p), tmp_path / "plain", api.RunOptions(**kw))
    saving = api.run_scenario(api.load_scenario(p), tmp_path / "saving", api.RunOptions(save_state_at=[0.1], **kw))
    ckpt = tmp_path / "saving" / "checkpoint_0.1s.zip"
    sizes = {name: c["state_bytes"] for name, c in api.read_checkpoint(ckpt)["components"].items()}
    assert sizes["plant"] > 64 * 10 and sizes["attitude"] > 64 * 10, sizes
    resumed = api.run_scenario(api.load_scenario(p), tmp_path / "resumed", api.RunOptions(resume_from=ckpt, **kw))
    assert plain.status == saving.status == resumed.status == "complete", resumed.message
    expected = (tmp_path / "plain" / "results.csv").read_bytes()
    assert (tmp_path / "saving" / "results.csv").read_bytes() == expected
    assert (tmp_path / "resumed" / "results.csv").read_bytes() == expected


def test_an_isolated_component_ends_the_run_terminated_or_diverged_as_in_process(misbehaver, tmp_path):
    # Misbehaver mode 3: fmi2Discard + fmi2Terminated at t = 0.05 s (the one errors.Terminated)
    p = tmp_path / "m.toml"
    p.write_text(f'[simulation]\nstop_time = 0.1\nstep = 0.005\n[components.m]\nfmu = "{misbehaver}"\n'
                 "parameters = { mode = 3, at = 0.05 }\n", encoding="utf-8")
    inproc, iso = _run(p), _run(p, force="process")
    assert inproc.status == iso.status == "terminated", (inproc.message, iso.message)
    assert inproc.message == iso.message and "component 'm'" in iso.message
    assert np.array_equal(inproc.data, iso.data) and iso.data[-1, 0] == 0.05


def test_an_isolated_plant_reports_its_own_divergence_as_in_process(tmp_path, capsys):
    # the plant's guard: a stuck 1e200 N.m torque makes its step fail with "diverged" in its log
    from pathlib import Path

    from uavcosim.cli import main

    repo = Path(__file__).resolve().parents[2]
    p = tmp_path / "d.toml"
    p.write_text(f'extends = "{repo / "scenarios/paper/nas_nominal.toml"}"\n[simulation]\nstop_time = 0.05\n'
                 '[[faults]]\ntarget = "attitude.tau_p -> plant.tau_p"\ntype = "stuck"\nvalue = 1e200\nstart = 0.02\n')
    base = ["run", str(p), "--fmu-dir", str(repo / "build" / "fmus"), "--quiet", "--no-plots"]
    assert main(base + ["--out", str(tmp_path / "in")]) == 3
    assert main(base + ["--out", str(tmp_path / "iso"), "--isolation", "process"]) == 3
    assert "component 'plant' (QuadrotorPlant.fmu) detected a divergence" in capsys.readouterr().err
    assert (tmp_path / "in" / "results.csv").read_bytes() == (tmp_path / "iso" / "results.csv").read_bytes()
