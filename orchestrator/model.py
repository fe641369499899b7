"""The scenario model: what a validated scenario is, as dataclasses, and the format's constants.

Built only by :mod:`uavcosim.load` (from a TOML file or an SSP package, after overrides); read
by everything downstream. Nothing here reads files or touches an FMU.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .problems import file_of, key_text

DEFAULT_STEP = 0.005
DEFAULT_DIVERGENCE_BOUND = 1e9
MAX_STEPS = 10**9  # macro steps of one run: at tens of microseconds per step, beyond a day of wall time
LARGE_OUTPUT_BYTES = 100e6  # results.csv larger than this: validate and run say how large it will be
OUTPUT_LIMIT_BYTES = 1e9  # larger than this: refused unless asked (--allow-large-output)
COUPLINGS = ("gauss-seidel", "jacobi")
STEP_LEVELS = (10.0, 90.0)  # [[metrics.step_response]] rise levels by default, % of the step (Table 7's)
ISOLATIONS = ("none", "process")  # where a component's FMU runs: in the run's process, or in its own worker

# fault type -> {parameter: default}; the one home of fault parameters and their defaults
# (None: no default, the scenario must give it). Used by validation, the fault types and SSP export.
FAULT_TYPES: dict[str, dict[str, Any]] = {
    "gain": {"k": 1.0},
    "bias": {"b": 0.0},
    "stuck": {"value": None},
    "drift": {"rate": 0.0},
    "noise": {"sigma": 0.0},
    "delay": {"steps": None, "delay": None},
    "dropout": {"probability": 1.0},
}
FAULT_COMMON_KEYS = ("name", "target", "type", "start", "end", "events", "seed")


def default_fault_name(ftype: str, target: str) -> str:
    """A fault's name when the scenario gives none (overrides address faults by name)."""
    return f"{ftype}@{target}"


def is_multiple(x: float, h: float) -> bool:
    """``x`` is a whole number (>= 1) of steps ``h`` (to 1e-9 relative)."""
    n = round(x / h)
    return n >= 1 and abs(x - n * h) <= 1e-9 * max(abs(x), h)


def start_value_ok(v: Any) -> bool:
    return isinstance(v, (bool, int, float, str)) and not (isinstance(v, float) and not math.isfinite(v))



@dataclass
class VarRef:
    """``component.variable`` as written in the scenario (variable may be a role name)."""

    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"

    @classmethod
    def parse(cls, text: str) -> VarRef | None:
        text = text.strip()
        if "." not in text:
            return None
        comp, var = text.split(".", 1)
        comp, var = comp.strip(), var.strip()
        if not comp or not var or re.search(r"\s", comp):
            return None
        return cls(comp, var)


@dataclass
class ComponentSpec:
    name: str
    fmu: str  # as written
    fmu_path: Path | None  # resolved path, or None for a bare built-component name
    builtin: str | None  # bare name (resolved against fmu_dir), or None
    parameters: dict[str, Any] = field(default_factory=dict)
    start: dict[str, Any] = field(default_factory=dict)
    variables: dict[str, str] = field(default_factory=dict)  # role -> FMU name
    units: dict[str, str] = field(default_factory=dict)
    step: float | None = None
    use_default_step: bool = False
    feedthrough: bool | None = None
    source: Path | None = None  # file that defined `fmu`
    isolation: str | None = None  # as written; None: the [simulation] default (Scenario.isolation_of)

    def start_values(self) -> dict[str, Any]:
        values = dict(self.parameters)
        values.update(self.start)
        return values

    def resolve_fmu(self, fmu_dir: Path | str | None = None) -> Path:
        """The FMU file: the scenario's path, or the bare name in the folder of built components
        (:func:`uavcosim.fmu_home.resolve_fmu_dir`)."""
        if self.fmu_path is not None:
            return self.fmu_path
        from .fmu_home import resolve_fmu_dir

        return Path(resolve_fmu_dir(fmu_dir)) / f"{self.builtin}.fmu"


@dataclass
class Connection:
    src: VarRef
    dst: VarRef
    index: int
    text: str

    def __str__(self) -> str:
        return f"{self.src} -> {self.dst}"


@dataclass
class FaultEventSpec:
    time: float
    active: bool
    params: dict[str, Any]


@dataclass
class FaultSpec:
    name: str
    target: str  # as written
    dst: VarRef  # the consumer input
    src: VarRef | None  # producer output if the target was a connection string
    type: str
    params: dict[str, Any]
    start: float | None
    end: float | None
    events: list[FaultEventSpec]
    seed: int
    index: int


@dataclass
class RecordSpec:
    variables: list[str] | None = None  # None: all outputs
    add: list[str] = field(default_factory=list)
    interval: float | None = None  # None: every macro step


@dataclass
class FitnessSpec:
    name: str
    window: tuple[float, float] | None
    pairs: dict[str, tuple[str, str]]  # label -> (reference, actual)


@dataclass
class TrackingSpec:
    name: str
    pairs: dict[str, tuple[str, str]]
    windows: list[tuple[float, float]] | None


@dataclass
class StepResponseSpec:
    """[[metrics.step_response]]: rise and peak times of each pair's step (metrics.step_response)."""

    name: str
    pairs: dict[str, tuple[str, str]]  # label -> (reference, actual)
    start: dict[str, float]  # label -> the step's time (s); every label has one
    end: dict[str, float]  # label -> the window's end (s); absent: the run's end
    levels: tuple[float, ...] = STEP_LEVELS  # rise levels, % of the step


@dataclass
class MetricsSpec:
    fitness: list[FitnessSpec] = field(default_factory=list)
    tracking: list[TrackingSpec] = field(default_factory=list)
    final: list[str] = field(default_factory=list)
    step_response: list[StepResponseSpec] = field(default_factory=list)

    def variables(self) -> list[str]:
        out: list[str] = []
        for f in self.fitness:
            for a, b in f.pairs.values():
                out += [a, b]
        for t in self.tracking:
            for a, b in t.pairs.values():
                out += [a, b]
        for s in self.step_response:
            for a, b in s.pairs.values():
                out += [a, b]
        out += self.final
        return out


@dataclass
class PlotSpec:
    title: str
    file: str
    panels: list[list[str]]
    true_values: dict[str, float] = field(default_factory=dict)
    window: tuple[float, float] | None = None


POSE_FIELDS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")  # [mavlink] pose, SI, our z-up frame
DEFAULT_POSE = "plant"  # the component whose outputs x .. r are the pose unless [mavlink] pose says otherwise
MAVLINK_NAME_LEN = 10  # NAMED_VALUE_FLOAT's name is char[10]


def parse_mavlink_url(text: str) -> tuple[str, int]:
    """``udpout:HOST:PORT`` -> (HOST, PORT); ValueError saying what was expected."""
    expected = "expected 'udpout:HOST:PORT' (e.g. udpout:127.0.0.1:14550: UDP datagrams sent to a ground station listening there)"
    kind, _, rest = text.partition(":")
    host, _, port = rest.rpartition(":")
    if kind in ("udp", "udpin"):
        raise ValueError(f"{text!r}: '{kind}:' listens for a vehicle; a simulation sends, so {expected}")
    if kind != "udpout" or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ValueError(f"{expected}, got {text!r}" + ("" if not port.isdigit() or 1 <= int(port) <= 65535 else " (ports are 1-65535)"))
    return host.strip("[]"), int(port)


@dataclass
class MavlinkSpec:
    """``[mavlink]`` (and ``run --mavlink``): telemetry to a ground station (docs/live.md)."""

    url: str | None = None  # "udpout:HOST:PORT"; None: no telemetry
    host: str = ""
    port: int = 0
    rate_hz: float = 25.0  # ATTITUDE, LOCAL_POSITION_NED, NAMED_VALUE_FLOAT per simulated second
    pose: dict[str, str] = field(default_factory=lambda: {f: f"{DEFAULT_POSE}.{f}" for f in POSE_FIELDS})
    estimates: dict[str, str] | None = None  # NAMED_VALUE_FLOAT name -> comp.var; None: every output named *_hat
    system_id: int = 1


@dataclass
class Scenario:
    path: Path
    name: str
    description: str
    start_time: float
    stop_time: float
    step: float
    coupling: str
    order: list[str] | None
    divergence_bound: float
    tolerance: float | None
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    faults: list[FaultSpec]
    record: RecordSpec
    metrics: MetricsSpec
    plots: list[PlotSpec]
    files: list[Path] = field(default_factory=list)  # this file and every base it extends
    provenance: dict[tuple, Path] = field(default_factory=dict, repr=False)
    isolation: str = "none"  # [simulation] isolation: the components' default
    step_timeout: float | None = None  # s, bound on each call to an isolated component (None: unbounded)
    realtime: float | None = None  # [simulation] realtime: simulated s per wall s (None: as fast as it goes)
    mavlink: MavlinkSpec = field(default_factory=MavlinkSpec)
    overrides: list[str] = field(default_factory=list)  # as loaded: KEY=VALUE, and --step/--stop-time/--coupling (metrics.json)

    def isolation_of(self, component: str) -> str:
        """Where ``component``'s FMU runs: its own ``isolation``, else the [simulation] default."""
        return self.components[component].isolation or self.isolation

    def force_isolation(self, mode: str) -> None:
        """Every component runs with ``mode`` (``uavcosim run --isolation``), whatever the file says."""
        self.isolation = mode
        for spec in self.components.values():
            spec.isolation = mode

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step))

    def where(self, *key) -> str:
        """``file: key`` for messages about a key of the merged scenario."""
        return f"{file_of(self.provenance, tuple(key), self.path)}: {key_text(key)}"


def is_bare_name(fmu: str) -> bool:
    return not (fmu.endswith(".fmu") or "/" in fmu or "\\" in fmu)

