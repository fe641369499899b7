"""Bad scenarios: every problem at once, each naming the file, the entry and what was expected."""
import pytest

from uavcosim.api import check_scenario
from uavcosim.cli import main

GOOD = """
connections = ["s.y -> a.u", "a.y -> b.u"]
[simulation]
stop_time = 0.1
step = 0.01
[components.s]
fmu = "{Source}"
[components.a]
fmu = "{Copy}"
parameters = { gain = 2.0 }
[components.b]
fmu = "{Copy}"
"""


def errors(path, **kw):
    problems = check_scenario(path, **kw).problems
    return [p.message for p in problems if p.severity == "error"], [p.message for p in problems if p.severity == "warning"]


def test_good_scenario_is_clean(write_scenario):
    errs, warns = errors(write_scenario(GOOD))
    assert errs == [] and warns == []


def test_variable_typo_names_file_entry_and_suggestion(write_scenario):
    p = write_scenario(GOOD.replace('"s.y -> a.u"', '"s.y -> a.uu"'))
    errs, warns = errors(p)
    assert len(errs) == 1
    assert str(p) in errs[0] and "connections[0]" in errs[0] and "no input 'uu'" in errs[0] and "did you mean 'u'" in errs[0]
    assert any("input 'u' is not connected" in w for w in warns)


def test_an_unconnected_input_keeps_the_start_value_the_scenario_sets(write_scenario):
    p = write_scenario(GOOD.replace('"s.y -> a.u"', '"s.y -> a.uu"'))
    _, warns = errors(p)
    assert any("input 'u' is not connected; it keeps the FMU's start value (0)" in w for w in warns), warns
    _, warns = errors(write_scenario(GOOD.replace('"s.y -> a.u"', '"s.y -> a.uu"').replace("gain = 2.0 }", "gain = 2.0 }\nstart = { u = 2.5 }")))
    assert any("input 'u' is not connected; it keeps the start value the scenario sets (2.5)" in w for w in warns), warns


def test_parameter_typo(write_scenario):
    errs, _ = errors(write_scenario(GOOD.replace("gain = 2.0", "gian = 2.0")))
    assert any("components.a.parameters.gian" in e and "did you mean 'gain'" in e for e in errs), errs


def test_output_wired_to_output(write_scenario):
    errs, _ = errors(write_scenario(GOOD.replace('"a.y -> b.u"', '"a.y -> b.y"')))
    assert any("connections[1]" in e and "'b.y' is not an input (causality 'output')" in e for e in errs), errs


def test_input_as_source(write_scenario):
    errs, _ = errors(write_scenario(GOOD.replace('"a.y -> b.u"', '"a.u -> b.u"')))
    assert any("'a.u' is not an output (causality 'input')" in e for e in errs), errs


def test_missing_fmu_and_not_an_fmu(write_scenario, tmp_path):
    (tmp_path / "junk.fmu").write_text("not a zip")
    p = write_scenario(GOOD.replace('fmu = "{Copy}"\nparameters', 'fmu = "missing/Nope.fmu"\nparameters').replace(
        '[components.b]\nfmu = "{Copy}"', '[components.b]\nfmu = "junk.fmu"'))
    errs, _ = errors(p)
    assert any("components.a.fmu" in e and "Nope.fmu: FMU file does not exist" in e for e in errs), errs
    assert any("components.b.fmu" in e and "not an FMU" in e for e in errs), errs


def test_missing_builtin_says_build_first(write_scenario, tmp_path):
    p = write_scenario(GOOD.replace('fmu = "{Source}"', 'fmu = "QuadrotorPlant"'))
    errs, _ = errors(p, fmu_dir=tmp_path / "nowhere")
    assert any("built component 'QuadrotorPlant' not found" in e and "uavcosim build" in e for e in errs), errs


def test_wrong_type(write_scenario):
    errs, _ = errors(write_scenario(GOOD.replace("gain = 2.0", 'gain = "two"')))
    assert any("components.a.parameters.gain" in e and "of type Real" in e for e in errs), errs


def test_setting_an_output_is_refused(write_scenario):
    errs, _ = errors(write_scenario(GOOD.replace("gain = 2.0", "y = 2.0")))
    assert any("components.a.parameters.y" in e and "causality 'output'" in e for e in errs), errs


def test_unit_mismatch_declared_by_fmus(write_scenario):
    p = write_scenario(GOOD.replace('[components.a]\nfmu = "{Copy}"', '[components.a]\nfmu = "{CopyNm}"').replace(
        '[components.b]\nfmu = "{Copy}"', '[components.b]\nfmu = "{CopyN}"'))
    errs, _ = errors(p)
    assert any("connections[1]" in e and "unit mismatch" in e and "'N.m'" in e and "'N'" in e for e in errs), errs


def test_units_from_scenario_fill_in_and_conflict(write_scenario):
    p = write_scenario(GOOD + 'units = { u = "N" }\n')  # b.u in N, a.y has none: fine
    assert errors(p)[0] == []
    p = write_scenario(GOOD.replace("parameters = { gain = 2.0 }", 'parameters = { gain = 2.0 }\nunits = { y = "m" }') + 'units = { u = "N" }\n', "u2.toml")
    errs, _ = errors(p)
    assert any("unit mismatch: 'a.y' is in 'm', 'b.u' is in 'N'" in e for e in errs), errs
    p = write_scenario(GOOD.replace('[components.a]\nfmu = "{Copy}"', '[components.a]\nfmu = "{CopyNm}"\nunits = { y = "N" }'), "u3.toml")
    errs, _ = errors(p)
    assert any("components.a.units.y" in e and "declares unit 'N.m'" in e for e in errs), errs


def test_role_names_map_fmu_names(write_scenario):
    p = write_scenario(GOOD.replace('"a.y -> b.u"', '"a.cmd -> b.u"').replace("parameters = { gain = 2.0 }", 'parameters = { k = 2.0 }\nvariables = { cmd = "y", k = "gain" }'))
    errs, _ = errors(p)
    assert errs == []
    p = write_scenario(GOOD.replace("parameters = { gain = 2.0 }", 'variables = { cmd = "yy" }'), "r2.toml")
    errs, _ = errors(p)
    assert any("components.a.variables.cmd" in e and "no variable 'yy'" in e and "did you mean 'y'" in e for e in errs), errs


def test_fault_and_metric_targets(write_scenario):
    p = write_scenario(GOOD + """
[[faults]]
target = "s.y"
type = "gain"
[[faults]]
target = "s.y -> b.u"
type = "bias"
[metrics]
final = ["a.yy"]
[[plots]]
panels = [["b.nope"]]
""")
    errs, _ = errors(p)
    assert any("faults[0].target" in e and "'s.y' is not the input end of any connection" in e for e in errs), errs
    assert any("faults[1].target" in e and "there is no connection 's.y -> b.u'" in e and "driven by 'a.y'" in e for e in errs), errs
    assert any("metrics.final[0]" in e and "did you mean 'y'" in e for e in errs), errs
    assert any("plots[0].panels[0][0]" in e and "'nope'" in e for e in errs), errs


def test_validate_cli_prints_all_problems(write_scenario, capsys):
    p = write_scenario(GOOD.replace('"s.y -> a.u"', '"s.yy -> a.u"').replace("gain = 2.0", "gian = 2.0"))
    rc = main(["validate", str(p)])
    out = capsys.readouterr().out
    assert rc == 2  # bad input, as `run` says it
    assert "did you mean 'y'" in out and "did you mean 'gain'" in out and "2 error(s)" in out


def test_validate_cli_ok_shows_order(write_scenario, capsys):
    rc = main(["validate", str(write_scenario(GOOD))])
    out = capsys.readouterr().out
    assert rc == 0 and "order      a, b, s (gauss-seidel)" in out and "0 error(s)" in out


def test_set_typo_is_reported_against_the_command_line(write_scenario):
    errs, _ = errors(write_scenario(GOOD), overrides=["a.gian=3"])
    assert any(e.startswith("--set a.gian=3: components.a.parameters.gian") and "did you mean 'gain'" in e for e in errs), errs


def test_input_driven_twice_through_a_role_name(write_scenario):
    p = write_scenario(GOOD.replace('"a.y -> b.u"', '"a.y -> b.u", "s.y -> b.inp"').replace(
        '[components.b]\nfmu = "{Copy}"', '[components.b]\nfmu = "{Copy}"\nvariables = { inp = "u" }'))
    errs, _ = errors(p)
    assert any("connections[2]" in e and "already driven" in e for e in errs), errs


def test_validate_several_files(write_scenario, tmp_path, capsys):
    good = write_scenario(GOOD, "good.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("[simulation\n")
    rc = main(["validate", str(good), str(bad)])
    out = capsys.readouterr().out
    assert rc == 2 and f"== {good}" in out and "not valid TOML" in out and "good.toml: 0 error(s)" in out


def test_times_outside_the_run_its_file_sets_are_errors_and_clipped_ones_warnings(write_scenario):
    p = write_scenario(GOOD + """
[[faults]]
target = "b.u"
type = "gain"
start = 0.5
[[metrics.fitness]]
window = [0.05, 0.2]
pairs = { y = ["a.y", "b.y"] }
""")
    errs, warns = errors(p)
    # the fault never acts in the run its own file sets: an error; the window is only clipped: a warning
    assert any("faults[0].start: t = 0.5 s is after the stop time: the fault would never act in the run [0, 0.1] s" in e
               for e in errs), errs
    assert any("metrics.fitness[0]" in w and "is not inside the run [0, 0.1] s: only its part [0.05, 0.1] s" in w for w in warns), warns
    errs, warns = errors(p, stop_time=0.4)  # shortened from outside the file: the same fault is a warning
    assert errs == [] and any("faults[0].start" in w and "(--stop-time sets that bound: a shortened run)" in w for w in warns), warns


DELAYED = GOOD.replace('[components.a]', '''[[faults]]
target = "b.u"
type = "delay"
delay = 0.015
[components.a]''')


def test_fault_delay_is_checked_against_an_overridden_step_as_against_the_files(write_scenario):
    """delay = 0.015 s is 3 steps of 5 ms but 1.5 steps of 10 ms: refused with --step 0.01 exactly
    as with step = 0.01 in the file (it used to pass, and Delay rounded it to 2 steps)."""
    base = write_scenario(DELAYED.replace("step = 0.01", "step = 0.005"), "five.toml")
    assert errors(base)[0] == []
    in_file = write_scenario(DELAYED, "ten.toml")
    want = "faults[0].delay: delay 0.015 s is not an integer multiple of the macro step 0.01 s"
    errs_file, errs_override = errors(in_file)[0], errors(base, step=0.01)[0]
    assert [e.split(": ", 1)[1] for e in errs_file] == [e.split(": ", 1)[1] for e in errs_override] == [want]
    assert main(["validate", str(base), "--step", "0.01", "--no-build"]) == 2


def test_delay_fault_never_rounds_a_delay_to_whole_samples():
    from uavcosim import faults

    with pytest.raises(ValueError, match="not a whole number of samples"):
        faults.make_fault("delay", "d", "b.u", {"delay": 0.015}, sample_dt=0.01)
    assert faults.make_fault("delay", "d", "b.u", {"delay": 0.03}, sample_dt=0.01).n == 3


def test_fault_delay_must_be_whole_samples_of_a_multirate_consumer(write_scenario):
    text = DELAYED.replace("delay = 0.015", "delay = 0.03") + "step = 0.02\n"
    errs = errors(write_scenario(text))[0]
    assert any("faults[0].delay: the consumer 'b' samples every 0.02 s; a delay of 0.03 s is not a multiple of that" in e
               for e in errs), errs
    assert errors(write_scenario(text.replace("delay = 0.03", "delay = 0.04"), "ok.toml"))[0] == []
