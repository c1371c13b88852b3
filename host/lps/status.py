"""`lps status`: lpsd's version and status fields over the maintenance protocol."""

from __future__ import annotations

import argparse
import json

from lps import device
from lps.ports import add_port_options, open_from_args


def _run(args: argparse.Namespace) -> int:
    with open_from_args(args) as dev:
        info = device.version(dev, timeout=args.timeout)
        fields = device.status(dev, timeout=args.timeout)
    if args.json:
        print(json.dumps({"version": info, "status": fields}, sort_keys=True))
        return 0
    print(f"{info.get('lpsd', '?')} (protocol {info.get('protocol', '?')}) on {args.port}")
    width = max((len(k) for k in fields), default=0)
    for key, value in fields.items():
        print(f"  {key:<{width}}  {value}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "status",
        help="lpsd's version and status (state, beacons, sensor, latency, uptime)",
        description="Ask lpsd for VERSION and STATUS and print the fields.",
    )
    add_port_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.set_defaults(func=_run)
