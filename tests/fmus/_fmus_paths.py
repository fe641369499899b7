"""Paths and names shared by tests/fmus (a module with a unique name: `conftest` is ambiguous
when pytest collects several test folders at once)."""
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
TOY_COMPONENTS = {"ToyGain": "uavcosim_test_toy:ToyGain"}
MODIFIED_PD = {"PositionPD": "uavcosim_test_modified_pd:PositionPD"}  # thrust + 1 mN, fails at t >= 2 s
