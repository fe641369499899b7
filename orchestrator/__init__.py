"""uavcosim: an fmpy co-simulation master for FMI 2.0 Co-Simulation systems (wiring, faults, results).

The library API is :mod:`uavcosim.api`; docs/architecture.md describes the modules.
"""
