"""The shared pythonfmu base class of every uavcosim component FMU.

A component declares its interface in ``__init__`` and implements ``step``::

    class QuadrotorPlant(UavComponent):
        description = "Quadrotor rigid-body dynamics"
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.parameter("m", 0.063, "kg", "Vehicle mass")
            self.input("thrust", 0.0, "N", "Collective thrust command")
            self.output("x", 0.0, "m", "Inertial x position", depends_on=())
        def step(self, t, h): ...

Variables are plain instance attributes (``self.m``). The FMI interface is exactly the declared
variables, in declaration order (value references 0, 1, ...).

How pythonfmu 0.7.0 maps Python behaviour to FMI status
--------------------------------------------------------
Observed with toy FMUs loaded through fmpy's ``FMU2Slave`` (the C++ wrapper ships as a binary
only), so this is what the wrapper *does*, not what its docs say:

* ``do_step`` returning a falsy value -> ``fmi2DoStep`` returns **fmi2Discard**. Truthy -> fmi2OK.
  Returning ``Fmi2Status.error`` or ``3`` is truthy and gives fmi2OK: only bool matters, so there
  is no way to make ``fmi2DoStep`` return fmi2Error.
* An exception escaping ``do_step`` -> **fmi2Fatal**, and the wrapper logs
  ``"Fatal py exception encountered: [doStep] ..."`` with the exception's repr -- or
  ``"unknown error"`` if anything was logged during the same call (the wrapper flushes the log
  queue, which runs Python code, before fetching the exception).
* Worse, the wrapper's error path releases its references to the component class, the instance
  and the log queue, and fmi2FreeInstance releases them again: any escaping exception corrupts
  reference counts. We saw SIGSEGV of the whole importing process on the next fmi2DoStep of the
  failed instance, and on freeing another instance after an initialisation failure.
* The return value of ``exit_initialization_mode`` is ignored. An exception escaping it gives
  fmi2Fatal (same message and reference-count behaviour as above).
* ``self.log(msg, status)`` messages are queued and delivered to the importer's logger callback
  (``instanceName, status, category, message``; category ``logStatusError`` for error status)
  after the Python call returns -- also when that call then raises. They are delivered only when
  the instance was created with ``loggingOn=True``; with ``loggingOn=False`` nothing is logged,
  not even the fatal message.
* The wrapper finds the class by re-executing the entry script on every fmi2Instantiate and
  then releases a reference to that module's globals it never took; see
  :func:`keep_loader_globals_alive` (the second instance failed to load without it).

What this base therefore does
-----------------------------
* ``do_step`` never lets an exception out: a failure (``ComponentError`` or any other exception)
  is logged at error status, naming the component class, instance, time and message (type, message
  and raising source line for unexpected exceptions; the full traceback goes to category
  ``logDebug``), and ``do_step`` returns False -> **fmi2Discard**, which fmpy's ``doStep`` raises
  as ``FMICallException`` (status 2). The failure is sticky: every later ``do_step`` returns
  False again with a message saying why, until the instance is reset or freed.
* ``exit_initialization_mode`` runs ``check_parameters`` and ``compute_outputs``; a failure is
  logged the same way and then raised as :class:`InitializationFailed` -> fmi2Fatal from
  ``fmi2ExitInitializationMode`` (the only non-OK status pythonfmu can produce there), after
  taking the extra references the wrapper's error path will release
  (:func:`_compensate_wrapper_release`), so the process survives and the instance can still be
  terminated and freed. Our logged error carries the explanation (the wrapper's own fatal line
  then says "unknown error"). The same applies to an invalid value reference in get/set calls.
* A NaN or infinite value set through ``fmi2SetReal`` is remembered by ``set_real``; the next
  ``do_step`` (or ``exit_initialization_mode``) fails naming the variable and its value, so
  components do not check their inputs themselves on the hot path.
* Importers must instantiate with ``loggingOn=True`` to see any message. The wrapper passes each
  message to the FMI logger as its printf format, so ``log`` escapes ``%``.
* Parameters declared with ``bound=`` / ``allowed=`` carry ``min``/``max`` in the model
  description and are checked generically at initialisation.
* FMU state (``_get_fmu_state`` & co.): every variable, the component's ``state_attributes`` and
  the base's flags, serialised as JSON; ``derive()`` rebuilds what follows from parameters.

The hot path (``do_step``, ``get_real``/``set_real``) does no reflection and no logging.
"""
from __future__ import annotations

import json
import math
import traceback
from abc import abstractmethod
from typing import Any, NamedTuple, Optional

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Integer, Real
from xml.etree.ElementTree import Element, SubElement

from .units import BASE_UNITS, is_known_unit, unit_exponents

__all__ = ["UavComponent", "ComponentError", "InitializationFailed", "VariableInfo"]

# Appended to every model description's `description`: what an importer needs to provide.
RUNTIME_NOTE = (
    "Runtime requirement: CPython >= 3.11 (built and tested with 3.11; the bundled Python code, built "
    "with pythonfmu, needs only its standard library). In an importer written in Python (e.g. fmpy) the "
    "FMU uses that interpreter, which must be >= 3.11. In any other host the linux64 binary loads "
    "libpython itself: the library named by $UAVCOSIM_PYTHON_LIBRARY, else the build interpreter's, "
    "else libpython3.11.so.1.0 ... libpython3.14.so.1.0 on the linker path; if none is found fmi2Instantiate logs what "
    "to install and returns NULL. Instantiate with loggingOn=true to receive error messages; a failed "
    "step makes fmi2DoStep return fmi2Discard (details in the log), a failed initialisation fmi2Fatal."
)

# pythonfmu 0.7.0's C++ loader, on every fmi2Instantiate, re-executes the FMU's entry script
# (resources/<slavemodule>.py) with that module's globals and then releases one reference to
# those globals that it never took (Py_DECREF on the borrowed result of PyModule_GetDict). Our
# generated entry scripts (see build.py) hand their globals to keep_loader_globals_alive() on
# every execution, so each instantiation adds the reference it will wrongly release. Without
# this, the second instantiation in a process failed ("module has no attribute ...") or worse.
_LOADER_GLOBALS_REFS: list = []


def keep_loader_globals_alive(module_globals: dict) -> None:
    """Called by the generated FMU entry scripts; see _LOADER_GLOBALS_REFS."""
    _LOADER_GLOBALS_REFS.append(module_globals)


# Our C loader (fmus/loader/uavcosim_loader.c) calls get_real, set_real and do_step of an instance
# directly, past pythonfmu's per-call overhead, once it knows the instance: each instance
# constructed inside pythonfmu's wrapper is left here, in a module of this name in sys.modules
# (shared by every FMU's copy of this file), under the constructing thread's id; the loader's
# fmi2Instantiate takes it out right after pythonfmu returns. Nothing else reads it.
LOADER_REGISTRY = "uavcosim_loader_registry"


def register_with_loader(instance) -> None:
    import sys
    import threading
    import types

    registry = sys.modules.get(LOADER_REGISTRY)
    if registry is None:
        registry = sys.modules.setdefault(LOADER_REGISTRY, types.ModuleType(LOADER_REGISTRY))
    registry.__dict__[threading.get_ident()] = instance


def _compensate_wrapper_release(component) -> None:
    """Take the references pythonfmu 0.7.0's error path will wrongly release.

    When a Python call raises, the wrapper's handle_py_exception() releases the class, the
    instance and the log queue, and fmi2FreeInstance releases them again later: without this
    the class object's reference count goes wrong and a later call (in our tests: freeing
    another instance) crashed the process with SIGSEGV.
    """
    import ctypes

    for obj in (type(component), component, component.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


DEFAULT_STEP = 0.005
DEFAULT_STOP = 30.0

# CoSimulation capability flags written to modelDescription.xml (see build.py for the reasoning).
MODEL_OPTIONS = {
    "needsExecutionTool": False,
    "canHandleVariableCommunicationStepSize": True,
    "canInterpolateInputs": False,
    "canBeInstantiatedOnlyOncePerProcess": False,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}


# Physical bounds of Real parameters: key -> (model description min, what the message says).
# FMI's min is inclusive, so "> 0" is written as the smallest positive double.
BOUNDS = {">0": (math.nextafter(0.0, 1.0), "a finite number > 0"), ">=0": (0.0, "a finite number >= 0")}


class ComponentError(Exception):
    """A component-level failure with a message meant for the user (bad parameter, NaN state...)."""


class InitializationFailed(Exception):
    """Raised out of exit_initialization_mode after the reason was logged (-> fmi2Fatal)."""


class VariableInfo(NamedTuple):
    """One declared variable, as build and documentation code see it."""

    name: str
    type: str  # "Real" | "Integer"
    causality: str  # "parameter" | "input" | "output"
    variability: str  # "fixed" | "tunable" | "continuous"
    initial: Optional[str]  # "exact" | "calculated" | None (inputs)
    unit: Optional[str]  # None for Integer
    description: str
    start: Any
    depends_on: Optional[tuple[str, ...]]  # outputs only; None = depends on all inputs
    value_reference: int


class UavComponent(Fmi2Slave):
    """Base class of all uavcosim components (see the module docstring for the contract)."""

    description: str = ""
    default_step: float = DEFAULT_STEP
    default_stop: float = DEFAULT_STOP

    log_categories = dict(Fmi2Slave.log_categories)
    log_categories["logDebug"] = "Tracebacks of unexpected exceptions (with status OK)."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._decls: list[VariableInfo] = []
        self._by_name: dict[str, VariableInfo] = {}
        self._real_names: dict[int, str] = {}
        self._int_names: dict[int, str] = {}
        self._real_settable: dict[int, str] = self._real_names  # until initialisation ends
        self._int_settable: dict[int, str] = self._int_names
        self._initialized = False
        self._answer_in_initialisation(True)
        self._failure: Optional[str] = None
        # Non-finite values set through FMI, name -> value: checked once per step/initialisation
        # here, so components need no per-input checks on their hot path.
        self._nonfinite: dict[str, float] = {}
        self.start_time = 0.0  # set by fmi2SetupExperiment
        self._bounds: dict[str, str] = {}  # Real parameter -> key of BOUNDS
        self._int_ranges: dict[str, tuple[int, int]] = {}  # Integer parameter -> (min, max)
        # pythonfmu's C++ wrapper passes its logger handle; plain Python instantiation does not.
        self._in_wrapper = "logger" in kwargs
        if self._in_wrapper:
            register_with_loader(self)

    # ------------------------------------------------------------------ declarations
    def parameter(self, name: str, start: float, unit: str, description: str, *, tunable: bool = False,
                  bound: Optional[str] = None) -> None:
        """Declare a Real parameter (variability fixed, or tunable; initial exact).

        ``bound`` (">0" or ">=0") is a physical bound: written to the model description as ``min``
        and checked at initialisation, with a message naming the parameter.
        """
        self._declare(name, "Real", "parameter", "tunable" if tunable else "fixed", "exact",
                      unit, description, self._real_start(name, start), None)
        if bound is not None:
            if bound not in BOUNDS:
                self.fail(f"{type(self).__name__}: parameter {name!r}: bound must be one of {sorted(BOUNDS)}, got {bound!r}")
            self._bounds[name] = bound

    def integer_parameter(self, name: str, start: int, description: str, *, tunable: bool = False,
                          allowed: Optional[tuple[int, int]] = None) -> None:
        """Declare an Integer parameter (variability fixed, or tunable; initial exact);
        ``allowed`` = (min, max), written to the model description and checked at initialisation."""
        if isinstance(start, bool) or not isinstance(start, int):
            self.fail(f"integer parameter {name!r}: start must be an int, got {start!r}")
        self._declare(name, "Integer", "parameter", "tunable" if tunable else "fixed", "exact",
                      None, description, int(start), None)
        if allowed is not None:
            self._int_ranges[name] = (int(allowed[0]), int(allowed[1]))

    def input(self, name: str, start: float, unit: str, description: str) -> None:
        """Declare a Real input (variability continuous)."""
        self._declare(name, "Real", "input", "continuous", None, unit, description,
                      self._real_start(name, start), None)

    def output(self, name: str, start: float, unit: str, description: str,
               depends_on: Optional[tuple[str, ...]] = None) -> None:
        """Declare a Real output (variability continuous, initial calculated).

        ``start`` is the attribute's value until ``compute_outputs``/``step`` sets it (it is not
        written to the model description: outputs are calculated at initialisation).
        ``depends_on``: the inputs that reach this output algebraically -- after
        ``do_step(t_k, h)`` (and after ``compute_outputs`` at initialisation) the output is a
        function of these inputs' values at t_k, e.g. a sampled controller's command. ``()`` for
        outputs that are states or functions of time only (plant, trajectory). ``None`` (the
        default) means "all inputs", the FMI default; importers then treat the output as
        feedthrough, so declare it explicitly.
        """
        if depends_on is not None:
            if isinstance(depends_on, str):
                depends_on = (depends_on,)
            depends_on = tuple(depends_on)
        self._declare(name, "Real", "output", "continuous", "calculated", unit, description,
                      self._real_start(name, start), depends_on)

    def _real_start(self, name: str, start: Any) -> float:
        if isinstance(start, bool) or not isinstance(start, (int, float)):
            self.fail(f"variable {name!r}: start must be a number, got {start!r}")
        return float(start)

    def _declare(self, name, type_, causality, variability, initial, unit, description, start, depends_on):
        cls = type(self).__name__
        if not isinstance(name, str) or not name.isidentifier():
            self.fail(f"{cls}: variable name {name!r} is not a Python identifier")
        if name in self._by_name:
            self.fail(f"{cls}: variable {name!r} declared twice")
        if hasattr(self, name):
            self.fail(f"{cls}: variable name {name!r} clashes with an existing attribute of the component")
        if not isinstance(description, str) or not description.strip():
            self.fail(f"{cls}: variable {name!r} needs a non-empty description")
        if type_ == "Real" and not is_known_unit(unit):
            self.fail(f"{cls}: variable {name!r}: unknown unit {unit!r} (expected e.g. 'm/s2', "
                      f"'kg.m2', 'N.m.s', '1'; symbols and grammar: uavcosim_fmus/components/units.py)")
        setattr(self, name, start)
        kw = dict(causality=Fmi2Causality[causality], variability=Fmi2Variability[variability],
                  description=description)
        if initial is not None:
            kw["initial"] = Fmi2Initial[initial]
        var = (Real if type_ == "Real" else Integer)(name, **kw)
        self.register_variable(var, nested=False)
        vr = var.value_reference
        info = VariableInfo(name, type_, causality, variability, initial, unit, description, start,
                            depends_on, vr)
        self._decls.append(info)
        self._by_name[name] = info
        (self._real_names if type_ == "Real" else self._int_names)[vr] = name

    # ------------------------------------------------------------------ enumeration
    def variables(self) -> list[VariableInfo]:
        """The declared variables in value-reference order, with their start values as declared."""
        self._check_declarations()
        return list(self._decls)

    @classmethod
    def interface(cls) -> list[VariableInfo]:
        """``variables()`` of a throw-away instance (no FMI importer needed)."""
        return cls(instance_name=f"{cls.__name__}_interface").variables()

    def _check_declarations(self) -> None:
        cls = type(self).__name__
        inputs = {v.name for v in self._decls if v.causality == "input"}
        for v in self._decls:
            for dep in v.depends_on or ():
                if dep not in inputs:
                    self.fail(f"{cls}: output {v.name!r} depends_on {dep!r}, which is not a declared input "
                              f"(inputs: {', '.join(sorted(inputs)) or 'none'})")
        if not any(v.causality == "output" for v in self._decls):
            self.fail(f"{cls}: declares no outputs")

    @property
    def failure(self) -> Optional[str]:
        """Why this instance failed (the logged message), or None. Handy in component tests:
        do_step returns False instead of raising."""
        return self._failure

    # ------------------------------------------------------------------ helpers for components
    def fail(self, message: str) -> None:
        """Abort the current step / initialisation with ``message`` (raises ComponentError)."""
        raise ComponentError(message)

    def require_finite(self, *names: str) -> None:
        """Raise ComponentError naming the first of ``names`` whose value is NaN or infinite."""
        isfinite = math.isfinite
        for name in names:
            value = getattr(self, name)
            if not isfinite(value):
                raise ComponentError(f"{name} is not finite: {value!r}")

    def _check_bounds(self) -> None:
        """Fail naming the first parameter outside its declared bound or range."""
        for name, bound in self._bounds.items():
            value = getattr(self, name)
            low, text = BOUNDS[bound]
            if not (math.isfinite(value) and value >= low):
                self.fail(f"parameter {name} must be {text}, got {value!r}")
        for name, (low, high) in self._int_ranges.items():
            value = getattr(self, name)
            if not low <= value <= high:
                allowed = f"{low} or {high}" if high == low + 1 else f"in {low}..{high}"
                self.fail(f"parameter {name} must be {allowed}, got {value!r}")

    # ------------------------------------------------------------------ overridables
    def check_parameters(self) -> None:
        """Validate parameters; called at exit_initialization_mode. Call self.fail(...) on error."""

    def derive(self) -> None:
        """Build what follows from the parameters alone (at initialisation, and again after an
        FMU state is restored, since such values are not part of the state)."""

    def compute_outputs(self) -> None:
        """Set outputs from the current inputs/state without advancing time (at initialisation)."""

    @abstractmethod
    def step(self, t: float, h: float) -> None:
        """Advance from t to t + h (one communication step)."""

    # ------------------------------------------------------------------ FMI entry points
    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        self.start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._initial_outputs()
        except BaseException as exc:  # noqa: BLE001 -- every failure must become a message
            message = self._record_failure("initialisation", None, exc)
            if self._in_wrapper:
                _compensate_wrapper_release(self)
            raise InitializationFailed(message) from None
        self._initialized = True
        self._set_settable()

    def _answer_in_initialisation(self, on: bool) -> None:
        """FMI 2.0: a value read in Initialization Mode is computed from the parameters and inputs set
        so far. Engines that propagate initial values (libcosim, Ecos: rounds of get, transfer, set
        before fmi2ExitInitializationMode) read outputs there; with what ``__init__`` declared they
        would start the next component from stale values (docs/external-tools.md, "Initial
        values"). Until initialisation ends, instance attributes stand in for the class's hot-path
        getters; afterwards they are removed, so stepping pays nothing."""
        d = self.__dict__
        if on:
            d["get_real"] = self._get_real_in_initialisation
            d["get_integer"] = self._get_integer_in_initialisation
        else:
            d.pop("get_real", None)
            d.pop("get_integer", None)

    def _initial_outputs(self) -> None:
        """Check what was set, then the outputs for the current parameters and inputs."""
        self._check_nonfinite()
        self._check_bounds()
        self.check_parameters()
        self.derive()
        self.compute_outputs()

    def _outputs_so_far(self) -> None:
        try:
            self._initial_outputs()
        except BaseException:  # noqa: BLE001 -- exit_initialization_mode runs the same and reports it
            pass

    def _get_real_in_initialisation(self, vrs):
        self._outputs_so_far()
        return type(self).get_real(self, vrs)

    def _get_integer_in_initialisation(self, vrs):
        self._outputs_so_far()
        return type(self).get_integer(self, vrs)

    def _set_settable(self) -> None:
        """After initialisation, fixed parameters can no longer be set."""
        self._answer_in_initialisation(not self._initialized)
        if not self._initialized:
            self._real_settable, self._int_settable = self._real_names, self._int_names
            return
        fixed = {v.value_reference for v in self._decls if v.variability == "fixed"}
        self._real_settable = {vr: n for vr, n in self._real_names.items() if vr not in fixed}
        self._int_settable = {vr: n for vr, n in self._int_names.items() if vr not in fixed}

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failure is not None:
            self._log_error(f"do_step(t={current_time:g}) refused: this instance failed earlier "
                            f"({self._failure}); reset or free it")
            return False
        try:
            if self._nonfinite:
                self._check_nonfinite()
            self.step(current_time, step_size)
        except BaseException as exc:  # noqa: BLE001 -- an escaping exception means fmi2Fatal/crash
            self._record_failure("step", current_time, exc)
            return False
        return True

    # Faster than pythonfmu's generic versions (no per-value isinstance/lambda/getattr): every
    # variable is a plain instance attribute (_declare refuses names the class already defines),
    # so the instance __dict__ is accessed directly. Values are returned as stored; the wrapper
    # converts with PyFloat_AsDouble. An invalid reference is logged and raised (-> fmi2Fatal);
    # setting a fixed parameter after initialisation is logged and marks the instance failed.
    def get_real(self, vrs):
        d = self.__dict__
        names = self._real_names
        try:
            return [float(d[names[vr]]) for vr in vrs]
        except KeyError as exc:
            self._bad_reference("get_real", "Real", exc)
        except (TypeError, ValueError):
            return self._get_bad_values(vrs, names, float, math.nan)

    def set_real(self, vrs, values):
        d = self.__dict__
        names = self._real_settable
        isfinite = math.isfinite
        for vr, value in zip(vrs, values):
            name = names.get(vr)
            if name is None:
                self._refuse_set("set_real", "Real", vr, value)
            else:
                d[name] = value
                if not isfinite(value):
                    self._nonfinite[name] = value
                elif self._nonfinite:
                    self._nonfinite.pop(name, None)

    def _check_nonfinite(self) -> None:
        """Fail naming the first variable set to NaN or +-inf (and still holding it)."""
        for name, value in self._nonfinite.items():
            kind = self._by_name[name].causality
            raise ComponentError(f"{kind} {name} is not finite: {value!r}")

    def get_integer(self, vrs):
        d = self.__dict__
        names = self._int_names
        try:
            return [int(d[names[vr]]) for vr in vrs]
        except KeyError as exc:
            self._bad_reference("get_integer", "Integer", exc)
        except (TypeError, ValueError, OverflowError):
            return self._get_bad_values(vrs, names, int, 0)

    def set_integer(self, vrs, values):
        d = self.__dict__
        names = self._int_settable
        for vr, value in zip(vrs, values):
            name = names.get(vr)
            if name is None:
                self._refuse_set("set_integer", "Integer", vr, value)
            else:
                d[name] = int(value)

    # ------------------------------------------------------------------ failure reporting
    def _where(self, time: Optional[float]) -> str:
        at = "initialisation" if time is None else f"t={time:g}"
        return f"{type(self).__name__} instance {self.instance_name!r} at {at}"

    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: Optional[str] = None, debug=None) -> None:
        # pythonfmu's wrapper hands the text to the FMI logger as its printf format: a '%' in it
        # (an instance name, a value) would read arguments that are not there.
        super().log(msg.replace("%", "%%"), status, category)

    def _log_error(self, message: str) -> None:
        self.log(message, Fmi2Status.error)

    def _record_failure(self, phase: str, time: Optional[float], exc: BaseException) -> str:
        if isinstance(exc, ComponentError):
            reason = str(exc)
        else:
            reason = f"unexpected {type(exc).__name__} in {phase}: {exc}"
            frames = traceback.extract_tb(exc.__traceback__)
            if frames:
                last = frames[-1]
                reason += f" (raised at {last.filename.rsplit('/', 1)[-1]}:{last.lineno} in {last.name})"
        message = f"{self._where(time)}: {reason}"
        self._failure = message
        self._log_error(message)
        if not isinstance(exc, ComponentError):
            tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
            self.log(tb, Fmi2Status.ok, "logDebug")
        return message

    def _get_bad_values(self, vrs, names, convert, substitute):
        """A variable holds something that is not a number: fail the instance, never raise."""
        d = self.__dict__
        values = []
        for vr in vrs:
            try:
                values.append(convert(d[names[vr]]))
            except (TypeError, ValueError, OverflowError):
                value = d[names[vr]]
                message = (f"{type(self).__name__} instance {self.instance_name!r}: variable "
                           f"{names[vr]!r} holds {value!r} ({type(value).__name__}), not a number; "
                           f"returned {substitute!r} and marked the instance failed")
                if self._failure is None:
                    self._failure = message
                self._log_error(message)
                values.append(substitute)
        return values

    def _refuse_set(self, function: str, type_: str, vr: int, value: Any) -> None:
        name = (self._real_names if type_ == "Real" else self._int_names).get(vr)
        if name is None:
            self._bad_reference(function, type_, KeyError(vr))
        message = (f"{type(self).__name__} instance {self.instance_name!r}: parameter {name!r} has "
                   f"variability 'fixed' and cannot be set after initialisation (got {value!r}); "
                   f"the instance is marked failed")
        self._failure = message
        self._log_error(message)

    def _bad_reference(self, function: str, type_: str, exc: KeyError):
        self._raise_to_wrapper(f"{type(self).__name__} instance {self.instance_name!r}: {function}: value "
                               f"reference {exc.args[0]!r} is not a {type_} variable of this FMU")

    def _raise_to_wrapper(self, message: str):
        """Log ``message`` and raise it (-> fmi2Fatal), compensating the wrapper's error path."""
        self._log_error(message)
        if self._in_wrapper:
            _compensate_wrapper_release(self)
        raise TypeError(message) from None

    # ------------------------------------------------------------------ FMU state
    # pythonfmu's wrapper calls these for fmi2Get/Set/Free/Serialize/DeSerializeFMUstate. The
    # state is every declared variable, the private attributes named by ``state_attributes``
    # (integrators, estimates, filters: tuples of floats or floats) and the base's own flags;
    # what ``derive`` builds from parameters is rebuilt on restore. Values are stored as they are
    # (immutable), and serialised as JSON, whose float text round-trips exactly.
    state_attributes: tuple[str, ...] = ()
    STATE_FORMAT = 1

    def _get_fmu_state(self) -> dict:
        d = self.__dict__
        return {
            "format": self.STATE_FORMAT, "class": type(self).__name__, "build": self._build_name(),
            "variables": {v.name: d[v.name] for v in self._decls},
            "private": {a: d.get(a) for a in self.state_attributes},
            "base": {"initialized": self._initialized, "failure": self._failure,
                     "nonfinite": dict(self._nonfinite), "start_time": self.start_time},
        }

    def _set_fmu_state(self, state: dict) -> None:
        try:
            self._restore(state)
        except Exception as exc:  # noqa: BLE001 -- a bad state must become a message, not a crash
            self._raise_to_wrapper(f"{type(self).__name__} instance {self.instance_name!r}: cannot restore "
                                   f"the FMU state: {exc}")

    def _restore(self, state: dict) -> None:
        if not isinstance(state, dict) or state.get("format") != self.STATE_FORMAT:
            raise ValueError(state.get("invalid") if isinstance(state, dict) and "invalid" in state
                             else f"not a state of format {self.STATE_FORMAT} written by this FMU")
        if state.get("class") != type(self).__name__ or state.get("build") != self._build_name():
            raise ValueError(f"it was saved by {state.get('class')!r} of build {state.get('build')!r}, "
                             f"this is {type(self).__name__!r} of build {self._build_name()!r}")
        names = [v.name for v in self._decls]
        if sorted(state["variables"]) != sorted(names) or sorted(state["private"]) != sorted(self.state_attributes):
            raise ValueError("its variables differ from this FMU's")
        d = self.__dict__
        d.update(state["variables"])
        for name, value in state["private"].items():
            d[name] = _as_tuples(value)
        base = state["base"]
        self._initialized, self._failure = bool(base["initialized"]), base["failure"]
        self._nonfinite, self.start_time = dict(base["nonfinite"]), float(base["start_time"])
        self._set_settable()
        if self._initialized:
            self.derive()

    @classmethod
    def _build_name(cls) -> str:
        """The package this class was imported from: inside an FMU, unique to that build."""
        return cls.__module__.split(".")[0]

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state, separators=(",", ":")).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        # Never raises (the wrapper's error path needs an instance): _restore reports the problem.
        try:
            return json.loads(bytes(data).decode("utf-8"))
        except (ValueError, TypeError) as exc:
            return {"invalid": f"the serialised state is not valid ({type(exc).__name__}: {exc})"}

    # ------------------------------------------------------------------ model description
    def to_xml(self, model_options: Optional[dict] = None) -> Element:
        """pythonfmu's model description plus units, descriptions, dependencies and flags.

        Used by pythonfmu's builder (fmus/build.py drives it); never called at run time.
        """
        self._check_declarations()
        options = dict(MODEL_OPTIONS)
        options.update(model_options or {})
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=float(self.default_stop),
                                                    step_size=float(self.default_step))
        root = super().to_xml(options)
        cls = type(self)
        base = (cls.description or "").strip()
        if base and not base.endswith((".", "!", "?")):
            base += "."
        root.set("description", f"{base} {RUNTIME_NOTE}".strip())
        root.set("generationTool", f"{root.get('generationTool')} via uavcosim_fmus.build")

        # UnitDefinitions go right after CoSimulation (FMI 2.0 element order).
        used = sorted({v.unit for v in self._decls if v.unit is not None})
        units_el = Element("UnitDefinitions")
        for unit in used:
            u = SubElement(units_el, "Unit", name=unit)
            exps = unit_exponents(unit)
            SubElement(u, "BaseUnit", {b: str(exps[b]) for b in BASE_UNITS if exps.get(b)})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, units_el)

        # One ScalarVariable per declaration, in value-reference order.
        scalar_vars = list(root.find("ModelVariables"))
        assert len(scalar_vars) == len(self._decls)
        for info, sv in zip(self._decls, scalar_vars):
            assert sv.get("name") == info.name
            if info.type == "Real":
                real = sv.find("Real")
                real.set("unit", info.unit)
                if real.get("start") is not None:
                    # pythonfmu writes "%.16g", which does not round-trip about a quarter of all
                    # doubles (9.8 -> "9.800000000000001"); repr() is the shortest exact form.
                    real.set("start", repr(float(info.start)))
                if info.name in self._bounds:
                    real.set("min", repr(BOUNDS[self._bounds[info.name]][0]))
            elif info.name in self._int_ranges:
                integer = sv.find("Integer")
                low, high = self._int_ranges[info.name]
                integer.set("min", str(low))
                integer.set("max", str(high))

        # ModelStructure: Outputs and InitialUnknowns with dependencies (indices are 1-based).
        index = {v.name: v.value_reference + 1 for v in self._decls}
        parameters = [index[v.name] for v in self._decls if v.causality == "parameter"]
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs_el = SubElement(structure, "Outputs")
        initial_el = SubElement(structure, "InitialUnknowns")
        for v in self._decls:
            if v.causality != "output":
                continue
            out = SubElement(outputs_el, "Unknown", index=str(index[v.name]))
            ini = SubElement(initial_el, "Unknown", index=str(index[v.name]))
            if v.depends_on is None:
                continue  # attribute absent = depends on all knowns (FMI default)
            deps = sorted(index[d] for d in v.depends_on)
            _set_dependencies(out, deps)
            # At initialisation an output may also depend on any parameter (we do not know which).
            _set_dependencies(ini, sorted(set(deps) | set(parameters)))
        return root


def _as_tuples(value):
    """JSON gives lists where the state held tuples."""
    return tuple(_as_tuples(v) for v in value) if isinstance(value, list) else value


def _set_dependencies(element: Element, deps: list[int]) -> None:
    element.set("dependencies", " ".join(map(str, deps)))
    element.set("dependenciesKind", " ".join("dependent" for _ in deps))
