"""Each FMU runs its own bundled code, in one process with any other FMUs and builds, and keeps
running when another FMU's extraction folder is deleted (as fmpy.simulate_fmu does)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

from uavcosim_fmus import build

# Runs in a fresh interpreter: the test session has already imported uavcosim_fmus and pythonfmu.
SCRIPT = textwrap.dedent("""
    import json, sys
    import fmpy
    built, modified = json.loads(sys.argv[1]), sys.argv[2]
    for ident, path in built.items():  # every FMU in turn; each run deletes its extraction folder
        fmpy.simulate_fmu(path, stop_time=0.1, output_interval=0.005)

    def thrust(path):
        return float(fmpy.simulate_fmu(path, stop_time=0.05, output_interval=0.005, output=["thrust"])["thrust"][-1])

    print(json.dumps({"original": thrust(built["PositionPD"]), "modified": thrust(modified),
                      "original again": thrust(built["PositionPD"]),
                      "shared": sorted(m for m in sys.modules if m.split(".")[0] in ("uavcosim_fmus", "pythonfmu"))}))
""")


def test_every_fmu_then_a_modified_build_each_run_their_own_code(built_fmus, modified_pd_fmu):
    original, modified = (build.read_build_info(p)["package"] for p in (built_fmus["PositionPD"], modified_pd_fmu))
    assert original != modified  # same model identifier, different build -> different package
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps({k: str(v) for k, v in built_fmus.items()}),
                           str(modified_pd_fmu)], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.splitlines()[-1])
    hover = 0.063 * 9.8  # m g: PositionPD's thrust with every input at 0
    assert abs(got["original"] - hover) < 1e-12 and abs(got["original again"] - hover) < 1e-12, got
    assert abs(got["modified"] - (hover + 0.001)) < 1e-12, got
    assert got["shared"] == [], got  # nothing under a name another FMU could own


# Also in a fresh interpreter: the original, an in-place edited copy and a rebuilt one, in both orders.
EDITED_SCRIPT = textwrap.dedent("""
    import json, sys
    import fmpy
    paths = json.loads(sys.argv[1])

    def thrust(which):
        messages = []
        def logger(_env, _instance, _status, _category, message):
            messages.append(message.decode())
        try:
            result = fmpy.simulate_fmu(paths[which], stop_time=0.05, output_interval=0.005, output=["thrust"],
                                       debug_logging=True, logger=logger)
        except Exception as exc:
            return {"refused": f"{type(exc).__name__}: {exc}", "log": "\\n".join(messages)}
        return {"thrust": float(result["thrust"][-1])}

    print(json.dumps([[which, thrust(which)] for which in sys.argv[2:]]))
""")


def _edited_copy(fmu, dest):
    """PositionPD unzipped, its bundled components/position_pd.py changed (thrust + 2 mN), zipped again."""
    import zipfile

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename.endswith("/components/position_pd.py"):
                data += (b"\n_compute = PositionPD.compute_outputs\n"
                         b"PositionPD.compute_outputs = lambda self: (_compute(self), "
                         b"setattr(self, 'thrust', self.thrust + 0.002))[0]\n")
            dst.writestr(item, data)
    return dest


def _run_in_one_process(paths: dict, *order: str) -> list:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([sys.executable, "-c", EDITED_SCRIPT, json.dumps({k: str(v) for k, v in paths.items()}),
                           *order], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[-1])


def test_an_fmu_edited_in_place_is_refused_by_name_and_never_runs_another_fmus_code(
        built_fmus, modified_pd_fmu, tmp_path):
    hover = 0.063 * 9.8  # m g: PositionPD's thrust with every input at 0
    paths = {"original": built_fmus["PositionPD"], "edited": _edited_copy(built_fmus["PositionPD"], tmp_path / "e.fmu"),
             "rebuilt": modified_pd_fmu}
    for order in (("original", "edited", "original", "rebuilt"), ("edited", "original", "rebuilt", "edited")):
        got = _run_in_one_process(paths, *order)
        for which, result in got:
            if which == "edited":
                assert "refused" in result, got  # never the original's thrust
                assert "PositionPD: the bundled code uavcosim_PositionPD_" in result["log"], result
                assert "components/position_pd.py (changed)" in result["log"], result
                assert "Rebuild it" in result["log"], result
            else:
                expected = hover + (0.001 if which == "rebuilt" else 0.0)
                assert abs(result["thrust"] - expected) < 1e-12, (order, got)


def test_the_build_rebuilds_an_fmu_edited_in_place(built_fmus, tmp_path):
    """`uavcosim build` does not take an edited FMU for up to date: it rebuilds it."""
    out = tmp_path / "fmus"
    out.mkdir()
    _edited_copy(built_fmus["PositionPD"], out / "PositionPD.fmu")
    info = build.read_build_info(out / "PositionPD.fmu")
    assert build.edited_files(out / "PositionPD.fmu", info) == ["components/position_pd.py"]
    (result,) = build.build_components({"PositionPD": build.COMPONENTS["PositionPD"]}, out)
    assert result.status == "built", result
    assert build.edited_files(out / "PositionPD.fmu", build.read_build_info(out / "PositionPD.fmu")) == []
