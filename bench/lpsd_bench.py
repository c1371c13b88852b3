"""lpsd end to end on the default scenario: accuracy, integrity, latency, CPU and memory.

Runs build/bin/lpsd --config firmware/config/default.yaml (the synthetic camera, paced in real
time) with its NMEA into a file and the simulator's truth beside it, samples the process's CPU
time and RSS from /proc every second, and prints the issue's figures with their targets:
horizontal RMS and heading RMS of validated (GGA quality 4) fixes against the truth, the share
of validated epochs, latency p50/p99 (frame timestamp to write() returned, measured by lpsd),
lpsd's CPU (the whole process, and the pipeline alone: the process also renders the simulated
camera, which a real unit does not), RSS at start and end (a soak: --seconds 600).
Beside it, the peer the latency is judged against: a thread of this machine that does nothing
but sleep 1 ms to absolute deadlines (SCHED_FIFO when permitted, as lpsd's loop) counts its
wake-ups more than 5 and 20 ms late -- what the machine, not lpsd, costs.
Usage: python bench/lpsd_bench.py --build build [--seconds 60]
"""

from __future__ import annotations

import argparse
import csv
import ctypes
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

from lps.geodesy import GeodeticPoint, LocalFrame  # noqa: E402

NS_PER_DAY = 86_400 * 10**9


def proc_sample(pid: int) -> tuple[float, int]:
    """CPU seconds (user + system) and RSS bytes of a process."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    cpu = (int(fields[11]) + int(fields[12])) / ticks
    rss = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1]) * 1024
    return cpu, rss


class WakeLatency(threading.Thread):
    """Sleeps 1 ms to absolute CLOCK_MONOTONIC deadlines until stopped; records how late it woke."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.stop = threading.Event()
        self.wakeups = 0
        self.late5 = 0
        self.late20 = 0
        self.max_late_ms = 0.0
        self.fifo = False

    def run(self) -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
            self.fifo = True
        except (PermissionError, OSError, AttributeError):
            pass
        libc = ctypes.CDLL(None, use_errno=True)

        class Timespec(ctypes.Structure):
            _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]

        clock_monotonic, timer_abstime = 1, 1
        deadline = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        while not self.stop.is_set():
            deadline += 1_000_000
            ts = Timespec(deadline // 10**9, deadline % 10**9)
            libc.clock_nanosleep(clock_monotonic, timer_abstime, ctypes.byref(ts), None)
            late_ms = (time.clock_gettime_ns(time.CLOCK_MONOTONIC) - deadline) / 1e6
            self.wakeups += 1
            self.late5 += late_ms > 5
            self.late20 += late_ms > 20
            self.max_late_ms = max(self.max_late_ms, late_ms)
            if late_ms > 1:  # a stall: carry on from now, not with a burst of catch-up wake-ups
                deadline = time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def tod_cs(field: str) -> int:
    return round((int(field[:2]) * 3600 + int(field[2:4]) * 60 + float(field[4:])) * 100)


def compare(nmea: Path, truth_csv: Path, frame: LocalFrame) -> dict:
    truth = {}
    with open(truth_csv) as f:
        for r in csv.DictReader(f):
            t = int(r["t_utc_ns"])
            truth[(t % NS_PER_DAY) // 10**7] = r
    quality: dict[str, int] = {}
    h2: list[float] = []
    hd: list[float] = []
    hdt = math.nan
    h2_at: dict[str, float] = {}  # validated epochs by their hhmmss.ss
    sigma_h_at: dict[str, float] = {}  # GST's sqrt(sd_lat^2 + sd_lon^2)
    first_cs = None  # the first GGA's time of day, centiseconds
    for line in open(nmea, encoding="latin-1"):
        f = line.strip().split("*")[0].split(",")
        if f[0].endswith("GST") and len(f) > 7 and f[6] and f[7]:
            sigma_h_at[f[1]] = math.hypot(float(f[6]), float(f[7]))
        if f[0].endswith("HDT"):
            hdt = float(f[1]) if f[1] else math.nan
        if not f[0].endswith("GGA"):
            continue
        quality[f[6]] = quality.get(f[6], 0) + 1
        if first_cs is None:
            first_cs = tod_cs(f[1])
        heading, hdt = hdt, math.nan
        if f[6] != "4" or not f[2]:
            continue
        tr = truth.get(tod_cs(f[1]))
        if tr is None:
            continue
        lat = int(f[2][:2]) + float(f[2][2:]) / 60 * (1 if f[3] == "N" else -1)
        lon = (int(f[4][:3]) + float(f[4][3:]) / 60) * (1 if f[5] == "E" else -1)
        enu = frame.geodetic_to_enu(lat, lon, float(f[9]) + float(f[11])).reshape(3)
        h2.append((enu[0] - float(tr["x_m"])) ** 2 + (enu[1] - float(tr["y_m"])) ** 2)
        h2_at[f[1]] = h2[-1]
        if math.isfinite(heading):
            true_h = (90.0 - float(tr["yaw_deg"])) % 360.0
            hd.append(((heading - true_h + 180.0) % 360.0) - 180.0)
    n = sum(quality.values())
    # The error against the sigma the epoch reported (integrity: is the sigma honest?).
    z = [math.sqrt(v) / sigma_h_at[t] for t, v in h2_at.items() if sigma_h_at.get(t, 0) > 0]
    # Where in the run the largest error is (the start-up's first fixes, the pass, the braking).
    worst_at = max(h2_at, key=h2_at.get) if h2_at else None
    worst_s = ((tod_cs(worst_at) - first_cs) % 8_640_000) / 100 if worst_at else math.nan
    return {
        "validated_h_max_over_sigma": max(z) if z else math.nan,
        "epochs": n,
        "quality": quality,
        "validated_share": quality.get("4", 0) / n if n else 0.0,
        "validated_h_rms_m": math.sqrt(sum(h2) / len(h2)) if h2 else math.nan,
        "validated_h_max_m": math.sqrt(max(h2)) if h2 else math.nan,
        "validated_h_max_at_s": worst_s,
        "validated_heading_rms_deg": math.sqrt(sum(x * x for x in hd) / len(hd))
        if hd
        else math.nan,
        "matched": len(h2),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--config", default=str(ROOT / "firmware/config/default.yaml"))
    args = ap.parse_args()
    lpsd = Path(args.build) / "bin" / "lpsd"
    with tempfile.TemporaryDirectory(prefix="lpsd-bench-") as tmp:
        nmea, truth = Path(tmp) / "out.nmea", Path(tmp) / "truth.csv"
        cmd = [
            str(lpsd),
            "--config",
            args.config,
            "--serial",
            f"file:{nmea}",
            "--duration",
            str(args.seconds),
            "--truth",
            str(truth),
        ]
        peer = WakeLatency()
        peer.start()
        p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
        samples = []
        t0 = time.monotonic()
        while p.poll() is None:
            try:
                samples.append((time.monotonic() - t0, *proc_sample(p.pid)))
            except (FileNotFoundError, ProcessLookupError, IndexError):
                break
            time.sleep(1.0)
        err = p.communicate()[1]
        peer.stop.set()
        peer.join()
        if p.returncode != 0:
            print(err, file=sys.stderr)
            return 1
        summary = json.loads(err.split("lpsd: summary ", 1)[1].splitlines()[0])
        frame = LocalFrame(GeodeticPoint(52.0, 5.0, 45.0))  # firmware/config/default_map.yaml
        acc = compare(nmea, truth, frame)
    fps = summary["frames"] / args.seconds  # frames of every camera
    late = [s for s in samples if s[0] >= 5.0] or samples
    cpu = (late[-1][1] - late[0][1]) / max(late[-1][0] - late[0][0], 1e-9) if len(late) > 1 else 0
    rss0, rss1 = late[0][2], late[-1][2]
    pipe_share = summary["pipeline_cpu_us_per_frame"] * 1e-6 * fps
    print(f"lpsd on the default scenario, {args.seconds:.0f} s real time, {fps:.0f} frames/s:")
    print(f"  command: {' '.join(cmd)}")
    rows = [
        ("validated epochs (GGA 4)", f"{100 * acc['validated_share']:.1f} %", ">= 99 %"),
        ("horizontal RMS, validated", f"{100 * acc['validated_h_rms_m']:.2f} cm", "<= 2 cm"),
        (
            "horizontal max, validated",
            f"{100 * acc['validated_h_max_m']:.2f} cm at {acc['validated_h_max_at_s']:.1f} s",
            "",
        ),
        (
            "horizontal max / its reported sigma (GST)",
            f"{acc['validated_h_max_over_sigma']:.2f}",
            "",
        ),
        ("heading RMS, validated", f"{acc['validated_heading_rms_deg']:.4f} deg", "<= 0.1 deg"),
        ("latency p50", f"{summary.get('latency_p50_ms', math.nan):.2f} ms", ""),
        ("latency p99", f"{summary.get('latency_p99_ms', math.nan):.2f} ms", "<= 20 ms"),
        (
            "  frames the simulator delivered > 5 ms late",
            f"{summary.get('source_late_frames', 0)}",
            "",
        ),
        (
            "  frames rendered late / dropped (producers)",
            f"{summary.get('producer_late_frames', 0)} / "
            f"{summary.get('producer_dropped_frames', 0)}",
            "",
        ),
        (
            "  peer: 1 ms sleeper wake-ups > 5 / > 20 ms late",
            f"{peer.late5} / {peer.late20} of {peer.wakeups}",
            "",
        ),
        ("  peer: latest wake-up", f"{peer.max_late_ms:.1f} ms", ""),
        (
            "processing p50 (frame ready -> written)",
            f"{summary.get('processing_p50_ms', math.nan):.2f} ms",
            "",
        ),
        ("processing p99", f"{summary.get('processing_p99_ms', math.nan):.2f} ms", "<= 20 ms"),
        ("CPU, whole process (renders too)", f"{100 * cpu:.1f} % of a core", ""),
        (
            "CPU, rendering (producer threads)",
            f"{100 * summary['source_cpu_us_per_frame'] * 1e-6 * fps:.1f} % of a core",
            "",
        ),
        ("CPU, pipeline alone (both cameras)", f"{100 * pipe_share:.1f} % of a core", "<= 25 %"),
        (
            "RSS after 5 s / at the end",
            f"{rss0 / 2**20:.1f} / {rss1 / 2**20:.1f} MB",
            "<= 100 MB, flat",
        ),
    ]
    for name, value, target in rows:
        print(
            f"  {name:<34}{value:>22}   target {target}" if target else f"  {name:<34}{value:>22}"
        )
    print(f"  peer sleeper scheduling: {'SCHED_FIFO 20' if peer.fifo else 'normal'}")
    print(f"  epochs by quality: {acc['quality']}; lpsd summary: {json.dumps(summary)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
