"""Multi-rate on the real system: a 10 ms position controller in the 5 ms loop; a 7.5 ms one refused."""
import numpy as np
from _e2e import ROOT, uavcosim

from uavcosim.results import read_results

SCENARIO = ROOT / "scenarios" / "examples" / "nas_nominal_pd_10ms.toml"


def test_a_10ms_controller_runs_every_second_macro_step_with_held_outputs(tmp_path):
    proc = uavcosim("run", SCENARIO, "--out", tmp_path, "--stop-time", 12.0, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    columns, data = read_results(tmp_path / "results.csv")
    col = {c: i for i, c in enumerate(columns)}
    thrust, p = data[:-1, col["position.thrust"]], data[:-1, col["plant.p"]]
    # the PD's command changes only at even steps (t = 0, 10 ms, 20 ms, ...) and is held in between
    assert np.array_equal(thrust[1::2], thrust[0::2][: len(thrust[1::2])])
    assert np.count_nonzero(np.diff(thrust[0::2])) > 0.9 * len(thrust[0::2])
    # the plant and the attitude loop still move every 5 ms step
    assert np.count_nonzero(np.diff(p)) > 0.9 * len(p)
    # and the loop still flies: z reaches its 1 m reference
    assert abs(data[-1, col["plant.z"]] - 1.0) < 0.01


def test_a_step_that_does_not_divide_the_macro_step_is_refused(tmp_path):
    bad = tmp_path / "pd_7p5ms.toml"
    bad.write_text(f'extends = "{SCENARIO.as_posix()}"\n\n[components.position]\nstep = 0.0075\n')
    for command, code in (("validate", 2), ("run", 2)):  # bad input, for both
        args = (command, bad) if command == "validate" else (command, bad, "--out", tmp_path / "out")
        proc = uavcosim(*args)
        text = proc.stderr + proc.stdout
        assert proc.returncode == code, text
        assert "components.position.step" in text and "0.0075" in text and "multiple of the macro step 0.005" in text
        assert "Traceback" not in text
