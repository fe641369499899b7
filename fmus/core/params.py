"""Parameter sets as data (fmus/params/*.toml), each value with its unit and source in the file."""
from __future__ import annotations

import tomllib
from functools import lru_cache
from pathlib import Path

PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"


@lru_cache(maxsize=None)
def _load(file: str) -> dict:
    with open(PARAMS_DIR / f"{file}.toml", "rb") as fh:
        return tomllib.load(fh)


def vehicle(name: str = "paper") -> dict:
    """Vehicle parameters (SI) from params/vehicle.toml: 'paper' (Table 1 as printed),
    'mambo' (physically consistent rotor) or 'mambo_flight' (the flight test's physical Mambo)."""
    sets = _load("vehicle")
    if name not in sets:
        raise KeyError(f"{PARAMS_DIR / 'vehicle.toml'}: no vehicle set {name!r}; expected one of {sorted(sets)}")
    return {k: v for k, v in sets[name].items() if k != "description"}


def gains(name: str = "gs_5ms") -> dict:
    """Controller gains from params/gains.toml: the [common] table merged with set `name`."""
    sets = _load("gains")
    if name not in sets or name == "common":
        names = sorted(k for k in sets if k != "common")
        raise KeyError(f"{PARAMS_DIR / 'gains.toml'}: no gain set {name!r}; expected one of {names}")
    merged = dict(sets["common"])
    merged.update({k: v for k, v in sets[name].items() if k != "description"})
    return merged
