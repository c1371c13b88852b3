"""`lps ports`: the serial ports of this host, the likely lps unit marked; shared port options.

A port is "likely" when it is a USB-serial adapter of the kinds lps units use (FTDI, Silicon Labs
CP210x, WCH CH340/CH9102, Prolific) or matches a pattern given by --match or $LPS_PORT_MATCH
(a substring of the device, description, hwid or serial number, case-insensitive).
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from typing import Any

from lps import device
from lps.errors import LpsError

# USB vendor IDs of the usual USB-serial bridges, with the chip family they make.
USB_SERIAL_VIDS = {
    0x0403: "FTDI",
    0x10C4: "Silicon Labs CP210x",
    0x1A86: "WCH CH340/CH9102",
    0x067B: "Prolific PL2303",
}
DEFAULT_BAUD = 921600


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str
    hwid: str
    likely: bool
    why: str  # why it is marked likely, else ""


def classify(port: Any, pattern: str | None = None) -> PortInfo:
    """Marks a serial.tools.list_ports entry (anything with device/description/hwid/vid)."""
    text = " ".join(
        str(getattr(port, k, "") or "") for k in ("device", "description", "hwid", "serial_number")
    )
    why = ""
    if pattern and pattern.lower() in text.lower():
        why = f"matches {pattern!r}"
    elif getattr(port, "vid", None) in USB_SERIAL_VIDS:
        why = f"USB-serial ({USB_SERIAL_VIDS[port.vid]})"
    return PortInfo(
        str(port.device), str(port.description or ""), str(port.hwid or ""), bool(why), why
    )


def list_ports(pattern: str | None = None) -> list[PortInfo]:
    """Every serial port, the likely ones first."""
    from serial.tools import list_ports as lp  # pyserial

    infos = [classify(p, pattern) for p in lp.comports()]
    return sorted(infos, key=lambda p: (not p.likely, p.device))


def add_port_options(p: argparse.ArgumentParser, baud: int = DEFAULT_BAUD) -> None:
    """--port (default $LPS_PORT), --baud, --timeout, shared by every command that talks to lpsd."""
    p.add_argument(
        "--port",
        default=os.environ.get("LPS_PORT"),
        help="serial port or pyserial URL (a pty path, socket://host:port); default $LPS_PORT",
    )
    p.add_argument("--baud", type=int, default=baud, help=f"baud rate (default {baud})")
    p.add_argument(
        "--timeout",
        type=float,
        default=device.DEFAULT_TIMEOUT_S,
        help=f"seconds to wait for each reply (default {device.DEFAULT_TIMEOUT_S:g})",
    )


def open_from_args(args: argparse.Namespace) -> Any:
    if not args.port:
        raise LpsError(
            f"lps {args.command} needs --port",
            "e.g. --port /dev/ttyUSB0 (or set LPS_PORT); `lps ports` lists the serial ports",
        )
    return device.open_port(args.port, args.baud)


def _run(args: argparse.Namespace) -> int:
    infos = list_ports(args.match)
    if not infos:
        print("no serial ports found")
        return 1
    for info in infos:
        mark = "*" if info.likely else " "
        extra = f"  <- {info.why}" if info.likely else ""
        print(f"{mark} {info.device:<20} {info.description}  [{info.hwid}]{extra}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "ports",
        help="list serial ports, the likely lps unit marked",
        description="List this host's serial ports; '*' marks a likely lps unit (a USB-serial "
        "adapter, or a port matching --match / $LPS_PORT_MATCH).",
    )
    p.add_argument(
        "--match",
        default=os.environ.get("LPS_PORT_MATCH"),
        help="mark ports whose device, description, hwid or serial contains this text",
    )
    p.set_defaults(func=_run)
