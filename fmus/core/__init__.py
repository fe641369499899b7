"""Pure-Python core of the paper's equations: no FMI here. SI units throughout."""
