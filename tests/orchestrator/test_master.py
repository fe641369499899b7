"""The master on small FMUs whose answers are known exactly."""
import json

import numpy as np
import pytest

from uavcosim.api import load_scenario
from uavcosim.engine import Execution, init_order, stepping_order, time_at
from uavcosim.errors import InputError
from uavcosim.system import load_system

CHAIN = """
connections = ["s.y -> a.u", "a.y -> b.u"]
[simulation]
stop_time = 0.05
step = 0.01
coupling = "{coupling}"
[components.s]
fmu = "{Source}"
parameters = {{ y0 = 10.0 }}
[components.a]
fmu = "{Copy}"
[components.b]
fmu = "{Copy}"
"""


def run(path, out=None, **kw):
    sc = load_scenario(path)
    return Execution(load_system(sc), out, **kw).run()


def scen(write_scenario, text, **fmt):
    return write_scenario(text.replace("{coupling}", fmt.get("coupling", "gauss-seidel")).replace("{{", "{").replace("}}", "}"))


def test_gauss_seidel_chain_has_no_delay(write_scenario):
    r = run(scen(write_scenario, CHAIN))
    assert r.status == "complete", r.message
    assert list(r.column("s.y")) == [10, 11, 12, 13, 14, 15]
    assert list(r.column("a.y"))[:5] == [10, 11, 12, 13, 14]
    assert list(r.column("b.y"))[:5] == [10, 11, 12, 13, 14]
    assert r.delayed == []
    assert r.order.index("a") < r.order.index("b")


def test_jacobi_chain_one_step_per_feedthrough_stage(write_scenario):
    r = run(scen(write_scenario, CHAIN, coupling="jacobi"))
    assert r.status == "complete", r.message
    # a reads the non-feedthrough source at t_k (no delay); b reads a's previous output
    assert list(r.column("a.y"))[:5] == [10, 11, 12, 13, 14]
    assert list(r.column("b.y"))[:5] == [10, 10, 11, 12, 13]
    assert r.delayed == ["a.y -> b.u"]


def test_integrator_chain_exact_sequences(write_scenario):
    text = """
    connections = ["s.y -> a.u", "a.y -> i.u"]
    [simulation]
    stop_time = 0.4
    step = 0.1
    coupling = "COUPLING"
    [components.s]
    fmu = "{Source}"
    [components.a]
    fmu = "{Copy}"
    [components.i]
    fmu = "{Integrator}"
    """
    gs = run(write_scenario(text.replace("COUPLING", "gauss-seidel"), "gs.toml"))
    ja = run(write_scenario(text.replace("COUPLING", "jacobi"), "ja.toml"))
    # s.y = k; x_{k+1} = x_k + h*u_k with u_k = k (GS) or k-1 held at 0 (Jacobi)
    assert gs.column("i.x") == pytest.approx([0.0, 0.0, 0.1, 0.3, 0.6])
    assert ja.column("i.x") == pytest.approx([0.0, 0.0, 0.0, 0.1, 0.3])


def test_algebraic_loop_is_broken_with_warning(write_scenario):
    p = write_scenario("""
    connections = ["a.y -> b.u", "b.y -> a.u"]
    [simulation]
    stop_time = 0.03
    step = 0.01
    [components.a]
    fmu = "{Copy}"
    parameters = { gain = 2.0 }
    [components.b]
    fmu = "{Copy}"
    start = { u = 1.0 }
    """)
    r = run(p)
    assert r.status == "complete"
    assert r.delayed == ["a.y -> b.u"]
    assert any("a.y -> b.u" in w and "one macro step of delay" in w for w in r.warnings)
    assert any("algebraic loop at initialisation" in w for w in r.warnings)
    # init: b first (its input keeps the start value 1), then a gets b.y = 1: a.y = 2.
    # each step b reads a's previous output (the delayed edge), a reads b's fresh one
    assert r.init_order == ["b", "a"] and r.order == ["b", "a"]
    assert list(r.column("b.y"))[:3] == [2.0, 4.0, 8.0]
    assert list(r.column("a.y"))[:3] == [4.0, 8.0, 16.0]


def test_quadrotor_like_loop_order():
    names = ["traj", "pd", "att", "plant"]
    ft = {"traj": False, "pd": True, "att": True, "plant": False}
    conns = [("traj", "pd"), ("plant", "pd"), ("pd", "att"), ("plant", "att"), ("att", "plant")]
    gs = [(p, c, ft[p], f"{p}->{c}", i) for i, (p, c) in enumerate(conns)]
    order, delayed = stepping_order(names, gs)
    assert order == ["pd", "att", "traj", "plant"]
    assert delayed == []
    ini, loops = init_order(names, [(p, c, ft[c], f"{p}->{c}", i) for i, (p, c) in enumerate(conns)])
    assert ini.index("traj") < ini.index("pd") and ini.index("plant") < ini.index("pd") < ini.index("att")
    assert loops == []


def test_explicit_order_reports_delay():
    gs = [("a", "b", True, "a.y -> b.u", 0)]
    order, delayed = stepping_order(["a", "b"], gs, ["b", "a"])
    assert order == ["b", "a"] and [e.label for e in delayed] == ["a.y -> b.u"]


def test_start_values_before_init_and_output_propagation(write_scenario):
    p = write_scenario("""
    connections = ["s.y -> a.u", "a.y -> i.u"]
    [simulation]
    stop_time = 0.02
    step = 0.01
    [components.s]
    fmu = "{Source}"
    parameters = { y0 = 5.0 }
    [components.a]
    fmu = "{Copy}"
    parameters = { gain = 3.0 }
    [components.i]
    fmu = "{Integrator}"
    parameters = { x0 = 2.0 }
    [record]
    add = ["i.u"]
    """)
    r = run(p)
    assert r.init_order == ["s", "a", "i"]
    assert r.column("a.init_u")[0] == 5.0  # s's initial output reached a before a left initialisation
    assert r.column("a.y")[0] == 15.0
    assert r.column("i.x")[0] == 2.0
    assert r.column("i.u")[0] == 15.0


def test_multirate_component_holds_inputs(write_scenario):
    p = write_scenario("""
    connections = ["s.y -> a.u"]
    [simulation]
    stop_time = 0.04
    step = 0.005
    [components.s]
    fmu = "{Source}"
    [components.a]
    fmu = "{Copy}"
    step = 0.01
    """)
    r = run(p)
    assert r.status == "complete"
    assert list(r.column("s.y")[:8]) == [0, 1, 2, 3, 4, 5, 6, 7]
    assert list(r.column("a.y")[:8]) == [0, 0, 2, 2, 4, 4, 6, 6]
    assert list(r.column("a.calls")[:8]) == [1, 1, 2, 2, 3, 3, 4, 4]
    # its communication points are t_k = k h (k even) and 0.04 at the end; each step lands on the next
    # exactly: h = 0.01 where t + 0.01 does, else the exact difference (engine/algorithm.py)
    t = [0.005 * k for k in range(0, 8, 2)] + [0.04]
    hs = list(r.column("a.h_seen")[1::2])
    assert [a + h for a, h in zip(t, hs)] == t[1:]
    assert all(h == 0.01 for a, b, h in zip(t, t[1:], hs) if a + 0.01 == b) and max(abs(h - 0.01) for h in hs) < 1e-15


def test_step_not_a_multiple_is_refused(write_scenario):
    p = write_scenario("""
    [simulation]
    stop_time = 0.07
    step = 0.005
    [components.a]
    fmu = "{Copy}"
    step = 0.007
    """)
    with pytest.raises(InputError, match=r"components\.a\.step.*0\.007 s is not an integer multiple of the macro step 0\.005 s"):
        load_scenario(p)


def test_fixed_step_fmu_refused_unless_called_with_its_step(write_scenario):
    text = """
    [simulation]
    stop_time = 0.1
    step = 0.005
    [components.f]
    fmu = "{FixedStep}"
    """
    sc = load_scenario(write_scenario(text))
    with pytest.raises(InputError, match=r'canHandleVariableCommunicationStepSize="false" and step size 0\.01 s, but it would be called with 0\.005 s'):
        load_system(sc)
    sc = load_scenario(write_scenario(text + "use_default_step = true\n", "ok.toml"))
    system = load_system(sc)
    assert system.components["f"].ratio == 2


def test_time_grid_is_computed_from_the_integer_index(write_scenario):
    assert time_at(0.0, 1e-4, 10**6) == 100.0
    acc = 0.0
    for _ in range(10**6):
        acc += 1e-4
    assert acc != 100.0  # what accumulating would have given
    p = write_scenario("""
    [simulation]
    start_time = 1.0
    stop_time = 1.2
    step = 0.0001
    [components.s]
    fmu = "{Source}"
    """)
    r = run(p)
    seen = r.column("s.t_seen")[1:]
    expect = np.array([1.0 + k * 1e-4 for k in range(2000)])
    assert np.array_equal(seen, expect)
    assert r.column("time")[-1] == 1.0 + 2000 * 1e-4


FAULT_BASE = """
connections = ["s.y -> a.u", "a.y -> b.u"]
[simulation]
stop_time = 0.1
step = 0.01
[components.s]
fmu = "{Source}"
parameters = { y0 = 1.0 }
[components.a]
fmu = "{Copy}"
[components.b]
fmu = "{Copy}"
"""


def test_gain_fault_scales_exactly_and_keeps_clean_column(write_scenario, tmp_path):
    p = write_scenario(FAULT_BASE + """
    [[faults]]
    target = "a.y -> b.u"
    type = "gain"
    k = 0.1
    start = 0.03
    """)
    r = run(p, tmp_path / "out")
    clean, faulted = r.column("a.y"), r.column("b.u")
    assert list(faulted[:3]) == list(clean[:3])
    assert list(faulted[3:-1]) == [0.1 * x for x in clean[3:-1]]
    log = (tmp_path / "out" / "fault_events.csv").read_text().splitlines()
    assert log[0] == "time,fault,target,type,active,params"
    assert log[1].startswith("0.03,gain@a.y -> b.u,b.u,gain,true,k=0.1")


def test_noise_repeats_run_to_run(write_scenario):
    p = write_scenario(FAULT_BASE + """
    [[faults]]
    target = "b.u"
    type = "noise"
    sigma = 0.3
    seed = 7
    """)
    a, b = run(p), run(p)
    assert np.array_equal(a.column("b.u"), b.column("b.u"))
    assert not np.array_equal(a.column("b.u"), a.column("a.y"))


def test_delay_shifts_by_exactly_n_steps(write_scenario):
    p = write_scenario(FAULT_BASE + """
    [[faults]]
    target = "b.u"
    type = "delay"
    steps = 3
    """)
    r = run(p)
    clean, faulted = r.column("a.y")[:-1], r.column("b.u")[:-1]
    assert list(faulted[3:]) == list(clean[:-3])


def test_stuck_and_schedule(write_scenario):
    p = write_scenario(FAULT_BASE + """
    [[faults]]
    name = "stuck_b"
    target = "b.u"
    type = "stuck"
    start = 0.02
    end = 0.05
    [[faults]]
    name = "sched"
    target = "b.u"
    type = "bias"
    events = [{ t = 0.06, b = 100.0 }, { t = 0.08, b = 200.0 }, { t = 0.09, active = false }]
    """)
    r = run(p)
    u = list(r.column("b.u"))
    assert u[:10] == [1, 2, 3, 3, 3, 6, 107, 108, 209, 10]
    names = [e["fault"] for e in r.fault_events]
    assert names.count("sched") == 3 and names.count("stuck_b") == 2


def test_failure_keeps_rows_and_marks_failed(write_scenario, tmp_path):
    from uavcosim.api import RunOptions, run_scenario

    p = write_scenario(FAULT_BASE.replace("[components.b]", "[components.b]\nparameters = { fail_at = 0.05 }"))
    out = tmp_path / "fail"
    res = run_scenario(p, out, RunOptions(plots=False)).execution
    assert res.status == "failed"
    assert "component 'b'" in res.message and "t = 0.05" in res.message and "deliberate failure" in res.message
    lines = (out / "results.csv").read_text().splitlines()
    assert lines[0].startswith("time,")
    assert [float(line.split(",")[0]) for line in lines[1:]] == [0.0, 0.01, 0.02, 0.03, 0.04]
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed" and "deliberate failure" in m["message"]
    assert (out / "INCOMPLETE").exists()


def test_divergence_stops_the_run(write_scenario, tmp_path):
    from uavcosim.api import RunOptions, run_scenario

    p = write_scenario(FAULT_BASE.replace("step = 0.01", "step = 0.01\ndivergence_bound = 4.5"))
    run = run_scenario(p, tmp_path / "div", RunOptions(plots=False))
    res, data = run.execution, run.metrics
    assert res.status == "diverged"
    assert "'s.y' = 5.0 at t = 0.04" in res.message
    assert data["status"] == "diverged"
    assert len(res.data) == 5


def test_complete_run_writes_everything(write_scenario, tmp_path):
    from uavcosim.api import RunOptions, run_scenario
    from uavcosim.results import read_results

    p = write_scenario(FAULT_BASE + """
    [record]
    variables = ["a.y"]
    interval = 0.02
    [[metrics.fitness]]
    pairs = { ab = ["a.y", "b.y"] }
    [metrics]
    final = ["s.y"]
    [[plots]]
    title = "signals"
    panels = [["a.y", "b.y"]]
    true_values = { "a.y" = 3.0 }
    """)
    out = tmp_path / "ok"
    run = run_scenario(p, out, RunOptions(profile=True))
    res = run.execution
    assert res.status == "complete" and run.metrics["status"] == "complete"
    cols, arr = read_results(out / "results.csv")
    assert cols == ["time", "a.y", "b.y", "s.y"]
    assert list(arr[:, 0]) == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08, 0.1])
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "complete" and m["metrics"]["fitness"]["ab"] == 100.0
    assert m["metrics"]["final"]["s.y"] == 11.0
    assert (out / "signals.png").stat().st_size > 1000
    assert not (out / "INCOMPLETE").exists()
    prof = m["profile"]
    assert prof["steps"] == 10 and prof["fmu_s"] > 0 and set(prof["components"]) == {"s", "a", "b"}


def test_multirate_state_component_outputs_appear_at_its_next_point(write_scenario):
    p = write_scenario("""
    connections = ["s.y -> i.u"]
    [simulation]
    stop_time = 0.03
    step = 0.005
    [components.s]
    fmu = "{Source}"
    parameters = { y0 = 100.0 }
    [components.i]
    fmu = "{Integrator}"
    step = 0.01
    """)
    r = run(p)
    # i steps at k = 0, 2, 4 with u = s.y(t_k) = 100, 102, 104 and h = 0.01; x(t_2) = 1.0, x(t_4) = 2.02
    assert r.column("i.x") == pytest.approx([0.0, 0.0, 1.0, 1.0, 2.02, 2.02, 3.06])


def test_role_names_in_connections_and_columns(write_scenario):
    p = write_scenario("""
    connections = ["s.out -> a.cmd_in", "a.cmd -> b.u"]
    [simulation]
    stop_time = 0.02
    step = 0.01
    [components.s]
    fmu = "{Source}"
    variables = { out = "y" }
    [components.a]
    fmu = "{Copy}"
    variables = { cmd_in = "u", cmd = "y", k = "gain" }
    parameters = { k = 2.0 }
    [components.b]
    fmu = "{Copy}"
    [[faults]]
    target = "b.u"
    type = "bias"
    b = 1.0
    """)
    r = run(p)
    assert "s.out" in r.columns and "a.cmd" in r.columns and "s.y" not in r.columns
    assert list(r.column("a.cmd")[:2]) == [0.0, 2.0]
    assert list(r.column("b.u")[:2]) == [1.0, 3.0]


def test_interrupt_keeps_rows_and_reraises(write_scenario, tmp_path):
    from uavcosim.api import RunOptions, run_scenario

    def progress(k, n):
        if k >= 5:
            raise KeyboardInterrupt

    p = write_scenario(FAULT_BASE.replace("stop_time = 0.1", "stop_time = 2.0"))
    out = tmp_path / "int"
    with pytest.raises(KeyboardInterrupt):
        run_scenario(p, out, RunOptions(plots=False, progress=progress))
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"
    assert (out / "INCOMPLETE").exists()
    assert len((out / "results.csv").read_text().splitlines()) >= 1 + 5


def test_feedthrough_override_and_explicit_order(write_scenario):
    text = CHAIN.replace("{coupling}", "gauss-seidel").replace("{{", "{").replace("}}", "}")
    # a declared non-feedthrough: b reads a's output as it stood at t_k (computed in step k-1)
    r = run(write_scenario(text.replace('[components.a]\nfmu = "{Copy}"', '[components.a]\nfmu = "{Copy}"\nfeedthrough = false'), "ft.toml"))
    assert list(r.column("b.y"))[:5] == [10, 10, 11, 12, 13]
    # explicit order stepping b before a: the a -> b connection carries one step of delay
    r = run(write_scenario(text.replace("step = 0.01\n", 'step = 0.01\norder = ["s", "b", "a"]\n'), "ord.toml"))
    assert r.order == ["s", "b", "a"] and r.delayed == ["a.y -> b.u"]
    assert list(r.column("b.y"))[:5] == [10, 10, 11, 12, 13]
    assert any("explicit order" in w for w in r.warnings)


def test_integer_and_boolean_connections(write_scenario):
    p = write_scenario("""
    connections = ["a.n -> b.m", "a.odd -> b.flag"]
    [simulation]
    stop_time = 0.04
    step = 0.01
    [components.a]
    fmu = "{IntBool}"
    [components.b]
    fmu = "{IntBool}"
    [record]
    add = ["b.m", "b.flag"]
    """)
    r = run(p)
    assert r.status == "complete", r.message
    assert list(r.column("a.n")) == [1, 2, 3, 4, 4]
    assert list(r.column("a.odd")) == [1, 0, 1, 0, 0]
    assert list(r.column("b.m"))[:4] == [1, 2, 3, 4]
    assert list(r.column("b.echo"))[:4] == [11.0, 2.0, 13.0, 4.0]


def test_a_million_steps_of_0_1_ms_hit_the_grid_exactly(write_scenario):
    p = write_scenario("""
    [simulation]
    stop_time = 100.0
    step = 0.0001
    [components.s]
    fmu = "{Source}"
    [record]
    interval = 0.1
    """)
    r = run(p)
    assert r.status == "complete" and r.steps_done == 10**6
    t, seen, y = r.column("time"), r.column("s.t_seen"), r.column("s.y")
    ks = np.arange(0, 10**6 + 1, 1000)
    assert np.array_equal(t, ks * 1e-4) and t[-1] == 100.0
    # the FMU was called at exactly t_k = k*h (row k holds the time of the step before it)
    assert np.array_equal(seen[1:], (ks[1:] - 1) * 1e-4)
    assert y[-1] == 10**6


def test_multirate_component_must_fit_the_run(write_scenario):
    p = write_scenario("""
    [simulation]
    stop_time = 0.025
    step = 0.005
    [components.a]
    fmu = "{Copy}"
    step = 0.01
    """)
    with pytest.raises(InputError, match=r"components\.a\.step.*not a whole number of this component's 0\.01 s steps"):
        load_system(load_scenario(p))


def test_fmu_warnings_are_reported_after_the_run(write_scenario):
    p = write_scenario(FAULT_BASE.replace("[components.b]", "[components.b]\nparameters = { warn_above = 8.5 }"))
    r = run(p)
    assert r.status == "complete"
    assert any("component 'b'" in w and "warning message(s) logged" in w and "above 8.5" in w for w in r.warnings), r.warnings


@pytest.fixture
def b_do_step_warns(monkeypatch):
    """Component 'b' answers every fmi2DoStep with fmi2Warning (status 1) after doing the step."""
    from uavcosim.fmi import instance

    init = instance.Instance.__init__

    def patched(self, cm, logging_on=True):
        init(self, cm, logging_on)
        if self.name == "b":
            real = self.bare_do_step
            self.bare_do_step = lambda *args: real(*args) or 1

    monkeypatch.setattr(instance.Instance, "__init__", patched)


def test_profiling_counts_fmi_warnings_like_the_normal_loop(write_scenario, b_do_step_warns):
    p = write_scenario(FAULT_BASE)
    plain, profiled = run(p), run(p, profile=True)
    expected = "component 'b': 10 FMI call(s) returned fmi2Warning"
    assert plain.status == profiled.status == "complete"
    assert any(w.startswith(expected) for w in plain.warnings), plain.warnings
    assert any(w.startswith(expected) for w in profiled.warnings), profiled.warnings
    assert np.array_equal(plain.data, profiled.data)
    assert profiled.profile["components"]["b"]["calls"] == 10


@pytest.mark.parametrize("background", [True, False])
def test_unwritable_results_csv_fails_the_run(write_scenario, tmp_path, background):
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)  # a directory where the file should go: cannot be opened
    r = run(write_scenario(FAULT_BASE), out, background_writer=background)
    assert r.status == "failed", r.message
    assert "results.csv: the results could not be written" in r.message
    # the file is opened before the first step, so the run stops there; the forked writer too:
    # start() waits until the child has the file open (not, by how fast the child is scheduled,
    # failing at some later block or only at close, with the rows handed to a dead writer)
    assert len(r.data) == 0 and r.steps_done == 0
