"""The ``shapeplan`` command line.

Subcommands: ``robots``, ``check``. Exit codes: 0 success (every property holds), 1 the
model is valid but a property fails, 2 unusable input (the message on stderr names the
file and the element at fault), 3 an internal error (a bug: please report it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Sequence

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors with exit code 2 and no traceback (as argparse does)."""


def _csv(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of joint names")
    return items


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shapeplan", description="Shape-trajectory planning for underactuated balancing robots.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sub.add_parser("robots", help="list the bundled robots, one name per line")

    check = sub.add_parser("check", help="check properties (i)-(xi) of a robot",
                           description="Check kinetic symmetry and properties (i)-(xi) of METHOD.md for a robot. "
                                       "Exit 0 when all hold, 1 when one fails, 2 when the input is unusable.")
    check.add_argument("target", metavar="TARGET", help="a bundled robot name or a URDF path")
    check.add_argument("--actuated", type=_csv, metavar="J,...", help="actuated joints (overrides transmissions and sidecar)")
    check.add_argument("--spec", metavar="FILE", help="sidecar file (default: <stem>.shapeplan.toml beside the URDF)")
    check.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    return parser


def _cmd_robots(args) -> int:
    from .robots import bundled_robots

    for name in bundled_robots():
        print(name)
    return EXIT_OK


def _cmd_check(args) -> int:
    from .loading import load
    from .properties import check

    system = load(args.target, actuated=args.actuated, spec=args.spec)
    report = check(system)
    if args.json:
        print(json.dumps(report.to_dict()))
    else:
        print(report.table())
    return EXIT_OK if report.holds else EXIT_FAILED


_COMMANDS = {"robots": _cmd_robots, "check": _cmd_check}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    args = _parser().parse_args(argv)
    from .errors import ShapeplanError

    try:
        return _COMMANDS[args.command](args)
    except ShapeplanError as exc:
        print(f"shapeplan: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"shapeplan: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a bug, not bad input: say so, keep the trace behind a switch
        if os.environ.get("SHAPEPLAN_DEBUG"):
            raise
        print(f"shapeplan: internal error: {type(exc).__name__}: {exc} "
              "(this is a bug; rerun with SHAPEPLAN_DEBUG=1 for the traceback and report it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
