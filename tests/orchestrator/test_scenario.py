"""Scenario parsing and structural validation (no FMI)."""
from pathlib import Path

import pytest

from uavcosim.api import load_scenario
from uavcosim.errors import InputError
from uavcosim.load import load, parse_assignment

BASE = """
connections = ["s.y -> a.u"]
[simulation]
stop_time = 1.0
step = 0.01
[components.s]
fmu = "Source"
parameters = { y0 = 1.0 }
[components.a]
fmu = "sub/Copy.fmu"
parameters = { gain = 2.0 }
"""


def msgs(path):
    sc, problems = load(path)
    return sc, [p.message for p in problems if p.severity == "error"]


def test_defaults_and_resolution(tmp_path):
    p = tmp_path / "base.toml"
    p.write_text(BASE)
    sc = load_scenario(p)
    assert sc.step == 0.01 and sc.coupling == "gauss-seidel" and sc.n_steps == 100
    assert sc.components["s"].builtin == "Source" and sc.components["s"].fmu_path is None
    assert sc.components["a"].fmu_path == (tmp_path / "sub" / "Copy.fmu").resolve()
    assert str(sc.connections[0]) == "s.y -> a.u"
    assert sc.record.variables is None and sc.record.interval is None


def test_default_step_is_5ms(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text('[simulation]\nstop_time = 1.0\n[components.s]\nfmu = "S"\n')
    assert load_scenario(p).step == 0.005


def test_fmu_dir_env_and_flag(tmp_path, monkeypatch):
    p = tmp_path / "base.toml"
    p.write_text(BASE)
    sc = load_scenario(p)
    monkeypatch.setenv("UAVCOSIM_FMU_DIR", str(tmp_path / "env"))
    assert sc.components["s"].resolve_fmu() == tmp_path / "env" / "Source.fmu"
    assert sc.components["s"].resolve_fmu(tmp_path / "flag") == tmp_path / "flag" / "Source.fmu"
    monkeypatch.delenv("UAVCOSIM_FMU_DIR")
    checkout = Path(__file__).resolve().parents[2]  # an editable install: the checkout's build/fmus (uavcosim.fmu_home)
    assert sc.components["s"].resolve_fmu() == checkout / "build" / "fmus" / "Source.fmu"


def test_unknown_key_names_file_key_and_suggestion(tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text(BASE.replace("step = 0.01", "stpe = 0.01"))
    _, errs = msgs(p)
    assert any(str(p) in m and "simulation.stpe" in m and "did you mean 'step'" in m for m in errs), errs


def test_unknown_component_in_connection(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(BASE.replace('"s.y -> a.u"', '"s.y -> aa.u"'))
    _, errs = msgs(p)
    assert any("connections[0]" in m and "unknown component 'aa'" in m and "did you mean 'a'" in m for m in errs), errs


def test_bad_connection_syntax_and_double_driven(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(BASE.replace('["s.y -> a.u"]', '["s.y => a.u", "s.y -> a.u", "s.t_seen -> a.u"]'))
    _, errs = msgs(p)
    assert any("connections[0]" in m and "expected 'from_component.output -> to_component.input'" in m for m in errs)
    assert any("connections[2]" in m and "already driven by connections[1]" in m for m in errs)


def test_fault_validation(tmp_path):
    p = tmp_path / "f.toml"
    p.write_text(BASE + """
[[faults]]
target = "a.u"
type = "gian"
[[faults]]
target = "a.u"
type = "delay"
delay = 0.015
[[faults]]
target = "a.u"
type = "gain"
kk = 0.5
""")
    _, errs = msgs(p)
    assert any("faults[0].type" in m and "did you mean 'gain'" in m for m in errs), errs
    assert any("faults[1].delay" in m and "not an integer multiple" in m for m in errs), errs
    assert any("faults[2].kk" in m and "did you mean 'k'" in m for m in errs), errs


def test_stop_time_not_multiple_of_step(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE.replace("stop_time = 1.0", "stop_time = 1.004"))
    _, errs = msgs(p)
    assert any("simulation.stop_time" in m and "multiple" in m for m in errs)


def test_extends_deep_merge_and_provenance(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.toml").write_text(BASE)
    child = tmp_path / "child.toml"
    child.write_text("""
extends = "sub/base.toml"
[components.a.parameters]
gain = 5.0
[simulation]
step = 0.005
""")
    sc = load_scenario(child)
    assert sc.components["a"].parameters == {"gain": 5.0}
    assert sc.components["s"].parameters == {"y0": 1.0}
    assert sc.step == 0.005 and sc.stop_time == 1.0
    # relative FMU paths resolve against the file that wrote them
    assert sc.components["a"].fmu_path == (tmp_path / "sub" / "sub" / "Copy.fmu").resolve()
    assert sc.files == [child.resolve(), (tmp_path / "sub" / "base.toml").resolve()]
    # an error in a key that came from the base names the base file
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "sub/base.toml"\n[components.s]\nfmuu = "x"\n')
    _, errs = msgs(bad)
    assert any(str(bad.resolve()) in m and "components.s.fmuu" in m for m in errs), errs
    assert str(tmp_path / "sub" / "base.toml") in sc.where("components", "s", "parameters", "y0")


def test_extends_cycle_and_missing(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('extends = "b.toml"\n')
    b.write_text('extends = "a.toml"\n')
    with pytest.raises(InputError, match="circular extends"):
        load_scenario(a)
    c = tmp_path / "c.toml"
    c.write_text('extends = "nope.toml"\n')
    with pytest.raises(InputError, match="nope.toml' does not exist"):
        load_scenario(c)


def test_invalid_toml(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("[simulation\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_scenario(p)


def test_overrides(tmp_path):
    p = tmp_path / "base.toml"
    p.write_text(BASE)
    sc = load_scenario(p, step=0.02, stop_time=2.0, coupling="jacobi", overrides=["a.gain=3", "s.y0=-1.5"])
    assert (sc.step, sc.stop_time, sc.coupling) == (0.02, 2.0, "jacobi")
    assert sc.components["a"].parameters["gain"] == 3 and sc.components["s"].parameters["y0"] == -1.5
    with pytest.raises(InputError, match="unknown component 'b'"):
        load_scenario(p, overrides=["b.gain=1"])
    with pytest.raises(InputError, match="multiple"):
        load_scenario(p, step=0.3)
    assert parse_assignment("a.name=hello")[1] == "hello"
    assert parse_assignment("a.flag=true")[1] is True


def test_metrics_and_plots_parse(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(BASE + """
[[metrics.fitness]]
window = [0.2, 0.8]
pairs = { y = ["s.y", "a.y"] }
[[metrics.tracking]]
name = "pos"
pairs = { y = ["s.y", "a.y"] }
windows = [[0.0, 0.5]]
[metrics]
final = ["a.y"]
[[plots]]
title = "Y signals"
panels = [["s.y", "a.y"]]
true_values = { "s.y" = 1.0 }
""")
    sc = load_scenario(p)
    assert sc.metrics.fitness[0].pairs == {"y": ("s.y", "a.y")} and sc.metrics.fitness[0].window == (0.2, 0.8)
    assert sc.metrics.tracking[0].windows == [(0.0, 0.5)]
    assert sc.plots[0].file == "y_signals.png" and sc.plots[0].true_values == {"s.y": 1.0}


def test_top_level_key_written_after_a_table_gets_a_hint(tmp_path):
    p = tmp_path / "late.toml"
    p.write_text('[simulation]\nstop_time = 1.0\n[components.a]\nfmu = "A"\nconnections = ["a.y -> a.u"]\n')
    _, errs = msgs(p)
    assert any("components.a.connections" in m and "before the first [table] header" in m for m in errs), errs


FAULTED = BASE + """
[[faults]]
name = "weak"
target = "s.y -> a.u"
type = "gain"
events = [{ t = 0.2, k = 0.5 }, { t = 0.6, active = false }]
[[faults]]
target = "a.u"
type = "bias"
b = 0.1
"""


def test_overrides_address_simulation_and_faults_by_name(tmp_path):
    """The campaign grammar: simulation.KEY, faults.NAME.PARAM, faults.NAME.events[I].PARAM, as
    strings or a mapping; the overridden document is validated like the file."""
    p = tmp_path / "f.toml"
    p.write_text(FAULTED)
    sc = load_scenario(p, overrides={"simulation.stop_time": 2.0, "faults.weak.events[0].k": 0.25,
                                     "faults.bias@a.u.b": -0.2, "a.gain": 3})
    assert sc.stop_time == 2.0 and sc.components["a"].parameters["gain"] == 3
    assert sc.faults[0].events[0].params == {"k": 0.25} and sc.faults[1].params == {"b": -0.2}
    same = load_scenario(p, overrides=["simulation.stop_time=2.0", "faults.weak.events[0].k=0.25", "faults.bias@a.u.b=-0.2", "a.gain=3"])
    assert (same.stop_time, same.faults[0].events[0].params, same.faults[1].params) == (2.0, {"k": 0.25}, {"b": -0.2})
    with pytest.raises(InputError) as err:
        load_scenario(p, overrides={"simulation.stp": 1, "faults.wek.k": 1, "faults.weak.events[5].k": 1,
                                    "faults.weak.kk": 1, "faults.weak.events[0].k": "x"})
    text = str(err.value)
    assert "override simulation.stp: unknown key 'simulation.stp' (did you mean 'step'?)" in text
    assert "override faults.wek.k: no fault named 'wek' (did you mean 'weak'?)" in text
    assert "override faults.weak.events[5].k: fault 'weak' has no events[5] (2 event(s))" in text
    # values and new keys are checked by the validation, named by the override that wrote them
    assert "override faults.weak.kk: faults[0].kk: unknown key 'kk' (did you mean 'k'?)" in text
    assert "override faults.weak.events[0].k: faults[0].events[0].k: expected a number, got 'x'" in text
    assert len(err.value.problems) == 5


def test_step_response_metric_parses(tmp_path):
    p = tmp_path / "sr.toml"
    p.write_text(BASE + """
[[metrics.step_response]]
pairs = { y = ["s.y", "a.y"], u = ["s.y", "a.u"] }
start = { y = 0.2, u = 0.0 }
end = { y = 0.6 }
levels = [10, 50, 90]
""")
    g = load_scenario(p).metrics.step_response[0]
    assert g.name == "step_response" and g.start == {"y": 0.2, "u": 0.0} and g.end == {"y": 0.6}
    assert g.levels == (10.0, 50.0, 90.0)


def test_step_response_metric_errors_name_file_and_key(tmp_path):
    p = tmp_path / "bad_sr.toml"
    p.write_text(BASE + """
[[metrics.fitness]]
name = "steps"
pairs = { y = ["s.y", "a.y"] }
[[metrics.step_response]]
name = "steps"
pairs = { y = ["s.y", "a.y"], u = ["s.y", "a.u"] }
start = { y = 0.5, w = 1.0 }
end = { y = 0.5 }
levels = [10, 95.5]
""")
    _, errs = msgs(p)
    text = "\n".join(errs)
    assert f"{p}: metrics.step_response[0].start.w: 'w' is not a label of pairs" in text
    assert f"{p}: metrics.step_response[0].start: no step time for pair 'u'" in text
    assert f"{p}: metrics.step_response[0].end.y: expected a time after start.y = 0.5 s, got 0.5" in text
    assert f"{p}: metrics.step_response[0].levels: expected a list of distinct whole percentages" in text
    assert "metric name 'steps' is used more than once" in text
    p.write_text(BASE + '[[metrics.step_response]]\npairs = { y = ["s.y", "a.y"] }\n')
    assert any(f"{p}: metrics.step_response[0].start: expected a table of step times" in e for e in msgs(p)[1])
