"""The physically consistent Mambo (I_R = 1.0209e-7, k_f = 4.72e-8) flies with the scaled gain."""
import json

from _e2e import ROOT, uavcosim


def test_consistent_mambo_flies_and_identifies_drag_and_disturbance_but_not_I_R(tmp_path):
    proc = uavcosim("run", ROOT / "scenarios" / "examples" / "nas_nominal_mambo.toml", "--out", tmp_path, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())["metrics"]
    # measured: settled position error 2.9 mm; k_r_eff -2.4 %, delta_eff -0.5 %; I_R_eff -1.5e-7 (true 1.0e-7)
    assert max(w["max"] for a in "xyz" for w in m["position_settled"][a]["windows"]) < 0.01
    assert abs(m["final"]["attitude.k_r_eff"] / 0.02 - 1) < 0.05
    assert abs(m["final"]["attitude.delta_eff"] / 0.2 - 1) < 0.02
    assert abs(m["final"]["attitude.I_R_eff"]) < 1e-6  # bounded, at the scale of I_R: not identified
