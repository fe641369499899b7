"""The bad-input corpus: one table of inputs a user gets wrong (scenario files, command lines, FMU
files, physical parameters, faults in the middle of a run), each with the exit code it must end
with and a word its message must contain. Every case runs in-process through
``uavcosim.cli.main`` (fast), and none may end in a traceback.

A case is ``(id, argv, exit code, word)``; ``argv`` may use ``{S}`` (the case's scenario file,
written from ``SCENARIOS[id]``), ``{T}`` (a temporary folder), ``{FILE}`` (an existing plain
file), ``{FMUS}`` (our built FMUs), ``{<name>}`` (a test FMU or a broken Misbehaver variant).
"""
from __future__ import annotations

import textwrap
import traceback
import zipfile
from pathlib import Path

import pytest

from uavcosim.cli import main

REPO = Path(__file__).resolve().parents[2]

SMALL = """
connections = ["s.y -> a.u"]
[simulation]
stop_time = 0.1
step = 0.01
[components.s]
fmu = "{Source}"
[components.a]
fmu = "{Copy}"
"""

MISB = """
[simulation]
stop_time = 0.1
step = 0.005
[components.m]
fmu = "{%s}"
parameters = { mode = %d, at = 0.05 }
"""

OURS = f"""
extends = "{REPO / 'scenarios/paper/nas_nominal.toml'}"
[simulation]
stop_time = 0.05
"""


def small(extra: str = "", head: str = "") -> str:
    return head + SMALL + textwrap.dedent(extra)


SCENARIOS: dict[str, str | bytes] = {
    # --- the scenario file
    "no-stop-time": small().replace("stop_time = 0.1\n", ""),
    "stop-before-start": small().replace("stop_time = 0.1", "stop_time = -1.0"),
    "step-zero": small().replace("step = 0.01", "step = 0.0"),
    "step-string": small().replace("step = 0.01", 'step = "fast"'),
    "stop-not-multiple": small().replace("stop_time = 0.1", "stop_time = 0.105"),
    "stop-inf": small().replace("stop_time = 0.1", "stop_time = inf"),
    "stop-nan": small().replace("stop_time = 0.1", "stop_time = nan"),
    "stop-1e12": small().replace("stop_time = 0.1", "stop_time = 1e12"),
    "large-output": small().replace("stop_time = 0.1", "stop_time = 1e6"),
    "start-string": small().replace("[simulation]", '[simulation]\nstart_time = "0"'),
    "unknown-top-key": small(head='colour = "red"\n'),
    "unknown-sim-key": small().replace("step = 0.01", "step = 0.01\nstop_tim = 1.0"),
    "bad-coupling": small().replace("step = 0.01", 'step = 0.01\ncoupling = "jacobian"'),
    "bad-bound": small().replace("step = 0.01", "step = 0.01\ndivergence_bound = -1.0"),
    "bad-order": small().replace("step = 0.01", 'step = 0.01\norder = ["s", "b"]'),
    "no-fmu": small().replace('fmu = "{Copy}"', ""),
    "fmu-missing": small().replace('"{Copy}"', '"/nonexistent/Copy.fmu"'),
    "conn-unknown-comp": small().replace('"s.y -> a.u"', '"s.y -> b.u"'),
    "conn-syntax": small().replace('"s.y -> a.u"', '"s.y => a.u"'),
    "conn-from-input": small().replace('"s.y -> a.u"', '"a.u -> s.y"'),
    "conn-unknown-var": small().replace('"s.y -> a.u"', '"s.yy -> a.u"'),
    "input-driven-twice": small().replace('"s.y -> a.u"', '"s.y -> a.u", "a.y -> a.u"'),
    "param-unknown": small("parameters = { gian = 2.0 }\n"),
    "param-type": small("parameters = { gain = \"two\" }\n"),
    "param-output": small("parameters = { y = 2.0 }\n"),
    "fault-type": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gremlin"\n'),
    "fault-target": small('[[faults]]\ntarget = "s.y -> z.u"\ntype = "gain"\nk = 2.0\n'),
    "fault-no-target": small('[[faults]]\ntype = "gain"\nk = 2.0\n'),
    "fault-delay-negative": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "delay"\ndelay = -0.01\n'),
    "fault-delay-fraction": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "delay"\ndelay = 0.015\n'),
    "fault-delay-both": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "delay"\ndelay = 0.01\nsteps = 1\n'),
    "fault-probability": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "dropout"\nprobability = 2.0\n'),
    "fault-sigma": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "noise"\nsigma = -1.0\n'),
    "fault-unknown-key": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 2.0\ngian = 1\n'),
    "faults-same-default-name": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 2.0\n'
                                      '[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 3.0\n'),
    "faults-same-name": small('[[faults]]\nname = "f"\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 2.0\n'
                              '[[faults]]\nname = "f"\ntarget = "s.y -> a.u"\ntype = "bias"\nb = 3.0\n'),
    "record-interval": small("[record]\ninterval = 0.015\n"),
    "record-unknown": small('[record]\nvariables = ["a.nope"]\n'),
    "metrics-window": small('[metrics]\nfitness = [{ name = "f", pairs = { y = ["a.y", "s.y"] }, window = [1.0] }]\n'),
    "duplicate-key": small().replace("step = 0.01", "step = 0.01\nstep = 0.02"),
    "toml-syntax": small().replace("[simulation]", "[simulation"),
    "not-utf8": b"\xff\xfe" + small().encode("utf-8"),
    "extends-missing": small(head='extends = "/nonexistent/base.toml"\n'),
    "extends-self": "extends = \"{SELF}\"\n" + small(),
    # --- the command line
    "cli": small(),
    "ours": OURS,
    "ours-plant-diverges": OURS + ('[[faults]]\ntarget = "attitude.tau_p -> plant.tau_p"\ntype = "stuck"\n'
                                   "value = 1e200\nstart = 0.02\n"),
    # --- FMU files (the Misbehaver and broken copies of it)
    **{f"fmu-{v}": MISB % (v, 0) for v in ("v1", "v3", "mid", "nobin", "garbage", "caus", "notzip", "nomd", "idx")},
    "fmu-missing-var": 'connections = ["m.tau_x -> m.tau_p_in"]\n' + MISB % ("Misbehaver", 0),
    "fmu-above-max": MISB % ("Misbehaver", 9),
    "fmu-mode-float": (MISB % ("Misbehaver", 0)).replace("mode = 0", "mode = 1.5"),
    # --- faults in the middle of a run
    # --- times outside the run (system.py, _Checker.times: never acting is an error)
    "fault-start-after-stop": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 2.0\nstart = 5.0\n'),
    "fault-end-before-start": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 2.0\nend = -1.0\n'),
    "fault-event-after-stop": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\n'
                                    'events = [{ t = 0.05, k = 2.0 }, { t = 0.2, k = 3.0 }]\n'),
    "metrics-window-outside": small('[metrics]\nfitness = [{ name = "f", pairs = { y = ["a.y", "s.y"] }, window = [5.0, 6.0] }]\n'),
    "tracking-window-outside": small('[[metrics.tracking]]\nname = "t"\npairs = { y = ["a.y", "s.y"] }\nwindows = [[0.0, 0.1], [-2.0, -1.0]]\n'),
    "plot-window-outside": small('[[plots]]\ntitle = "y"\npanels = [["a.y"]]\nwindow = [5.0, 6.0]\n'),
    "run-terminates": MISB % ("Misbehaver", 3),
    "run-discard": MISB % ("Misbehaver", 4),
    "run-error": MISB % ("Misbehaver", 5),
    "run-copy-fails": small('parameters = { fail_at = 0.05 }\n'),
    "run-bound": small().replace("step = 0.01", "step = 0.01\ndivergence_bound = 0.5"),
    "run-gain-blows-up": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "gain"\nk = 1e300\nstart = 0.03\n'),
    "fault-bias-nan": small('[[faults]]\ntarget = "s.y -> a.u"\ntype = "bias"\nb = nan\nstart = 0.02\n'),
}

RUN = ["run", "{S}", "--out", "{T}/out", "--quiet", "--no-plots"]
VALIDATE = ["validate", "{S}", "--no-build"]

CASES = [
    # scenario file: `run` refuses before instantiating anything (exit 2)
    ("no-stop-time", RUN, 2, "stop_time"),
    ("stop-before-start", RUN, 2, "stop_time > start_time"),
    ("step-zero", RUN, 2, "> 0"),
    ("step-string", RUN, 2, "finite number"),
    ("stop-not-multiple", RUN, 2, "multiple"),
    ("stop-inf", RUN, 2, "finite"),
    ("stop-nan", RUN, 2, "finite"),
    ("stop-1e12", RUN, 2, "macro steps"),
    ("large-output", RUN, 2, "--allow-large-output"),
    ("large-output", VALIDATE, 2, "--allow-large-output"),
    ("start-string", RUN, 2, "start_time"),
    ("unknown-top-key", RUN, 2, "colour"),
    ("unknown-sim-key", RUN, 2, "stop_tim"),
    ("bad-coupling", RUN, 2, "jacobian"),
    ("bad-bound", RUN, 2, "divergence_bound"),
    ("bad-order", RUN, 2, "order"),
    ("no-fmu", RUN, 2, "fmu"),
    ("fmu-missing", RUN, 2, "/nonexistent/Copy.fmu"),
    ("conn-unknown-comp", RUN, 2, "'b'"),
    ("conn-syntax", RUN, 2, "connections[0]"),
    ("conn-from-input", RUN, 2, "output"),
    ("conn-unknown-var", RUN, 2, "yy"),
    ("input-driven-twice", RUN, 2, "a.u"),
    ("param-unknown", RUN, 2, "gian"),
    ("param-type", RUN, 2, "Real"),
    ("param-output", RUN, 2, "causality 'output'"),
    ("fault-type", RUN, 2, "gremlin"),
    ("fault-target", RUN, 2, "z"),
    ("fault-no-target", RUN, 2, "target"),
    ("fault-delay-negative", RUN, 2, "delay >= 0"),
    ("fault-delay-fraction", RUN, 2, "delay"),
    ("fault-delay-both", RUN, 2, "not both"),
    ("fault-probability", RUN, 2, "probability"),
    ("fault-sigma", RUN, 2, "sigma"),
    ("fault-unknown-key", RUN, 2, "gian"),
    ("faults-same-default-name", RUN, 2, "default name"),
    ("faults-same-name", RUN, 2, "'f' is used more than once"),
    ("record-interval", RUN, 2, "interval"),
    ("record-unknown", RUN, 2, "nope"),
    ("metrics-window", RUN, 2, "window"),
    ("duplicate-key", RUN, 2, "step = 0.02"),
    ("toml-syntax", RUN, 2, "TOML"),
    ("not-utf8", RUN, 2, "UTF-8"),
    ("not-utf8", VALIDATE, 2, "UTF-8"),
    ("extends-missing", RUN, 2, "/nonexistent/base.toml"),
    ("extends-self", RUN, 2, "circular"),
    # the command line
    ("cli", ["run", "{S}", "--stop-time", "nan", "--out", "{T}/o"], 2, "finite"),
    ("cli", ["run", "{S}", "--stop-time", "inf", "--out", "{T}/o"], 2, "finite"),
    ("cli", ["run", "{S}", "--stop-time", "1e12", "--out", "{T}/o"], 2, "macro steps"),
    ("cli", ["run", "{S}", "--stop-time", "soon"], 2, "invalid float"),
    ("cli", ["run", "{S}", "--step", "0", "--out", "{T}/o"], 2, "> 0"),
    ("cli", ["run", "{S}", "--coupling", "magic"], 2, "invalid choice"),
    ("cli", ["run", "{S}", "--set", "a.gain", "--out", "{T}/o"], 2, "a.gain"),
    ("cli", ["run", "{S}", "--set", "zz.gain=1", "--out", "{T}/o"], 2, "zz"),
    ("cli", ["run", "{S}", "--set", "simulation.stop_tim=1", "--out", "{T}/o"], 2, "stop_tim"),
    ("cli", ["run", "{S}", "--set", "faults.nope.k=1", "--out", "{T}/o"], 2, "nope"),
    ("cli", ["run", "{S}", "--out", "{FILE}"], 2, "is a file"),
    ("cli", ["run", "{S}", "--out", "{FILE}/sub"], 2, "which is a file"),
    ("ours", ["run", "{S}", "--fmu-dir", "{FILE}", "--out", "{T}/o"], 2, "is a file"),
    ("ours", ["validate", "{S}", "--fmu-dir", "{FILE}"], 2, "is a file"),
    ("cli", ["run", "/nonexistent/s.toml"], 2, "does not exist"),
    ("cli", ["run", "{T}"], 2, "does not exist"),
    ("cli", ["launch", "{S}"], 2, "invalid choice"),
    ("cli", [], 2, "required"),
    ("cli", ["info", "/nonexistent/X.fmu"], 2, "does not exist"),
    ("cli", ["info", "{FILE}"], 2, "not an FMU"),
    # FMU files: caught before instantiating (exit 2), naming the FMU
    ("fmu-v1", RUN, 2, 'fmiVersion="1.0"'),
    ("fmu-v3", RUN, 2, 'fmiVersion="3.0"'),
    ("fmu-mid", RUN, 2, "modelIdentifier"),
    ("fmu-nobin", RUN, 2, "no binary for this platform"),
    ("fmu-nobin", VALIDATE, 2, "no binary for this platform"),
    ("fmu-garbage", RUN, 2, "cannot be loaded"),
    ("fmu-caus", RUN, 2, "causality 'outptu'"),
    ("fmu-notzip", RUN, 2, "not an FMU"),
    ("fmu-nomd", RUN, 2, "no modelDescription.xml"),
    ("fmu-idx", RUN, 2, "refers to variable 99"),
    ("fmu-missing-var", RUN, 2, "tau_x"),
    ("fmu-above-max", RUN, 2, "maximum 7"),
    ("fmu-mode-float", RUN, 2, "Integer"),
    # physical parameters of our components: bounds their FMUs declare
    ("ours", ["run", "{S}", "--set", "plant.m=-1", "--fmu-dir", "{FMUS}", "--out", "{T}/o"], 2, "'m' = -1"),
    ("ours", ["run", "{S}", "--set", "plant.Ix=0", "--fmu-dir", "{FMUS}", "--out", "{T}/o"], 2, "'Ix' = 0"),
    ("ours", ["run", "{S}", "--set", "plant.dt_internal=0", "--fmu-dir", "{FMUS}", "--out", "{T}/o"], 2, "dt_internal"),
    ("ours", ["validate", "{S}", "--set", "plant.Iz=-1e-4", "--fmu-dir", "{FMUS}"], 2, "'Iz'"),
    ("ours", ["run", "{S}", "--set", "attitude.divergence_limit=0", "--fmu-dir", "{FMUS}", "--out", "{T}/o"], 2, "divergence_limit"),
    ("ours", ["run", "{S}", "--set", "plant.theta0=1.5707963267948966", "--fmu-dir", "{FMUS}", "--out", "{T}/o",
              "--quiet", "--no-plots"], 1, "theta"),
    # times outside the run, and validate's exit code for what `run` refuses (2 both)
    ("fault-start-after-stop", RUN, 2, "faults[0].start: t = 5 s is after the stop time: the fault would never act"),
    ("fault-start-after-stop", VALIDATE, 2, "would never act"),
    ("fault-end-before-start", RUN, 2, "faults[0].end: t = -1 s is before the start time"),
    ("fault-event-after-stop", RUN, 2, "faults[0].events[1].t: t = 0.2 s is after the stop time"),
    ("metrics-window-outside", RUN, 2, "window [5, 6] s has no sample (after the stop time) in the run [0, 0.1] s"),
    ("metrics-window-outside", VALIDATE, 2, "has no sample"),
    ("tracking-window-outside", RUN, 2, "window [-2, -1] s has no sample (before the start time)"),
    ("plot-window-outside", RUN, 2, "plots[0].window: window [5, 6] s has no sample"),
    ("fmu-missing", VALIDATE, 2, "/nonexistent/Copy.fmu"),
    ("cli", ["validate", "/nonexistent/s.toml"], 2, "does not exist"),
    # the output folder and the folder of built FMUs
    ("cli", ["run", "{S}", "--out", "{RDIR}", "--quiet", "--no-plots"], 2, "results.csv is a folder"),
    ("cli", ["run", "{S}", "--fmu-dir", "{T}/nowhere", "--out", "{T}/o"], 2, "--fmu-dir {T}/nowhere: no such folder"),
    ("cli", ["validate", "{S}", "--fmu-dir", "{T}/nowhere"], 2, "no such folder"),
    # faults in the middle of a run
    ("run-terminates", RUN, 0, "ended the simulation at t = 0.05 s"),
    ("run-discard", RUN, 1, "fmi2LastSuccessfulTime = 0.0525"),
    ("run-error", RUN, 1, "deliberate error"),
    ("run-copy-fails", RUN, 1, "component 'a'"),
    ("run-copy-fails", RUN, 1, "results up to t = 0.04 s are in"),  # the last row's time, not the failing step's 0.05
    ("run-bound", RUN, 3, "bound 0.5"),
    ("run-gain-blows-up", RUN, 3, "diverged"),
    ("fault-bias-nan", RUN, 2, "got nan"),
    ("ours", ["run", "{S}", "--set", "attitude.alpha=1e6", "--set", "simulation.divergence_bound=1e300",
              "--fmu-dir", "{FMUS}", "--out", "{T}/o", "--quiet", "--no-plots"], 3, "detected a divergence"),
    # the plant's guard sees the divergence first (1e200 N.m reaches it before the recorder's check)
    ("ours-plant-diverges", ["run", "{S}", "--fmu-dir", "{FMUS}", "--out", "{T}/o", "--quiet", "--no-plots"], 3,
     "component 'plant' (QuadrotorPlant.fmu) detected a divergence"),
]


def _misbehaver_variants(base: Path, dest: Path) -> dict[str, Path]:
    """Broken copies of the Misbehaver: one defect each."""
    with zipfile.ZipFile(base) as z:
        items = [(i.filename, z.read(i.filename)) for i in z.infolist()]

    def variant(name: str, xml=None, drop_bin=False, garbage=False, drop_md=False) -> Path:
        out = dest / name / "Misbehaver.fmu"
        out.parent.mkdir(parents=True)
        with zipfile.ZipFile(out, "w") as z:
            for fn, data in items:
                if fn.startswith("binaries/") and drop_bin or fn == "modelDescription.xml" and drop_md:
                    continue
                if fn.startswith("binaries/") and garbage:
                    data = b"not a shared library" * 50
                if fn == "modelDescription.xml" and xml:
                    text = data.decode("utf-8")
                    assert xml[0] in text
                    data = text.replace(*xml).encode("utf-8")
                z.writestr(fn, data)
        return out

    out = {
        "v1": variant("v1", ('fmiVersion="2.0"', 'fmiVersion="1.0"')),
        "v3": variant("v3", ('fmiVersion="2.0"', 'fmiVersion="3.0"')),
        "mid": variant("mid", ('modelIdentifier="Misbehaver"', 'modelIdentifier="Misbehaviour"')),
        "nobin": variant("nobin", drop_bin=True),
        "garbage": variant("garbage", garbage=True),
        "caus": variant("caus", ('causality="output"', 'causality="outptu"')),
        "nomd": variant("nomd", drop_md=True),
        "idx": variant("idx", ('<Unknown index="4"', '<Unknown index="99"')),
    }
    (dest / "notzip.fmu").write_text("this is not a zip archive\n")
    out["notzip"] = dest / "notzip.fmu"
    return out




@pytest.fixture(scope="module")
def fmu_files(tfmus, misbehaver, tmp_path_factory) -> dict[str, Path]:
    files = dict(tfmus)
    files["Misbehaver"] = misbehaver
    files.update(_misbehaver_variants(misbehaver, tmp_path_factory.mktemp("broken")))
    return files


def _fill(text: str, values: dict[str, str]) -> str:
    for k, v in values.items():
        text = text.replace("{" + k + "}", v)
    return text


@pytest.mark.parametrize("case, argv, code, word", CASES, ids=[f"{c[0]}:{' '.join(c[1][:1] + c[1][2:4])}" for c in CASES])
def test_bad_input(case, argv, code, word, fmu_files, tmp_path, capsys):
    values = {k: str(v) for k, v in fmu_files.items()}
    values |= {"T": str(tmp_path), "FILE": str(tmp_path / "plain.txt"), "FMUS": str(REPO / "build" / "fmus"),
               "RDIR": str(tmp_path / "rdir")}
    (tmp_path / "plain.txt").write_text("a plain file\n")
    (tmp_path / "rdir" / "results.csv").mkdir(parents=True)  # an output folder whose results.csv is a folder
    scenario = tmp_path / "s.toml"
    values["SELF"] = values["S"] = str(scenario)
    text = SCENARIOS[case]
    scenario.write_bytes(text if isinstance(text, bytes) else _fill(text, values).encode("utf-8"))
    args = [_fill(a, values) for a in argv]
    try:
        rc = main(args)
    except SystemExit as exc:  # argparse
        rc = exc.code
    except BaseException:  # a traceback is what the corpus exists to rule out
        pytest.fail(f"uavcosim {' '.join(args)} raised:\n{traceback.format_exc()}")
    out = capsys.readouterr()
    text = out.out + out.err
    assert rc == code, f"exit {rc}, expected {code}; output:\n{text}"
    word = _fill(word, values)
    assert word in text, f"{word!r} not in the message:\n{text}"
    assert "Traceback" not in text


def test_the_corpus_is_large_and_covers_every_kind():
    assert len(CASES) >= 60
    kinds = {c[0].split("-")[0] for c in CASES}
    assert {"cli", "fmu", "ours", "run"} <= kinds
