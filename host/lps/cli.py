"""The `lps` command: a thin argparse layer over the library, one module per subcommand.

A subcommand module exposes `register(subparsers)`, which adds its parser and sets `func`
(taking the parsed arguments, returning the exit code). To add a subcommand, write the module
and add its name to SUBCOMMAND_MODULES: that one line is all the wiring there is.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from lps import __version__
from lps.errors import LpsError

# One line per subcommand, in the order `lps --help` lists them.
SUBCOMMAND_MODULES: list[str] = [
    "lps.survey",
    "lps.plan",
    "lps.analyze",
    "lps.beacon",
    "lps.ports",
    "lps.status",
    "lps.config",
    "lps.flash",
    "lps.log",
    "lps.export",
    "lps.calibrate",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lps", description="lps host tools")
    parser.add_argument("--version", action="version", version=f"lps {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except LpsError as err:
        print(f"lps: error: {err.message}", file=sys.stderr)
        if err.hint:
            print(f"lps: hint: {err.hint}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("lps: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
