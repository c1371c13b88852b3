"""`lps log`: record lpsd's NMEA stream with host receive times (docs/log_format.md).

Library first: `record(dev, writer, ...)` reads an open pyserial-like port and writes every
received line, byte for byte, through `LogWriter`, timestamped with the host's UTC time when
its last byte arrived (the read that completed it). Reads take whatever the driver holds
(`in_waiting`), so 921600 baud (~92 kB/s) is far from the limit. `EpochTracker` turns GGA and
our $PLPS sentence into the live status line (fix, beacons used, sigma, rate).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lps import device
from lps.errors import LpsError
from lps.logfile import LogWriter
from lps.ports import add_port_options

MAX_LINE_BYTES = 4096  # longer without LF is not NMEA: stored as it is and restarted
STATES = {"V": "validated", "D": "degraded", "C": "coasting", "N": "no fix"}
DRIFT = {"O": "ok", "F": "FLAGGED", "U": "not observable"}  # $PLPS field 15


@dataclass
class EpochTracker:
    """The latest fix state from GGA and $PLPS, and the epoch rate over the last seconds."""

    window_s: float = 2.0
    quality: int | None = None
    beacons: int | None = None
    state: str | None = None
    sigma_m: str | None = None
    drift: str | None = None  # $PLPS field 15 (absent before the drift monitor)
    sentences: int = 0
    bad: int = 0  # lines without a valid checksum
    _epochs: deque = field(default_factory=deque)

    def add(self, line: bytes, now_s: float) -> None:
        fields = device.parse_sentence(line)
        if fields is None:
            self.bad += 1
            return
        self.sentences += 1
        address = fields[0]
        if address.endswith("GGA") and len(fields) > 7:
            self.quality = _int(fields[6])
            self.beacons = _int(fields[7])
            self._epochs.append(now_s)
        elif address == "PLPS" and len(fields) > 13:
            self.sigma_m = fields[8] or None
            self.beacons = _int(fields[11])
            self.state = fields[13] or None
            self.drift = (fields[15] or None) if len(fields) > 15 else None
        while self._epochs and now_s - self._epochs[0] > self.window_s:
            self._epochs.popleft()

    def rate_hz(self) -> float:
        if len(self._epochs) < 2:
            return 0.0
        span = self._epochs[-1] - self._epochs[0]
        return (len(self._epochs) - 1) / span if span > 0 else 0.0

    def line(self) -> str:
        state = STATES.get(self.state or "", "?") if self.state else None
        fix = state or (f"quality {self.quality}" if self.quality is not None else "no data yet")
        sigma = f"sigma {self.sigma_m} m" if self.sigma_m else "sigma -"
        beacons = f"{self.beacons} beacons" if self.beacons is not None else "- beacons"
        drift = f", drift {DRIFT.get(self.drift, '?')}" if self.drift else ""
        return (
            f"fix {fix}, {beacons}, {sigma}{drift}, {self.rate_hz():.1f} Hz, "
            f"{self.sentences} sentences, {self.bad} bad"
        )


def _int(text: str) -> int | None:
    return int(text) if text.isdigit() else None


@dataclass
class RecordStats:
    lines: int = 0
    bytes: int = 0
    dropped_tail_bytes: int = 0  # an unfinished line when recording stopped
    stopped_by: str = "duration"


def record(
    dev: Any,
    writer: LogWriter,
    duration_s: float | None = None,
    tracker: EpochTracker | None = None,
    on_status: Callable[[EpochTracker, RecordStats], None] | None = None,
    status_every_s: float = 0.5,
    flush_every_s: float = 0.5,
    should_stop: Callable[[], bool] | None = None,
) -> RecordStats:
    """Records until `duration_s` passes, `should_stop()` or the port fails (LinkLost).

    Every complete line goes to the log as received (CR LF stripped), including lines with bad
    checksums: the log keeps what the unit said, readers judge it.
    """
    tracker = tracker or EpochTracker()
    stats = RecordStats()
    buf = bytearray()
    t_start = time.monotonic()
    t_end = t_start + duration_s if duration_s is not None else None
    next_status = t_start + status_every_s
    next_flush = t_start + flush_every_s
    dev.timeout = 0.05
    try:
        while True:
            now = time.monotonic()
            if t_end is not None and now >= t_end:
                break
            if should_stop and should_stop():
                stats.stopped_by = "stop"
                break
            try:
                data = dev.read(getattr(dev, "in_waiting", 0) or 1)
            except OSError as err:
                stats.stopped_by = f"port failed: {err}"
                break
            if data:
                rx_ns = time.time_ns()
                stats.bytes += len(data)
                buf += data
                start = 0
                while True:
                    end = buf.find(b"\n", start)
                    if end < 0:
                        break
                    line = bytes(buf[start:end]).rstrip(b"\r")
                    start = end + 1
                    if line:
                        writer.write(rx_ns, line)
                        stats.lines += 1
                        tracker.add(line, now)
                del buf[:start]
                if len(buf) > MAX_LINE_BYTES:
                    writer.write(rx_ns, bytes(buf))
                    stats.lines += 1
                    tracker.bad += 1
                    buf.clear()
            if now >= next_flush:
                writer.stream.flush()
                next_flush = now + flush_every_s
            if on_status and now >= next_status:
                on_status(tracker, stats)
                next_status = now + status_every_s
    except KeyboardInterrupt:
        stats.stopped_by = "interrupt"
    stats.dropped_tail_bytes = len(buf)
    writer.stream.flush()
    return stats


def _run(args: argparse.Namespace) -> int:
    if not args.port:
        raise LpsError("lps log needs --port", "e.g. --port /dev/ttyUSB0 (or set LPS_PORT)")
    out = Path(args.out)
    if out.exists() and not args.force:
        raise LpsError(f"{out} exists", "give another --out, or --force to overwrite it")
    if not out.parent.is_dir():
        raise LpsError(f"directory {out.parent} does not exist", "create it first")
    tty = sys.stderr.isatty()

    def show(tracker: EpochTracker, stats: RecordStats) -> None:
        text = f"lps log: {tracker.line()}, {stats.bytes} bytes"
        sys.stderr.write(f"\r{text}\x1b[K" if tty else text + "\n")
        sys.stderr.flush()

    with device.open_port(args.port, args.baud) as dev, open(out, "w", encoding="utf-8") as f:
        writer = LogWriter(f, source=args.port, baud=args.baud, created_utc_ns=time.time_ns())
        tracker = EpochTracker()
        stats = record(
            dev,
            writer,
            args.duration,
            tracker,
            on_status=show,
            status_every_s=0.5 if tty else 5.0,
        )
    if tty:
        sys.stderr.write("\n")
    print(
        f"logged {stats.lines} lines ({stats.bytes} bytes, {tracker.bad} with a bad checksum) "
        f"to {out}; stopped by {stats.stopped_by}; last: {tracker.line()}",
        file=sys.stderr,
    )
    return 1 if stats.stopped_by.startswith("port failed") else 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "log",
        help="record lpsd's NMEA stream with receive times (docs/log_format.md)",
        description="Record every line the unit sends, with the host's UTC receive time, "
        "showing fix, beacons, sigma and rate on stderr. Ctrl-C stops and keeps the log.",
    )
    add_port_options(p)
    p.add_argument("--out", required=True, help="the log file to write (JSON Lines)")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=_run)
