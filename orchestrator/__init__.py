"""uavcosim: an fmpy co-simulation master for FMI 2.0 Co-Simulation systems (wiring, faults, results)."""
