"""Benchmark: `lps log` at 921600 baud through a pty, and `lps flash` of 10 MB against lpsd.

usage: bench/host_tools_bench.py [--build DIR] [--log-seconds S] [--flash-mb N]   (reports)

Logging: a writer thread paces NMEA epochs (GGA + $PLPS, time field counting up) into a pty at
the 921600-baud line rate (92160 bytes/s, absolute deadlines every 10 ms); `lps log` records
them as a user would; every logged sentence's checksum is verified and the sequence checked for
gaps: lost and corrupted sentences are counted.

Flashing: `lps.device.upload` of a valid N-MB beacon map (padded with comment lines) into lpsd
(`--pty`, `--store`), then COMMIT. On a pty the baud rate is nominal, so the host talks to lpsd
through a relay that passes bytes each way at the line rate (10 bits a byte, every byte's line
time accrued against an absolute clock, in pieces of at most 64 bytes): a 921600-baud UART pair,
so replies wait behind the NMEA stream as on the real line. Reported: the wall time against the
line-rate time of the raw file (the target), and the protocol's wire bytes per file byte, for
binary chunk frames (protocol 2) and, with --text-too, for base64 CHUNK sentences.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tty
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BAUD = 921600
BYTES_PER_S = BAUD / 10


def frame(body: str) -> bytes:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"${body}*{x:02X}\r\n".encode()


def epoch(n: int) -> bytes:
    t = n  # centiseconds
    hh, rem = divmod(t // 100 % 86400, 3600)
    mm, ss = divmod(rem, 60)
    ts = f"{hh:02d}{mm:02d}{ss:02d}.{t % 100:02d}"
    gga = f"GNGGA,{ts},4459.973977,N,00730.095421,E,4,07,1.1,251.20,M,0.00,M,0.0,"
    plps = f"PLPS,{ts},125.400,-48.200,1.200,1.50,-0.80,30.00,0.011,0.008,0.05,7,1,V,{n}"
    return frame(gga) + frame(plps)


def holds(pid: int, path: str) -> bool:
    """Whether process `pid` has `path` open."""
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for fd in fds:
        try:
            if os.readlink(f"/proc/{pid}/fd/{fd}") == path:
                return True
        except OSError:
            pass
    return False


def bench_log(seconds: float, lps: Path) -> dict:
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    sent = {"epochs": 0, "bytes": 0}
    stop = threading.Event()

    def writer() -> None:
        t0 = time.monotonic()
        n = 0
        budget = 0.0
        tick = 0
        while not stop.is_set():
            tick += 1
            deadline = t0 + tick * 0.01
            budget += BYTES_PER_S * 0.01
            out = bytearray()
            while True:
                e = epoch(n)
                if len(out) + len(e) > budget:
                    break
                out += e
                n += 1
            budget -= len(out)
            view = memoryview(bytes(out))
            while view:
                view = view[os.write(master, view) :]
            sent["bytes"] += len(out)
            sent["epochs"] = n
            delay = deadline - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.log"
        proc = subprocess.Popen(
            [str(lps), "log", "--port", path, "--baud", str(BAUD), "--out", str(out)]
            + ["--duration", str(seconds + 1.0)],
            stderr=subprocess.PIPE,
            text=True,
        )
        # pyserial flushes the port's input when it opens it: start writing only once the logger
        # holds the tty (and a moment more), or the first epochs are "lost" to the start-up race.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not holds(proc.pid, path):
            time.sleep(0.05)
        time.sleep(0.3)
        thread = threading.Thread(target=writer, daemon=True)
        t_start = time.monotonic()
        thread.start()
        time.sleep(seconds)
        stop.set()
        thread.join()
        elapsed = time.monotonic() - t_start
        proc.wait(timeout=seconds + 30)
        sys.path.insert(0, str(ROOT / "host"))
        from lps import device
        from lps.logfile import read_log_file

        log = read_log_file(str(out))
    os.close(master)
    os.close(slave)
    bad = 0
    seqs = []
    for rec in log.records:
        fields = device.parse_sentence(rec.sentence.encode("latin-1"))
        if fields is None:
            bad += 1
        elif fields[0] == "PLPS":
            seqs.append(int(fields[14]))
    expected = sent["epochs"]
    lost = expected - len(seqs)
    out_of_order = sum(1 for a, b in zip(seqs, seqs[1:], strict=False) if b != a + 1)
    return {
        "seconds": round(elapsed, 2),
        "bytes_sent": sent["bytes"],
        "rate_bytes_per_s": round(sent["bytes"] / elapsed),
        "line_rate_bytes_per_s": BYTES_PER_S,
        "sentences_sent": 2 * expected,
        "sentences_logged": len(log.records),
        "lost_epochs": lost,
        "corrupted": bad,
        "gaps": out_of_order,
    }


class PacedLink:
    """Two ptys joined at a line rate, both ways: `path` is the host's end, `device` lpsd's.

    The relay runs in a child process of its own, so it neither waits for nor slows the host
    tool's interpreter: it stands in for the UARTs, which take no CPU from the host."""

    PIECE = 64  # bytes a time: 0.7 ms of line at 921600 baud

    def __init__(self, device: str, bytes_per_s: float):
        self.rate = bytes_per_s
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.path = os.ttyname(self._slave)
        self.dev = os.open(device, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.dev)
        self.child = os.fork()
        if self.child == 0:  # the relay; ends when the parent kills it
            try:
                threads = [
                    threading.Thread(target=self._forward, args=(self.master, self.dev)),
                    threading.Thread(target=self._forward, args=(self.dev, self.master)),
                ]
                for t in threads:
                    t.start()
                for t in threads:
                    t.join()
            finally:
                os._exit(0)

    def _forward(self, src: int, dst: int) -> None:
        # Bytes already waiting when the line frees up were queued while it was busy: they go
        # out back to back (line_free advances by their line time alone, so the relay's own
        # sleep overshoot is not charged to the protocol); after an idle line, from now.
        os.set_blocking(src, False)
        line_free = time.monotonic()  # when the line has sent everything queued so far
        while True:
            try:
                data = os.read(src, self.PIECE)
            except BlockingIOError:
                r, _, _ = select.select([src], [], [], 0.01)
                line_free = max(line_free, time.monotonic())
                continue
            except OSError:
                return
            line_free += len(data) / self.rate
            delay = line_free - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            view = memoryview(data)
            while view:
                try:
                    view = view[os.write(dst, view) :]
                except BlockingIOError:
                    time.sleep(0.001)
                except OSError:
                    return

    def close(self) -> None:
        os.kill(self.child, signal.SIGTERM)
        os.waitpid(self.child, 0)
        for fd in (self.master, self._slave, self.dev):
            os.close(fd)


def bench_flash(
    megabytes: float, lpsd: Path, binary: bool = True, window_bytes: int | None = None
) -> dict:
    sys.path.insert(0, str(ROOT / "host"))
    import random

    from lps import device

    base = (ROOT / "firmware/config/default_map.yaml").read_bytes()
    rng = random.Random(1)
    size = int(megabytes * 1_000_000)
    parts = [base]
    total = len(base)
    while total < size:
        line = b"# " + rng.randbytes(38).hex().encode() + b"\n"
        parts.append(line)
        total += len(line)
    data = b"".join(parts)
    with tempfile.TemporaryDirectory() as tmp:
        link = Path(tmp) / "lpsd.pty"
        store = Path(tmp) / "store"
        store.mkdir()
        proc = subprocess.Popen(
            [str(lpsd), "--config", str(ROOT / "firmware/config/default.yaml")]
            + ["--pty", str(link), "--store", str(store), "--duration", "600"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            while not link.exists():
                time.sleep(0.05)
            paced = PacedLink(str(link), BYTES_PER_S)
            try:
                with device.open_port(paced.path, BAUD) as dev:
                    device.unlock(dev)
                    t0 = time.monotonic()
                    kw = {"window_bytes": window_bytes} if window_bytes else {}
                    result = device.upload(dev, "map", data, binary=binary, **kw)
                    wall = time.monotonic() - t0
            finally:
                paced.close()
            same = (store / "beacon_map.yaml").read_bytes() == data
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    line_rate_s = len(data) / BYTES_PER_S
    return {
        "framing": "binary" if binary else "text",
        "bytes": len(data),
        "committed_and_equal": same,
        "wall_s": round(wall, 2),
        "line_rate_s": round(line_rate_s, 2),
        "wall_ratio": round(wall / line_rate_s, 3),
        "bytes_on_wire": result.bytes_on_wire,
        "wire_ratio": round(result.bytes_on_wire / len(data), 3),
        "chunks_sent": result.chunks_sent,
        "target_ratio": 1.3,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=os.environ.get("LPS_BUILD_DIR", str(ROOT / "build")))
    parser.add_argument("--log-seconds", type=float, default=10.0)
    parser.add_argument("--flash-mb", type=float, default=10.0)
    parser.add_argument("--text-too", action="store_true", help="also flash with base64 chunks")
    args = parser.parse_args()
    lps = Path(sys.executable).parent / "lps"
    log = bench_log(args.log_seconds, lps)
    print("log at 921600 baud through a pty:", json.dumps(log))
    lpsd = Path(args.build) / "bin" / "lpsd"
    if not lpsd.exists():
        print(f"flash: {lpsd} is missing (build it, or give --build)")
        return 1
    for binary in (True, False) if args.text_too else (True,):
        flash = bench_flash(args.flash_mb, lpsd, binary)
        print(f"flash {args.flash_mb:g} MB to lpsd at 921600 baud:", json.dumps(flash))
        print(
            f"flash ({flash['framing']} chunks) through a 921600-baud paced link: wall time "
            f"{flash['wall_ratio']:.3f}x the line-rate time of the file (target <= 1.3x); "
            f"wire bytes {flash['wire_ratio']:.3f}x"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
