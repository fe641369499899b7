"""One instantiated FMI 3.0 Co-Simulation FMU (fmpy's ``FMU3Slave``) with the interface of the
FMI 2.0 :class:`~uavcosim.fmi.instance.Instance`, so the engine binds either without caring which.

The engine is written in FMI 2.0 terms; here each of those entry points is an FMI 3.0 call:

* ``setupExperiment`` keeps tolerance, start and stop time for ``fmi3EnterInitializationMode``
  (FMI 3.0 has no setup call);
* ``bare_set_real``/``bare_get_real`` are ``fmi3SetFloat64``/``fmi3GetFloat64`` of scalars
  (``nValues`` = number of value references), ``bare_do_step`` is ``fmi3DoStep`` with its flags
  handled: ``terminateSimulation`` raises :class:`~uavcosim.errors.Terminated`, an early return or
  ``eventHandlingNeeded`` fails the run (the FMU was instantiated with ``earlyReturnAllowed`` and
  ``eventModeUsed`` false, so it must not do either);
* :meth:`typed_buffers` gives each other FMI 3.0 type (Float32, Int8 .. UInt64, Boolean) its own
  C buffer copied to/from the float64 signal vector, as the FMI 2.0 Integer/Boolean buffers are;
* array elements ``a[i]`` reach the engine as scalars with stand-in value references
  (:attr:`~uavcosim.system.ComponentModel.elements`): a call that names one gets or sets the
  whole array (FMI 3.0 has no element access), the other elements from a copy of the values last
  set (initially the start values). Only components with arrays take that path.

These wrappers are chosen once, when the engine binds the component: the FMI 2.0 hot loop is
unchanged. fmpy's private API stays in :mod:`.instance` (``Instance.bare``).
"""
from __future__ import annotations

import collections
import ctypes
import math
from typing import Any

import numpy as np

from ..errors import RunError, Terminated
from .instance import Instance, extracted

# ctypes type of each FMI 3.0 type that travels through its own buffer (Float64 is the Real buffer)
C_TYPES = {
    "Float32": ctypes.c_float, "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8, "Int16": ctypes.c_int16,
    "UInt16": ctypes.c_uint16, "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32, "Int64": ctypes.c_int64,
    "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool,
}
# the engine's FMI 2.0 call names in messages, as the FMI 3.0 calls they are here
_CALL_NAMES = (("fmi2SetupExperiment", "fmi3EnterInitializationMode (start/stop/tolerance)"),
               ("fmi2SetReal", "fmi3SetFloat64"), ("fmi2GetReal", "fmi3GetFloat64"), ("fmi2DoStep", "fmi3DoStep"),
               ("fmi2SetInteger/fmi2SetBoolean", "fmi3Set<type>"), ("fmi2GetInteger/fmi2GetBoolean", "fmi3Get<type>"),
               ("fmi2EnterInitializationMode", "fmi3EnterInitializationMode"),
               ("fmi2ExitInitializationMode", "fmi3ExitInitializationMode"), ("fmi2SetDebugLogging", "fmi3SetDebugLogging"))


def _slave_class():
    from fmpy.fmi3 import FMU3Slave

    class Slave3(FMU3Slave):
        """FMU3Slave whose experiment setup is given before, and applied by, fmi3EnterInitializationMode."""

        experiment: dict = {}

        def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
            self.experiment = {"tolerance": tolerance, "startTime": startTime, "stopTime": stopTime}

        def enterInitializationMode(self, **kwargs):
            super().enterInitializationMode(**(kwargs or self.experiment))

    return Slave3


class Instance3(Instance):
    """One instantiated FMU3Slave; the same attributes and methods as :class:`Instance`."""

    fmi_version = 3
    STATE_API = ("fmi3", "FMUState", "deserialize")

    def __init__(self, cm, logging_on: bool = True):
        self.cm = cm
        self.name = cm.name
        self.log: collections.deque = collections.deque(maxlen=self.LOG_KEEP)
        self.warnings = 0
        self.warn_calls = 0
        self.unzip_dir = None
        self.fmu = None
        md = cm.md
        try:
            self.unzip_dir = extracted(cm.path)
            self.fmu = _slave_class()(guid=md.guid, unzipDirectory=str(self.unzip_dir),
                                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=cm.name)
        except Exception as exc:
            self.cleanup()
            raise RunError(f"component '{cm.name}' ({cm.path}): cannot load the FMU's shared library: {exc}") from None

        def logger(env, status, category, message):
            # FMI 3.0's logger has no instance name: each instance gets its own callback, so a
            # message always reaches the instance that logged it
            label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL"][status] if 0 <= status <= 4 else str(status)
            self.log.append(f"[{label}] {message.decode('utf-8', 'replace') if isinstance(message, bytes) else message}")
            if status == 1:
                self.warnings += 1

        self._logger = logger
        self.t = math.nan
        self.phase = "instantiate"
        try:
            self.call("fmi3InstantiateCoSimulation", lambda: self.fmu.instantiate(
                loggingOn=logging_on, eventModeUsed=False, earlyReturnAllowed=False, logMessage=logger))
        except RunError as exc:
            hint = (" (the FMU declares hasEventMode=\"true\"; uavcosim does not use event mode, so an FMU that "
                    "requires it cannot run here)") if md.coSimulation.hasEventMode else ""
            self.terminate_and_free(terminate=False)
            raise RunError(f"{exc}{hint}") from None
        declared = [c.name for c in (md.logCategories or [])]
        wanted = [c for c in self.PROBLEM_CATEGORIES if c in declared]
        if logging_on and wanted:
            self.call("fmi3SetDebugLogging", lambda: self.fmu.setDebugLogging(True, wanted))
        self.c = self.fmu.component
        self.c_obj = ctypes.c_void_p(self.c)
        self._elements = dict(getattr(cm, "elements", {}))  # stand-in vr -> (array vr, index, count)
        self._array_values = _array_starts(cm)  # array vr -> [values last set]
        self.raw_set_real = self.bare_set_real = self.scalars("fmi3SetFloat64")
        self.raw_get_real = self.bare_get_real = self.scalars("fmi3GetFloat64")
        self.bare_do_step = self._do_step()

    def scalars(self, name: str):
        """An FMI 3.0 get/set of scalars with the FMI 2.0 signature (nValues = number of references);
        array elements among the references take the whole-array path. Every typed entry point of the
        engine comes from here (an isolated instance forwards this one method to its worker)."""
        bare = self.bare(name)

        def call(c, vr, n, buf):
            if not isinstance(n, ctypes.c_size_t):  # a Python int (initialisation): passed as a size_t
                n = ctypes.c_size_t(n)
            return bare(c if isinstance(c, ctypes.c_void_p) else ctypes.c_void_p(c), vr, n, buf, n)

        if not self._elements:
            return call
        plans: dict[int, tuple] = {}  # per value-reference array of the engine: which entries are elements
        setting = name.startswith("fmi3Set")

        def call_with_elements(c, vr, n, buf):
            count = n.value if isinstance(n, ctypes.c_size_t) else int(n)
            plan = plans.get(ctypes.addressof(vr))
            if plan is None:
                refs = list(vr[:count])
                real = [i for i, r in enumerate(refs) if r not in self._elements]
                plan = plans[ctypes.addressof(vr)] = (real, (ctypes.c_uint * max(1, len(real)))(*[refs[i] for i in real]),
                                                      [(i, *self._elements[r]) for i, r in enumerate(refs) if r in self._elements])
            real, real_vr, elems = plan
            if len(real) == count:
                return call(c, vr, n, buf)
            return self._with_elements(call, bare, c, buf, real, real_vr, elems, setting)

        return call_with_elements

    def _with_elements(self, call, bare, c, buf, real, real_vr, elems, setting: bool) -> int:
        """One engine call whose references include array elements: the scalars in one FMI call, each
        array touched whole (``bare``: the FMI function itself). Returns the worst status."""
        code = 0
        tmp = (buf._type_ * max(1, len(real)))()
        if setting:
            for i, avr, j, _n in elems:
                self._array_values[avr][j] = buf[i]
        if real:
            if setting:
                tmp[:len(real)] = [buf[i] for i in real]
            code = call(c, real_vr, ctypes.c_size_t(len(real)), tmp)
            if not setting:
                for k, i in enumerate(real):
                    buf[i] = tmp[k]
        cv = c if isinstance(c, ctypes.c_void_p) else ctypes.c_void_p(c)
        for avr in dict.fromkeys(e[1] for e in elems):
            n = len(self._array_values[avr])
            values = (buf._type_ * n)(*self._array_values[avr]) if setting else (buf._type_ * n)()
            code = max(code, bare(cv, (ctypes.c_uint * 1)(avr), ctypes.c_size_t(1), values, ctypes.c_size_t(n)))
            if not setting:
                for i, a, j, _n in elems:
                    if a == avr:
                        buf[i] = values[j]
        return code

    def _do_step(self):
        """``fmi3DoStep`` with the FMI 2.0 signature; its flags handled here (see the module doc)."""
        bare = self.bare("fmi3DoStep")
        event, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        pe, pt, pr, pl = ctypes.pointer(event), ctypes.pointer(term), ctypes.pointer(early), ctypes.pointer(last)
        no_set_state = ctypes.c_bool(True)

        def do_step(cv, t_c, h_c, _no_set_state):
            event.value = term.value = early.value = False
            code = bare(cv, t_c, h_c, no_set_state, pe, pt, pr, pl)
            if code > 1 or not (event.value or term.value or early.value):
                return code
            t = t_c.value
            if early.value:
                raise self.fail(f"fmi3DoStep(t = {t:.9g}, h = {h_c.value:g}) returned early (earlyReturn = true, lastSuccessfulTime = "
                                f"{last.value:.9g} s) although uavcosim instantiated it with earlyReturnAllowed = false; "
                                "early return is not supported", None, t)
            if event.value:
                raise self.fail(f"fmi3DoStep(t = {t:.9g}, h = {h_c.value:g}) asked for event handling (eventHandlingNeeded = true); "
                                "uavcosim does not use event mode (instantiated with eventModeUsed = false)", None, t)
            # the step is complete (only an early return stops short): the FMU reached t + h
            reached = t + h_c.value
            raise Terminated(f"component '{self.name}' ({self.cm.path.name}) ended the simulation: fmi3DoStep(t = {t:.9g}, "
                             f"h = {h_c.value:g}) returned terminateSimulation = true; the run ends at t = {reached:.9g} s",
                             self.name, reached)

        return do_step

    def typed_buffers(self, variables, base: int, direction: str) -> list[tuple]:
        """One buffer per FMI 3.0 type other than Float64 among ``variables`` (contiguous per type in
        the layout, from slot ``base``): (call, vrs, count, buffer, numpy view, slot lo, slot hi);
        ``call(c, vrs, count, buffer)`` is fmi3Set<T> (``direction`` "set") or fmi3Get<T> ("get")."""
        out = []
        for type_, ctype in C_TYPES.items():
            idx = [i for i, v in enumerate(variables) if v.type == type_]
            if idx:
                buf = (ctype * len(idx))()
                fn = self.scalars(f"fmi3{direction.capitalize()}{type_}")
                out.append((fn, (ctypes.c_uint * len(idx))(*[variables[i].vr for i in idx]), ctypes.c_size_t(len(idx)),
                            buf, np.ctypeslib.as_array(buf), base + idx[0], base + idx[-1] + 1))
        return out

    def fail(self, what: str, status: int | None = None, t: float | None = None) -> RunError:
        for fmi2, fmi3 in _CALL_NAMES:
            what = what.replace(fmi2, fmi3)
        return super().fail(what, status, t)

    # -- start values and single reads (typed)

    def set_value(self, v, value: Any) -> None:
        if v.vr in self._elements:  # an array element: the whole array, with this element changed
            avr, j, _n = self._elements[v.vr]
            self._array_values[avr][j] = _typed(v.type, value)
            setter = getattr(self.fmu, f"set{v.type}")
            self.call(f"fmi3Set{v.type}({v.name})", lambda: setter([avr], list(self._array_values[avr])))
            return
        type_ = "Int64" if v.type == "Enumeration" else v.type
        if type_ == "Binary":
            value = bytes.fromhex(value) if isinstance(value, str) else bytes(value)
        elif type_ in ("Float64", "Float32"):
            value = float(value)
        elif type_ == "Boolean":
            value = bool(value)
        elif type_ != "String":
            value = int(value)
        setter = getattr(self.fmu, f"set{type_}")
        self.call(f"fmi3Set{type_}({v.name})", lambda: setter([v.vr], [value]))

    def get_value(self, v) -> Any:
        if v.vr in self._elements:
            avr, j, n = self._elements[v.vr]
            getter = getattr(self.fmu, f"get{v.type}")
            return self.call(f"fmi3Get{v.type}({v.name})", lambda: getter([avr], n))[j]
        type_ = "Int64" if v.type == "Enumeration" else v.type
        getter = getattr(self.fmu, f"get{type_}")
        return self.call(f"fmi3Get{type_}({v.name})", lambda: getter([v.vr]))[0]


def _typed(type_: str, value: Any) -> Any:
    if type_ in ("Float64", "Float32"):
        return float(value)
    if type_ == "Boolean":
        return value.strip().lower() in ("true", "1") if isinstance(value, str) else bool(value)
    return int(value)


def _array_starts(cm) -> dict[int, list]:
    """The start values of each array with addressable elements (0 / false where none is declared)."""
    values: dict[int, list] = {}
    by_vr = {v.vr: v for v in cm.vars.values()}
    for evr, (avr, j, n) in getattr(cm, "elements", {}).items():
        v = by_vr[evr]
        values.setdefault(avr, [_typed(v.type, 0)] * n)[j] = _typed(v.type, v.start if v.start is not None else 0)
    return values
