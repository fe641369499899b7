"""The loader's fast path (fmus/loader/uavcosim_loader.c: fmi2GetReal, fmi2SetReal, fmi2DoStep
calling our Python instance directly) behaves as pythonfmu's path does: the same values bit for
bit, the same statuses, the same messages to the host, fmi2LastSuccessfulTime and fmi2Terminated
as pythonfmu sets them, and a fresh instance after fmi2Reset. Each side runs in a process of its
own, UAVCOSIM_LOADER_FAST=0 turning the fast path off."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest


def _run(fmu, plan: str, fast: bool) -> dict:
    env = dict(os.environ, UAVCOSIM_LOADER_FAST="1" if fast else "0")
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(fmu), plan], capture_output=True, text=True, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    answer = json.loads(proc.stdout.strip().splitlines()[-1])
    # the loader took the instance base.py registered only with its fast path on
    assert answer.pop("left in registry") == (0 if fast else 1)
    return answer


DRIVER = textwrap.dedent(r'''
    import ctypes, json, math, struct, sys
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    path, plan = sys.argv[1], sys.argv[2]
    md = fmpy.read_model_description(path)
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free
    log = []
    def logger(_env, name, status, category, message):
        log.append([name.decode(), status, (category or b"").decode(), message.decode()])
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="probe%1")
    s.instantiate(loggingOn=True, callbacks=callbacks)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode(); s.exitInitializationMode()
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    n_in, n_out = len(inputs), len(outputs)
    in_refs, out_refs = (ctypes.c_uint * n_in)(*[v.valueReference for v in inputs]), (ctypes.c_uint * n_out)(*outputs)
    vin, vout = (ctypes.c_double * n_in)(), (ctypes.c_double * n_out)()
    c, lib = s.component, s.dll
    hover = {"thrust": 0.62, "z": 1.0, "acc_z": 9.8, "accel_z": 9.4, "sonar_alt": 1.0, "z_true": 1.0}
    trace, statuses = [], []
    last = ctypes.c_double(); term = ctypes.c_int()
    def step(k, nan=False):
        for i, v in enumerate(inputs):
            vin[i] = math.nan if nan and i == 0 else hover.get(v.name, 0.0) + 1e-3 * math.sin(0.37 * k + i)
        statuses.append(lib.fmi2SetReal(c, in_refs, n_in, vin))
        statuses.append(lib.fmi2DoStep(c, k * 0.005, 0.005, 1))
        statuses.append(lib.fmi2GetReal(c, out_refs, n_out, vout))
        lib.fmi2GetRealStatus(c, 2, ctypes.byref(last)); lib.fmi2GetBooleanStatus(c, 3, ctypes.byref(term))
        trace.append([struct.pack("<%dd" % n_out, *vout).hex(), last.value if not math.isnan(last.value) else "nan", term.value])
    if plan == "steps":
        for k in range(300):
            step(k)
    elif plan == "bad reference":
        step(0)
        bad = (ctypes.c_uint * 2)(out_refs[0], 99999)
        statuses.append(lib.fmi2GetReal(c, bad, 2, vout))
        statuses.append(lib.fmi2SetReal(c, bad, 2, vout))
    elif plan == "failing step":
        step(0); step(1, nan=True); step(2)
    elif plan == "reset":
        for k in range(5):
            step(k)
        statuses.append(lib.fmi2Reset(c))
        s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
        for k in range(5):
            step(k)
    registry = sys.modules.get("uavcosim_loader_registry")
    left = sum(isinstance(k, int) for k in vars(registry)) if registry is not None else 0
    print(json.dumps({"trace": trace, "statuses": statuses, "log": log, "left in registry": left}))
    import os; os._exit(0)
''')


@pytest.mark.parametrize("ident", ["QuadrotorPlant", "MamboSensors", "StateEstimator"])
def test_fast_path_gives_pythonfmus_values_bit_for_bit(built_fmus, ident):
    fast, slow = _run(built_fmus[ident], "steps", True), _run(built_fmus[ident], "steps", False)
    assert fast == slow
    assert fast["trace"][-1][1] == pytest.approx(300 * 0.005) and set(fast["statuses"]) == {0}


@pytest.mark.parametrize("plan", ["bad reference", "failing step", "reset"])
def test_fast_path_fails_reports_and_resets_as_pythonfmu_does(built_fmus, plan):
    fast, slow = _run(built_fmus["QuadrotorPlant"], plan, True), _run(built_fmus["QuadrotorPlant"], plan, False)
    assert fast == slow
    if plan == "bad reference":
        assert fast["statuses"][-2:] == [4, 4]  # fmi2Fatal, with the component's message
        assert any("value reference 99999 is not a Real variable" in m[3] for m in fast["log"])
    if plan == "failing step":
        assert 2 in fast["statuses"]  # fmi2Discard
        assert fast["trace"][1][1:] == [0.005, 1]  # last successful time = the failed step's start; terminated
        assert any("not finite" in m[3] for m in fast["log"])
