"""beacond's control interface from the host, and decoding of its simulated GPIO output.

Library first: every function takes an open serial-like object (anything with `write(bytes)` and
`readline() -> bytes`, e.g. `serial.serial_for_url(...)`, or a wrapper over a subprocess' pipes).
The protocol is docs/protocol.md, "beacond control interface": one request line, one reply line
starting with `ok` or `err`.
"""

from __future__ import annotations

import argparse
from collections import Counter
from collections.abc import Iterable
from pathlib import Path

from lps.codebook import Codebook
from lps.errors import LpsError

MODES = ("run", "steady", "off", "walk", "selftest")


def request(port, line: str) -> str:
    """Sends one request and returns the reply after `ok` (raises LpsError for `err`)."""
    if "\n" in line or "\r" in line:
        raise LpsError(f"request {line!r} spans lines", "send one request at a time")
    port.write((line + "\n").encode("ascii"))
    reply = port.readline()
    if not reply:
        raise LpsError(f"no reply from beacond to {line!r}", "is beacond running on that port?")
    text = reply.decode("ascii", errors="replace").rstrip("\r\n")
    if text == "ok" or text.startswith("ok "):
        return text[3:]
    if text.startswith("err"):
        raise LpsError(f"beacond refused {line!r}: {text[4:]}")
    raise LpsError(f"unexpected reply from beacond: {text!r}", "check the port and baud rate")


def _fields(text: str) -> dict[str, str]:
    return dict(item.split("=", 1) for item in text.split() if "=" in item)


def status(port) -> dict[str, str]:
    """mode, lines, chip, gpio, chip_period_ns, period_ns, sched, mlock, uptime_s, ids."""
    return _fields(request(port, "status"))


def stats(port) -> dict[str, float]:
    """edges, missed and the wake-up lateness percentiles (late_*_us) since start."""
    return {k: float(v) for k, v in _fields(request(port, "stats")).items()}


def set_mode(port, mode: str) -> str:
    if mode not in MODES:
        raise LpsError(f"unknown mode {mode!r}", f"one of {', '.join(MODES)}")
    return request(port, f"mode {mode}")


def reload(port) -> str:
    return request(port, "reload")


def read_sim_output(lines: Iterable[str]) -> list[tuple[int, int, int]]:
    """Parses `<t_ns> <line_offset> <0|1>` records of `beacond --gpio sim:PATH`."""
    records = []
    for number, text in enumerate(lines, 1):
        parts = text.split()
        if not parts:
            continue
        if len(parts) != 3 or parts[2] not in ("0", "1"):
            raise LpsError(f"sim output line {number}: {text.strip()!r}", "expected t_ns line 0|1")
        records.append((int(parts[0]), int(parts[1]), int(parts[2])))
    return records


def decode_sim_output(
    records: list[tuple[int, int, int]],
    chip_period_ns: int,
    book: Codebook | None = None,
    active_low: bool = False,
) -> dict[int, int | None]:
    """Line offset -> the beacon ID its waveform blinks (None if it decodes to nothing).

    The initial-state records (one per line, all at the first timestamp) are the safe state;
    chips are sampled mid-chip from the first transition on, every whole period is decoded, and
    the most frequent ID wins (a real-clock stall can spoil one period, never all).
    """
    book = book or Codebook()
    n = book.length_chips
    if not records:
        raise LpsError("empty sim output")
    t_first = records[0][0]
    lines = sorted({r[1] for r in records})
    initial = {r[1]: r[2] for r in records if r[0] == t_first}
    edges = [r for r in records if r[0] > t_first]
    if not edges:
        raise LpsError("the sim output has no transitions", "was the mode run?")
    t_ref = edges[0][0]
    t_last = records[-1][0]
    periods = int((t_last - t_ref) // (n * chip_period_ns))
    if periods < 1:
        raise LpsError("the sim output is shorter than one code period", "run beacond longer")
    result: dict[int, int | None] = {}
    for line in lines:
        series = [(t, level) for t, off, level in records if off == line and t > t_first]
        level, k = initial.get(line, 0), 0
        votes: Counter[int] = Counter()
        for p in range(periods):
            chips = []
            for j in range(n):
                t = t_ref + (p * n + j + 0.5) * chip_period_ns
                while k < len(series) and series[k][0] <= t:
                    level = series[k][1]
                    k += 1
                chips.append(level ^ int(active_low))
            match = book.decode(chips)
            if match is not None:
                votes[match.id] += 1
        result[line] = votes.most_common(1)[0][0] if votes else None
    return result


def _open_port(url: str, baud: int):
    import serial  # pyserial: imported here so the library part needs no serial port

    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=2.0)
    except (serial.SerialException, ValueError) as err:
        raise LpsError(
            f"cannot open {url}: {err}", "a device path, pty, socket:// or rfc2217://"
        ) from err


def _run(args: argparse.Namespace) -> int:
    if args.action == "bench":
        from lps import beacon_bench

        return beacon_bench.run_cli(args)
    if args.action == "decode-sim":
        if not args.file or not args.chip_period_ns:
            raise LpsError("decode-sim needs FILE and --chip-period-ns")
        records = read_sim_output(Path(args.file).read_text().splitlines())
        decoded = decode_sim_output(records, args.chip_period_ns, active_low=args.active_low)
        for line, beacon_id in decoded.items():
            print(f"line {line}: {'undecodable' if beacon_id is None else f'id {beacon_id}'}")
        return 0 if all(v is not None for v in decoded.values()) else 1
    if not args.port:
        raise LpsError(f"lps beacon {args.action} needs --port", "e.g. --port /dev/ttyUSB0")
    with _open_port(args.port, args.baud) as port:
        if args.action == "mode":
            if not args.file:
                raise LpsError("lps beacon mode needs a mode", f"one of {', '.join(MODES)}")
            print(set_mode(port, args.file))
        else:
            print(request(port, args.action))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "beacon",
        help="talk to beacond (status, stats, mode, reload), decode its sim output, bench-test",
        description="Send one request to beacond's control interface and print the reply, "
        "decode `beacond --gpio sim:PATH` output back to beacon IDs, or bench-test beacons "
        "from a replay or scenario (`bench`: a pass/fail table, docs/host_tools.md).",
    )
    p.add_argument("action", choices=("status", "stats", "mode", "reload", "decode-sim", "bench"))
    p.add_argument("file", nargs="?", help="the mode for `mode`; the sim file for `decode-sim`")
    p.add_argument("--port", help="serial port or pyserial URL of beacond's control interface")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--chip-period-ns", type=int, help="decode-sim, bench: the config's chip period")
    p.add_argument("--active-low", action="store_true", help="decode-sim: lines are active-low")
    from lps import beacon_bench

    beacon_bench.add_arguments(p)
    p.set_defaults(func=_run)
