"""Through the command line: FlightSafety ends a run as `terminated` (exit 0), not as a failure.

The paper's NAS loop flies through the MotorMixer (with the paper plant's l, d, k_f) while
FlightSafety watches the plant with a geofence of 5 cm and the x move started at 0.5 s: the
geofence trips during the move, the run ends `terminated` at that step with every row up to it,
and the FMU's warning line names the flag, the value, the bound and the time.
"""
import csv
import json

from _e2e import ROOT, uavcosim

PAPER_LOOP = [  # scenarios/paper/base.toml's connections, with the mixer between controllers and plant
    "trajectory.x_ref -> position.x_ref", "trajectory.y_ref -> position.y_ref", "trajectory.z_ref -> position.z_ref",
    "trajectory.vx_ref -> position.vx_ref", "trajectory.vy_ref -> position.vy_ref", "trajectory.vz_ref -> position.vz_ref",
    "trajectory.ax_ref -> position.ax_ref", "trajectory.ay_ref -> position.ay_ref", "trajectory.az_ref -> position.az_ref",
    "trajectory.psi_ref -> position.psi_cmd",
    *(f"plant.{v} -> position.{v}" for v in ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi")),
    "position.phi_ref -> attitude.phi_ref", "position.theta_ref -> attitude.theta_ref", "position.psi_ref -> attitude.psi_ref",
    *(f"plant.{v} -> attitude.{v}" for v in ("phi", "theta", "psi", "p", "q", "r", "Omega")),
    "position.thrust -> mixer.thrust", *(f"attitude.tau_{a} -> mixer.tau_{a}" for a in "pqr"),
    "mixer.thrust_out -> plant.thrust", *(f"mixer.tau_{a}_out -> plant.tau_{a}" for a in "pqr"),
    *(f"plant.{v} -> safety.{v}" for v in ("x", "y", "vx", "vy", "vz")),
    "plant.z -> safety.z_true", "plant.vx -> safety.flow_vx", "plant.vy -> safety.flow_vy",
    "safety.motor_enable -> mixer.motor_enable",
]

SCENARIO = f'''extends = "{ROOT / "scenarios" / "paper" / "nas_nominal.toml"}"
name = "crash_geofence"
connections = {json.dumps(PAPER_LOOP)}

[simulation]
stop_time = 3.0

[components.trajectory]
parameters = {{ x_move_start = 0.5 }}

[components.mixer]
fmu = "MotorMixer"
parameters = {{ l = 0.0624, d = 0.0024, k_f = 1.0 }}

[components.safety]
fmu = "FlightSafety"
parameters = {{ x_max = 0.05 }}

[metrics]
final = ["plant.x"]
'''


def test_a_geofence_crash_ends_the_run_terminated_with_the_rows_up_to_it(tmp_path):
    scenario = tmp_path / "crash_geofence.toml"
    scenario.write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    proc = uavcosim("run", scenario, "--out", out, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "terminated", metrics["message"]
    assert "component 'safety' (FlightSafety.fmu) ended the simulation at t = " in metrics["message"]
    assert "crash flag 1 (geofence): |x| = " in metrics["message"]  # the FMU's own line, quoted (fmi/fmu_log.py)
    t_crash = metrics["simulated_time_s"]
    assert 0.5 < t_crash < 3.0  # during the x move, before the stop time
    (line,) = [w for w in metrics["warnings"] if "crash flag" in w]
    assert "crash flag 1 (geofence): |x| = " in line and f"> x_max = 0.05 m at t = {t_crash:.9g} s" in line
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [round(float(r["time"]) / 0.005) for r in rows] == list(range(round(t_crash / 0.005) + 1))
    xs = [float(r["plant.x"]) for r in rows]
    assert abs(xs[-1]) > 0.05 and all(abs(x) <= 0.05 for x in xs[:-1])  # tripped at the first sample beyond
    # the last row holds the raised flag (the outputs FlightSafety computed at the tripping step), the others none
    assert [float(r["safety.crash_flag"]) for r in rows[-2:]] == [0.0, 1.0]
    assert [float(r["safety.motor_enable"]) for r in rows[-2:]] == [1.0, 0.0]
    assert all(float(r["safety.crash_flag"]) == 0.0 for r in rows[:-1])
    assert not (out / "INCOMPLETE").exists()
