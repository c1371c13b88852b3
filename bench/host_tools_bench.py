"""Benchmark: `lps log` at 921600 baud through a pty, and `lps flash` of 10 MB against lpsd.

usage: bench/host_tools_bench.py [--build DIR] [--log-seconds S] [--flash-mb N]   (reports)

Logging: a writer thread paces NMEA epochs (GGA + $PLPS, time field counting up) into a pty at
the 921600-baud line rate (92160 bytes/s, absolute deadlines every 10 ms); `lps log` records
them as a user would; every logged sentence's checksum is verified and the sequence checked for
gaps: lost and corrupted sentences are counted.

Flashing: `lps.device.upload` of a valid N-MB beacon map (padded with comment lines) into lpsd
(`--pty`, `--store`), then COMMIT. On a pty the baud rate is nominal, so both the wall time and
the protocol's byte ratio are reported against the line-rate time of the raw file at 10 bits per
byte: the ratio the same upload would take on a real 921600-baud UART, if the unit keeps up.
"""

from __future__ import annotations

import argparse
import json
import os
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
        time.sleep(0.5)  # the logger opens the port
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


def bench_flash(megabytes: float, lpsd: Path) -> dict:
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
            with device.open_port(str(link), BAUD) as dev:
                device.unlock(dev)
                t0 = time.monotonic()
                result = device.upload(dev, "map", data)
                wall = time.monotonic() - t0
            same = (store / "beacon_map.yaml").read_bytes() == data
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    line_rate_s = len(data) / BYTES_PER_S
    return {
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
    args = parser.parse_args()
    lps = Path(sys.executable).parent / "lps"
    log = bench_log(args.log_seconds, lps)
    print("log at 921600 baud through a pty:", json.dumps(log))
    lpsd = Path(args.build) / "bin" / "lpsd"
    if not lpsd.exists():
        print(f"flash: {lpsd} is missing (build it, or give --build)")
        return 1
    flash = bench_flash(args.flash_mb, lpsd)
    print(f"flash {args.flash_mb:g} MB to lpsd at 921600 baud:", json.dumps(flash))
    print(
        f"flash ratio to line rate: wire bytes {flash['wire_ratio']:.2f}x (target <= 1.3x), "
        f"wall time on this pty {flash['wall_ratio']:.2f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
