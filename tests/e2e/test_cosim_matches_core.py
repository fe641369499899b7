"""The orchestrated FMUs and the same equations called directly in one loop agree exactly.

The oracle is uavcosim_fmus.core.reference_loop: the core functions in the Gauss-Seidel order the
master derives, with the torque effectiveness applied as the orchestrator's gain fault does. Any
difference would mean the FMI layer (wiring, ordering, holding, initialisation, fault timing)
changes the system, so the tolerance is numerical precision, not a physical one. (Not bit-for-bit:
the trajectory FMU evaluates at t_k + h, the loop at (k + 1) h; measured worst relative difference
~1.4e-12 of the signal's range (plant.r, which stays tiny) over 22 s.) The last row is left out for controller outputs: no step is taken at t_stop, so
that row holds their value from the step before (docs/scenario-format.md, "What row k holds").
"""
import numpy as np
import pytest
from _e2e import ROOT, uavcosim

from uavcosim.results import read_results
from uavcosim_fmus.core import params
from uavcosim_fmus.core.reference_loop import LoopConfig, run

CASES = {  # scenario -> (scheme, effectiveness schedule)
    "nas_nominal": ("nas", ()),
    "cas_multifault": ("cas", ((2.0, 0.7), (5.0, 0.4), (8.0, 0.1))),
}
SIGNALS = {"x": "plant.x", "y": "plant.y", "z": "plant.z", "phi": "plant.phi", "theta": "plant.theta", "psi": "plant.psi",
           "p": "plant.p", "q": "plant.q", "r": "plant.r", "tau_p": "attitude.tau_p", "tau_r": "attitude.tau_r",
           "k_r_hat": "attitude.k_r_hat", "delta_eff": "attitude.delta_eff", "Omega": "plant.Omega"}


@pytest.mark.parametrize("name", sorted(CASES))
def test_orchestrated_loop_equals_direct_core_loop(tmp_path, name):
    scheme, effectiveness = CASES[name]
    stop = 22.0  # covers the z and x moves, the faults and the start of the y move
    proc = uavcosim("run", ROOT / "scenarios" / "paper" / f"{name}.toml", "--out", tmp_path, "--stop-time", stop, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    columns, data = read_results(tmp_path / "results.csv")
    col = {c: i for i, c in enumerate(columns)}

    ref = run(LoopConfig(vehicle=params.vehicle("paper"), gains=params.gains("gs_5ms"), scheme=scheme,
                         stop_time=stop, effectiveness=effectiveness))
    assert len(ref["t"]) == data.shape[0]
    np.testing.assert_array_equal(data[:, col["time"]], np.array(ref["t"]))
    for ours, theirs in SIGNALS.items():
        rows = slice(None) if theirs.startswith("plant.") else slice(0, -1)
        a, b = data[rows, col[theirs]], np.array(ref[ours])[rows]
        scale = max(1e-12, float(np.max(np.abs(b))))
        assert np.max(np.abs(a - b)) <= 1e-11 * scale, f"{theirs} differs from the core loop by {np.max(np.abs(a - b))!r}"
