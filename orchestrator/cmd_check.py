"""``uavcosim check FMU --as ROLE``: does an FMU fit a role, before anything runs?

Reads only the FMU's modelDescription.xml and its file list; the FMU is never loaded. Reports
missing and extra variables, the name mapping that is needed, unit and causality mismatches,
step-size compatibility with the macro step, instantiation limits and whether a binary for this
platform is present. Exit status 0 with warnings only, 1 with any error, 2 for bad arguments.
"""
from __future__ import annotations

import argparse
import sys

from . import api
from .errors import InputError
from .roles import available_roles, load_role


def _pairs(values: list[str] | None, option: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in values or []:
        key, sep, val = item.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or not key or not val:
            raise InputError(f"{option} {item!r}: expected NAME=VALUE")
        if key in out and out[key] != val:
            raise InputError(f"{option}: {key!r} given twice ({out[key]!r} and {val!r})")
        out[key] = val
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("fmu", metavar="FMU", help="path of the .fmu (or of an extracted FMU directory)")
    parser.add_argument("--as", dest="role", required=True, metavar="ROLE",
                        help=f"role to check against: {', '.join(available_roles())}")
    parser.add_argument("--map", dest="mapping", action="extend", nargs="+", metavar="ROLE=FMU_NAME",
                        help="use FMU variable FMU_NAME for the role's variable ROLE (repeatable)")
    parser.add_argument("--unit", dest="units", action="extend", nargs="+", metavar="NAME=UNIT",
                        help="unit of a variable the FMU declares none for, as the scenario's units table "
                             "(NAME: FMU or role name; repeatable)")
    parser.add_argument("--step", type=float, default=0.005, metavar="H",
                        help="macro (communication) step of the master in s (default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    if not args.step > 0:
        raise InputError(f"--step {args.step}: must be > 0")
    role = load_role(args.role)
    mapping = _pairs(args.mapping, "--map")
    units = _pairs(args.units, "--unit")
    problems = api.check_role(args.fmu, args.role, mapping=mapping, units=units, macro_step=args.step)

    out = sys.stdout
    print(f"{args.fmu} as {role.name} (macro step {args.step:g} s)", file=out)
    for p in sorted(problems, key=lambda p: p.severity != "error"):  # stable: errors first
        print(f"  {p}", file=out)

    suggestions = {p.variable: p.suggestion for p in problems if p.kind == "missing" and p.suggestion}
    if suggestions:
        print("suggested mapping (check each): --map " + " ".join(f"{k}={v}" for k, v in suggestions.items()),
              file=out)
        items = ", ".join(f'{k} = "{v}"' for k, v in suggestions.items())
        print(f"  in the scenario's [components.NAME]: variables = {{ {items} }}", file=out)
    no_unit = [p for p in problems if p.kind == "no-unit"]
    if no_unit:
        items = ", ".join(
            f'{_key(p.fmu_variable)} = "{role.variable(p.variable).unit}"' for p in no_unit)
        print(f"units to declare (if these are the FMU's units) in the scenario's [components.NAME]: "
              f"units = {{ {items} }}", file=out)

    n_err = sum(p.severity == "error" for p in problems)
    n_warn = len(problems) - n_err
    verdict = "FAIL" if n_err else "OK"
    print(f"{verdict}: {n_err} error(s), {n_warn} warning(s)", file=out)
    return 1 if n_err else 0


def _key(name: str) -> str:
    return name if name.replace("_", "").replace("-", "").isalnum() else f'"{name}"'


def main(argv: list[str] | None = None) -> int:
    """Run this subcommand alone (``python -m uavcosim.cmd_check``)."""
    parser = argparse.ArgumentParser(prog="uavcosim check", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except InputError as exc:
        print(f"uavcosim check: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
