"""`lps config get|set|show`: lpsd's run-time parameters over the maintenance protocol.

SET is a write: it unlocks with --unlock-code first (default `lps`, the unit's
`maintenance.unlock_code`). The unit applies a value only when it is valid; a refused value
changes nothing. `show` prints every known parameter (the protocol has no list request, so
the names are the documented ones plus any given with --name).
"""

from __future__ import annotations

import argparse

from lps import device
from lps.errors import LpsError
from lps.ports import add_port_options, open_from_args

KNOWN_PARAMETERS = ("output.rate_hz", "output.talker")


def show(dev, names=KNOWN_PARAMETERS, **kw) -> dict[str, str | None]:
    """name -> value, None for a name this unit does not have."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = device.get(dev, name, **kw)
        except device.DeviceNak as err:
            if err.reason != "UNKNOWN_PARAM":
                raise
            out[name] = None
    return out


def _run(args: argparse.Namespace) -> int:
    kw = {"timeout": args.timeout}
    if args.action in ("get", "set") and not args.name:
        raise LpsError(f"lps config {args.action} needs a parameter name", "e.g. output.rate_hz")
    if args.action == "set" and args.value is None:
        raise LpsError("lps config set needs NAME VALUE", "e.g. output.rate_hz 20")
    with open_from_args(args) as dev:
        if args.action == "get":
            print(device.get(dev, args.name, **kw))
        elif args.action == "set":
            value = device.set(dev, args.name, args.value, unlock_code=args.unlock_code, **kw)
            print(f"{args.name} = {value}")
        else:
            names = list(dict.fromkeys([*KNOWN_PARAMETERS, *(args.names or [])]))
            for name, value in show(dev, names, **kw).items():
                print(f"{name} = {value}" if value is not None else f"{name}: (not on this unit)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "config",
        help="get, set or show lpsd's run-time parameters",
        description="Read or change lpsd's parameters (e.g. output.rate_hz, output.talker).",
    )
    p.add_argument("action", choices=("get", "set", "show"))
    p.add_argument("name", nargs="?", help="the parameter, e.g. output.rate_hz")
    p.add_argument("value", nargs="?", help="set: the new value")
    p.add_argument(
        "--unlock-code",
        default=device.DEFAULT_UNLOCK_CODE,
        help="set: the unit's maintenance.unlock_code (default 'lps')",
    )
    p.add_argument("--name", dest="names", action="append", help="show: one more name (repeatable)")
    add_port_options(p)
    p.set_defaults(func=_run)
