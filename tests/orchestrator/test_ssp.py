"""SSP export and import (uavcosim.ssp): round trips of the paper scenarios, fault splicing, errors.

Only model descriptions are read (no FMU is instantiated), so this runs in-process.
"""
from __future__ import annotations

import hashlib
import os
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from uavcosim.api import load_scenario
from uavcosim.errors import InputError
from uavcosim.load import load
from uavcosim.model import FaultEventSpec, FaultSpec, VarRef
from uavcosim.ssp import PARAMETER_SET, export_ssp, fault_block_parameters

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "scenarios" / "paper"


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    from uavcosim_fmus.build import build_all

    out = Path(os.environ.get("UAVCOSIM_TEST_FMU_DIR", REPO / "build" / "fmus"))
    build_all(out)  # in a subprocess; cached
    return out


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _export(name: str, tmp_path: Path, fmu_dir: Path, **changes):
    sc = load_scenario(PAPER / name)
    for comp, step in changes.get("steps", {}).items():
        sc.components[comp].step = step
    out = tmp_path / (Path(name).stem + ".ssp")
    rep = export_ssp(sc, out, fmu_dir)
    return sc, out, rep


def test_round_trip_nominal(tmp_path, fmu_dir):
    sc, out, rep = _export("nas_nominal.toml", tmp_path, fmu_dir)
    back = load_scenario(out)
    assert list(back.components) == list(sc.components) == rep.components
    assert (back.start_time, back.stop_time, back.step) == (sc.start_time, sc.stop_time, sc.step)
    assert back.coupling == "gauss-seidel" and back.faults == []
    assert {str(c) for c in back.connections} == {str(c) for c in sc.connections}
    for name, spec in sc.components.items():
        b = back.components[name]
        # the scenario's values, and every connected input at the value our initialisation gave it
        inputs = {c.dst.variable for c in sc.connections if c.dst.component == name}
        assert {k: v for k, v in b.parameters.items() if k not in inputs} == spec.start_values()
        assert inputs <= set(b.parameters)
        assert type(b.parameters.get("alpha_discretisation", 0)) is int  # Integer stays Integer
        assert _sha(b.fmu_path.read_bytes()) == _sha(spec.resolve_fmu(fmu_dir).read_bytes())
        assert b.step is None


def test_the_tolerance_travels_in_openmodelicas_master_annotation(tmp_path, fmu_dir):
    sc = load_scenario(PAPER / "nas_nominal.toml")
    assert sc.tolerance is None
    sc.tolerance = 1e-6
    export_ssp(sc, tmp_path / "t.ssp", fmu_dir)
    with zipfile.ZipFile(tmp_path / "t.ssp") as z:
        assert 'relativeTolerance="1e-06"' in z.read("SystemStructure.ssd").decode()
    assert load_scenario(tmp_path / "t.ssp").tolerance == 1e-6


def test_ssd_has_what_libcosim_and_ecos_need(tmp_path, fmu_dir):
    _, out, _ = _export("nas_nominal.toml", tmp_path, fmu_dir)
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
        text = z.read("SystemStructure.ssd").decode()
    assert names == {"SystemStructure.ssd"} | {f"resources/{c}.fmu" for c in ("trajectory", "position", "attitude", "plant")}
    for prefix in ("ssd", "ssc", "ssv", "osp"):  # literal prefixes: both engines match on them
        assert f"xmlns:{prefix}=" in text
    root = ET.fromstring(text)
    assert root.get("version") == "1.0"
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    sets = root.findall(".//ssv:ParameterSet", ns)
    assert sets and {s.get("name") for s in sets} == {PARAMETER_SET}
    algo = root.find("ssd:DefaultExperiment//osp:FixedStepAlgorithm", ns)
    assert float(algo.get("baseStepSize")) == 0.005
    de = root.find("ssd:DefaultExperiment", ns)
    assert (float(de.get("startTime")), float(de.get("stopTime"))) == (0.0, 30.0)
    # every connected variable has a connector with its causality
    plant = root.find(".//ssd:Component[@name='plant']", ns)
    kinds = {c.get("name"): c.get("kind") for c in plant.find("ssd:Connectors", ns)}
    assert kinds["tau_p"] == "input" and kinds["x"] == "output"
    ssc = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
    assert 'unit="N.m"' in text
    base = root.find(f".//{ssc}Unit[@name='N.m']/{ssc}BaseUnit")
    assert base is not None and base.attrib == {"kg": "1", "m": "2", "s": "-2"}


def test_round_trip_faults_become_fault_blocks(tmp_path, fmu_dir):
    sc, out, rep = _export("nas_multifault.toml", tmp_path, fmu_dir)
    back = load_scenario(out)
    blocks = {f"fault_effectiveness_{a}": f"effectiveness_{a}" for a in "pqr"}
    assert rep.fault_blocks == blocks
    assert list(back.components) == list(sc.components) + list(blocks)
    conns = {str(c) for c in back.connections}
    for a in "pqr":
        assert f"attitude.tau_{a} -> plant.tau_{a}" not in conns
        assert f"attitude.tau_{a} -> fault_effectiveness_{a}.u" in conns
        assert f"fault_effectiveness_{a}.y -> plant.tau_{a}" in conns
        params = back.components[f"fault_effectiveness_{a}"].parameters
        assert params.pop("u") == back.components["plant"].parameters[f"tau_{a}"]  # starts like the plant's input
        assert params == {
            "n_events": 3, "k0": 1.0, "b0": 0.0, "t1": 2.0, "k1": 0.7, "b1": 0.0,
            "t2": 5.0, "k2": 0.4, "b2": 0.0, "t3": 8.0, "k3": 0.1, "b3": 0.0}
    faulted = {f"attitude.tau_{a} -> plant.tau_{a}" for a in "pqr"}
    assert {str(c) for c in sc.connections} - faulted <= conns
    assert len(back.connections) == len(sc.connections) + 3


def test_validate_accepts_the_exported_package(tmp_path, fmu_dir):
    from uavcosim.api import check_scenario

    _, out, _ = _export("nas_fault10.toml", tmp_path, fmu_dir)
    v = check_scenario(out, fmu_dir=fmu_dir, coupling="jacobi")
    problems, system = v.problems, v.system
    assert system is not None and not [p for p in problems if p.severity == "error"]
    assert system.components["fault_effectiveness_p"].feedthrough
    # SSP has no place for metrics or plots: they come from the roles the components fit, and it says so
    said = [p.message for p in problems if p.severity == "warning" and "SSP 1.0 has no place for metrics" in p.message]
    assert len(said) == 1
    assert "plant = 'plant'" in said[0] and "attitude_controller = 'attitude'" in said[0] and "skipped" not in said[0]
    sc = system.scenario
    assert sc.metrics.fitness[0].pairs == {a: (f"attitude.{a}_ref", f"plant.{a}") for a in "pqr"}
    assert sc.metrics.fitness[0].window == (15.0, 25.0)
    assert [p.file for p in sc.plots] == ["rates.png", "positions.png", "estimates.png"]


def test_multi_rate_component_gets_a_step_size_hint(tmp_path, fmu_dir):
    _, out, _ = _export("nas_fault10.toml", tmp_path, fmu_dir, steps={"plant": 0.01})
    with zipfile.ZipFile(out) as z:
        assert 'osp:StepSizeHint value="0.01"' in z.read("SystemStructure.ssd").decode()
    back = load_scenario(out)
    assert back.components["plant"].step == 0.01
    assert back.components["fault_effectiveness_p"].step == 0.01  # runs at its consumer's rate
    assert back.components["attitude"].step is None


def _fault(type_, params=None, start=None, end=None, events=()):
    return FaultSpec("f", "a.y -> b.u", VarRef("b", "u"), VarRef("a", "y"), type_, dict(params or {}),
                     start, end, list(events), 0, 0)


def test_fault_block_parameters_from_windows_and_events():
    assert fault_block_parameters(_fault("gain", {"k": 0.1}), "w") == {"n_events": 0, "k0": 0.1, "b0": 0.0}
    assert fault_block_parameters(_fault("gain", {"k": 0.1}, start=5.0, end=15.0), "w") == {
        "n_events": 2, "k0": 1.0, "b0": 0.0, "t1": 5.0, "k1": 0.1, "b1": 0.0, "t2": 15.0, "k2": 1.0, "b2": 0.0}
    ev = [FaultEventSpec(1.0, True, {"b": 0.5}), FaultEventSpec(2.0, False, {}), FaultEventSpec(3.0, True, {})]
    assert fault_block_parameters(_fault("bias", {"b": 0.0}, events=ev), "w") == {
        "n_events": 3, "k0": 1.0, "b0": 0.0, "t1": 1.0, "k1": 1.0, "b1": 0.5,
        "t2": 2.0, "k2": 1.0, "b2": 0.0, "t3": 3.0, "k3": 1.0, "b3": 0.5}  # parameters persist over events


def test_unrepresentable_faults_are_refused():
    with pytest.raises(InputError, match="type 'stuck'.*only 'gain' and 'bias'"):
        fault_block_parameters(_fault("stuck"), "w")
    ev = [FaultEventSpec(float(t), True, {"k": 0.5}) for t in range(5)]
    with pytest.raises(InputError, match="5 events; the FaultBlock FMU takes at most 4"):
        fault_block_parameters(_fault("gain", events=ev), "w")


def test_export_refuses_fault_on_a_signal_with_another_unit(tmp_path, fmu_dir):
    sc = load_scenario(PAPER / "nas_nominal.toml")
    sc.faults.append(FaultSpec("thr", "position.thrust -> plant.thrust", VarRef("plant", "thrust"),
                               VarRef("position", "thrust"), "gain", {"k": 0.5}, None, None, [], 0, 0))
    with pytest.raises(InputError, match="in 'N'; the FaultBlock FMU is declared in 'N.m'"):
        export_ssp(sc, tmp_path / "x.ssp", fmu_dir)


def test_reading_bad_packages(tmp_path):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    with pytest.raises(InputError, match="not an SSP package"):
        load(bad)
    nostop = tmp_path / "nostop.ssp"
    with zipfile.ZipFile(nostop, "w") as z:
        z.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
                   'SystemStructureDescription" version="1.0" name="s"><ssd:System name="s"><ssd:Elements>'
                   '<ssd:Component name="a" source="resources/a.fmu"/></ssd:Elements></ssd:System>'
                   '</ssd:SystemStructureDescription>')
    sc, problems = load(nostop)
    assert sc is None
    text = "\n".join(str(p) for p in problems)
    assert "source 'resources/a.fmu' is not in the package" in text
    assert "no stopTime" in text and "no osp:FixedStepAlgorithm" in text


def test_cli_export_ssp(tmp_path, fmu_dir, capsys):
    from uavcosim.cli import main

    out = tmp_path / "f10.ssp"
    assert main(["export-ssp", str(PAPER / "nas_fault10.toml"), str(out), "--fmu-dir", str(fmu_dir),
                 "--stop-time", "12", "--set", "attitude.alpha=250.0"]) == 0
    text = capsys.readouterr().out
    assert "3 fault block(s)" in text and "fault_effectiveness_p: fault 'effectiveness_p'" in text
    back = load_scenario(out)
    assert back.stop_time == 12.0 and back.components["attitude"].parameters["alpha"] == 250.0


def test_cli_export_ssp_refuses_a_stuck_fault(tmp_path, fmu_dir, capsys):
    from uavcosim.cli import main

    sc = tmp_path / "stuck.toml"
    sc.write_text(f'extends = "{PAPER / "nas_nominal.toml"}"\n\n[[faults]]\ntarget = "plant.tau_p"\ntype = "stuck"\n')
    assert main(["export-ssp", str(sc), str(tmp_path / "x.ssp"), "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err
    assert "fault 'stuck@plant.tau_p' is of type 'stuck'" in err and not (tmp_path / "x.ssp").exists()


def test_a_package_whose_components_fit_no_role_says_what_its_run_skips(write_scenario, tmp_path):
    from uavcosim.api import check_scenario, export_ssp

    sc = write_scenario("""
        connections = ["s.y -> a.u"]
        [simulation]
        stop_time = 0.05
        step = 0.01
        [components.s]
        fmu = "{Source}"
        [components.a]
        fmu = "{Copy}"
        """)
    export_ssp(sc, tmp_path / "toy.ssp")
    v = check_scenario(tmp_path / "toy.ssp")
    said = [p.message for p in v.problems if "SSP 1.0 has no place for metrics" in p.message]
    assert len(said) == 1 and "fit (none): nothing; skipped: rate fitness and errors" in said[0], said
    assert "position tracking (needs a trajectory and a plant)" in said[0]
    assert not v.scenario.plots and not v.scenario.metrics.fitness


# --------------------------------------------------------------------------------------------
# system-level bindings, prefixes, mappings, transformations, units (SSP 1.0, written by hand)

NSD = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
       "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
       "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
       "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"}
DIRECT = ["attitude.alpha=250.0", "attitude.Ix=7.5e-05", "attitude.alpha_discretisation=1"]
GAINS_SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="{ssv}" xmlns:ssc="{ssc}" version="1.0" name="gains">
  <ssv:Parameters>
    <ssv:Parameter name="rate_gain"><ssv:Real value="125.0"/></ssv:Parameter>
    <ssv:Parameter name="inertia_x"><ssv:Real value="0.075" unit="g.m2"/></ssv:Parameter>
    <ssv:Parameter name="discretise"><ssv:Integer value="7"/></ssv:Parameter>
    <ssv:Parameter name="not_in_any_fmu"><ssv:Real value="1.0"/></ssv:Parameter>
  </ssv:Parameters>
  <ssv:Units><ssc:Unit name="g.m2"><ssc:BaseUnit kg="1" m="2" factor="0.001"/></ssc:Unit></ssv:Units>
</ssv:ParameterSet>
""".format(**NSD)
GAINS_SSM = """<?xml version="1.0" encoding="UTF-8"?>
<ssm:ParameterMapping xmlns:ssm="{ssm}" xmlns:ssc="{ssc}" version="1.0">
  <ssm:MappingEntry source="ctl.rate_gain" target="attitude.alpha"><ssc:LinearTransformation factor="2.0"/></ssm:MappingEntry>
  <ssm:MappingEntry source="ctl.inertia_x" target="attitude.Ix"/>
  <ssm:MappingEntry source="ctl.discretise" target="attitude.alpha_discretisation">
    <ssc:IntegerMappingTransformation><ssc:MapEntry source="7" target="1"/></ssc:IntegerMappingTransformation>
  </ssm:MappingEntry>
</ssm:ParameterMapping>
""".format(**NSD)


def _with_system_binding(src: Path, out: Path, ssv: str = GAINS_SSV, ssm: str = GAINS_SSM) -> Path:
    """``src`` with a system-level ParameterBinding (resources/gains.ssv, prefix "ctl.", mapped by
    resources/gains.ssm) put before its Elements, as the SSP 1.0 schema orders them."""
    with zipfile.ZipFile(src) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(members["SystemStructure.ssd"])
    system = root.find("ssd:System", NSD)
    bindings = ET.Element(f"{{{NSD['ssd']}}}ParameterBindings")
    b = ET.SubElement(bindings, f"{{{NSD['ssd']}}}ParameterBinding", source="resources/gains.ssv", prefix="ctl.")
    ET.SubElement(b, f"{{{NSD['ssd']}}}ParameterMapping", source="resources/gains.ssm")
    system.insert(0, bindings)
    members["SystemStructure.ssd"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    members["resources/gains.ssv"], members["resources/gains.ssm"] = ssv.encode(), ssm.encode()
    with zipfile.ZipFile(out, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    return out


def _run(ssp: Path, out: Path, fmu_dir: Path) -> list[list[str]]:
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "uavcosim.cli", "run", str(ssp), "--out", str(out), "--fmu-dir",
                           str(fmu_dir), "--quiet", "--no-plots"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return (out / "results.csv").read_text().splitlines()


def test_a_system_level_binding_with_a_mapping_is_the_same_as_setting_the_component(tmp_path, fmu_dir):
    """The hand-written binding: prefix, a LinearTransformation, a unit conversion (g.m2 -> kg.m2)
    and an IntegerMappingTransformation, overriding the component's own alpha = 300 (a system's
    bindings take precedence over its components'); the same scenario and the same results as the
    parameters set on the component directly."""
    direct = tmp_path / "direct.ssp"
    export_ssp(load_scenario(PAPER / "nas_nominal.toml", overrides=DIRECT, stop_time=1.0), direct, fmu_dir)
    plain = tmp_path / "plain.ssp"
    export_ssp(load_scenario(PAPER / "nas_nominal.toml", stop_time=1.0), plain, fmu_dir)
    mapped = _with_system_binding(plain, tmp_path / "mapped.ssp")
    sc_direct, sc_mapped = load(direct), load(mapped)
    assert sc_direct[0] is not None and sc_mapped[0] is not None, sc_mapped[1]
    got, want = sc_mapped[0].components["attitude"].parameters, sc_direct[0].components["attitude"].parameters
    assert {k: got[k] for k in ("alpha", "Ix", "alpha_discretisation")} == {"alpha": 250.0, "Ix": 7.5e-05, "alpha_discretisation": 1}
    assert {k: v for k, v in got.items() if k in want} == want
    said = "\n".join(str(p) for p in sc_mapped[1])
    assert "1 bound parameter name(s) match no variable and are ignored" in said and "'ctl.not_in_any_fmu'" in said
    assert _run(mapped, tmp_path / "run_mapped", fmu_dir) == _run(direct, tmp_path / "run_direct", fmu_dir)


def test_bindings_the_reader_cannot_apply_are_refused_naming_element_and_file(tmp_path, fmu_dir):
    plain = tmp_path / "plain.ssp"
    export_ssp(load_scenario(PAPER / "nas_nominal.toml", stop_time=1.0), plain, fmu_dir)
    no_unit = GAINS_SSV.replace('<ssv:Units><ssc:Unit name="g.m2"><ssc:BaseUnit kg="1" m="2" factor="0.001"/></ssc:Unit></ssv:Units>', "")
    sc, problems = load(_with_system_binding(plain, tmp_path / "a.ssp", ssv=no_unit))
    text = "\n".join(str(p) for p in problems)
    assert sc is None and "resources/gains.ssm: MappingEntry 'ctl.inertia_x' -> 'attitude.Ix'" in text
    assert "unit 'g.m2' has no ssc:Unit definition" in text
    unmapped = GAINS_SSM.replace('source="7" target="1"', 'source="6" target="1"')
    sc, problems = load(_with_system_binding(plain, tmp_path / "b.ssp", ssm=unmapped))
    assert sc is None and "IntegerMappingTransformation has no MapEntry for 7" in "\n".join(str(p) for p in problems)
    enum = GAINS_SSV.replace('<ssv:Integer value="7"/>', '<ssv:Enumeration value="fast"/>')
    sc, problems = load(_with_system_binding(plain, tmp_path / "c.ssp", ssv=enum))
    assert sc is None and "resources/gains.ssv: parameter 'discretise': ssv:Enumeration values are not supported" in \
        "\n".join(str(p) for p in problems)


def test_other_tools_annotations_and_unknown_elements_are_named(tmp_path, fmu_dir):
    plain = tmp_path / "plain.ssp"
    export_ssp(load_scenario(PAPER / "nas_nominal.toml", stop_time=1.0), plain, fmu_dir)
    with zipfile.ZipFile(plain) as z:
        members = {n: z.read(n) for n in z.namelist()}
    text = members["SystemStructure.ssd"].decode()
    text = text.replace("<ssd:Connections>", '<ssd:Connections><ssd:Connection startElement="plant" startConnector="x" '
                        'endElement="position" endConnector="x" suppressUnitConversion="true"><ssc:LinearTransformation factor="2"/>'
                        '</ssd:Connection>', 1)
    at = text.index("<ssd:Annotations>", text.index("<ssd:DefaultExperiment")) + len("<ssd:Annotations>")
    text = text[:at] + '<ssc:Annotation type="com.example.tool"><x/></ssc:Annotation>' + text[at:]
    text = text.replace("<ssd:Connectors>", "<ssd:SomethingNew/><ssd:Connectors>", 1)  # in the first component
    members["SystemStructure.ssd"] = text.encode()
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    sc, problems = load(bad)
    said = "\n".join(str(p) for p in problems)
    assert sc is None and "(plant.x -> position.x) has a LinearTransformation" in said
    assert "tool annotation 'com.example.tool' not read" in said and "DefaultExperiment" in said
    assert "SystemStructure.ssd: Component 'trajectory': element SomethingNew is not supported" in said


def test_the_exported_ssd_is_valid_ssp_1_0(tmp_path, fmu_dir):
    """Against the SSP 1.0 XML schemas (fmpy ships them), with the annotations of both tools."""
    from importlib.resources import files

    from lxml import etree

    schema = etree.XMLSchema(etree.parse(str(files("fmpy") / "ssp" / "schema" / "SystemStructureDescription.xsd")))
    for name in ("nas_fault10.toml", "nas_nominal.toml"):
        _, out, _ = _export(name, tmp_path, fmu_dir, steps={"plant": 0.01})
        with zipfile.ZipFile(out) as z:
            doc = etree.fromstring(z.read("SystemStructure.ssd"))
        assert schema.validate(doc), f"{name}: {schema.error_log}"
        assert doc.find(".//{*}FixedStepMaster") is not None and doc.find(".//{*}FixedStepAlgorithm") is not None


def test_export_names_what_each_engine_will_do_differently(tmp_path, fmu_dir, capsys):
    from uavcosim.cli import main

    ext = REPO / "scenarios" / "external"
    assert export_ssp(load_scenario(ext / "nas_nominal_jacobi.toml"), tmp_path / "a.ssp", fmu_dir).notes == []
    notes = export_ssp(load_scenario(ext / "flight_nas_nominal_jacobi.toml"), tmp_path / "b.ssp", fmu_dir).notes
    assert len(notes) == 1 and "safety end(s) the run on a crash flag" in notes[0] and "Ecos ignores it" in notes[0]
    _, _, rep = _export("nas_multifault.toml", tmp_path, fmu_dir, steps={"plant": 0.01})
    said = "\n".join(rep.notes)
    assert "couples gauss-seidel" in said and "3 fault(s) exported as FaultBlock" in said
    assert "OMSimulator reads no osp:StepSizeHint: plant" in said
    assert main(["export-ssp", str(PAPER / "nas_multifault.toml"), str(tmp_path / "c.ssp"), "--fmu-dir", str(fmu_dir),
                 "--stop-time", "60", "--set", "trajectory.x_move_start=2.0"]) == 0
    err = capsys.readouterr().err
    assert err.count("warning: ") == 2
    sc = load_scenario(PAPER / "nas_multifault.toml", stop_time=130.0)
    sc.faults[0].events[0].time = 120.0  # on the 5 ms grid, where Ecos' sum is 3.7e-11 s behind
    assert any("discontinuities at 120 s" in n for n in export_ssp(sc, tmp_path / "d.ssp", fmu_dir).notes)
    notes = export_ssp(load_scenario(REPO / "scenarios" / "flight" / "nas_nominal.toml"), tmp_path / "e.ssp", fmu_dir).notes
    assert any("discontinuities at 10, 20 s" in n for n in notes)  # the flight's x and y steps; z's at 0 s is not
