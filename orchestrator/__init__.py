"""uavcosim: an fmpy co-simulation master for FMI 2.0 Co-Simulation systems (wiring, faults, results).

The library API is :mod:`uavcosim.api`; docs/architecture.md describes the modules.
"""

# The library API at the top level, ``uavcosim.run_scenario(...)``, imported when first asked for:
# ``import uavcosim`` (and so every CLI command's start) stays free of it.
_API = ("RunOptions", "RunResult", "load_scenario", "check_scenario", "validate", "run_scenario", "read_checkpoint",
        "with_fmus", "export_ssp", "check_role", "describe_fmu", "fmu_path")


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'uavcosim' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
