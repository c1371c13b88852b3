"""make hil's host side: boots the VM under qemu (TCG) with a hard timeout, ends qemu by its PID,
checks what came back (scripts/hil/hil_checks.py) and writes report.json; exit 1 on any failure.

The VM's ports: ttyS0 the console (console.log), ttyS1 lpsd's NMEA (nmea.log, read here and
parsed), ttyS2 init.sh's framed step output (transcript.txt).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import hil_checks  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
BEACOND_CONFIG = HERE / "beacond.yaml"  # example.yaml with a TCG-sized chip period


def qemu_command(args, out: Path) -> list[str]:
    append = (
        "console=ttyS0 panic=-1 quiet loglevel=4 "
        f"hil.beacond_s={args.beacond_s} hil.lpsd_s={args.lpsd_s} hil.capture_n={args.capture_n}"
    )
    return [
        "qemu-system-x86_64",
        # KVM is not used: it hangs in this sandbox, and TCG behaves the same everywhere.
        "-accel", "tcg",
        "-cpu", "max",
        "-smp", "2",
        "-m", "1536",
        "-nodefaults",
        "-display", "none",
        "-no-reboot",
        "-kernel", str(args.kernel),
        "-initrd", str(args.initrd),
        "-append", append,
        "-serial", f"file:{out / 'console.log'}",
        "-serial", f"file:{out / 'nmea.log'}",
        "-serial", f"file:{out / 'transcript.txt'}",
    ]  # fmt: skip


def run_vm(cmd: list[str], timeout_s: float) -> tuple[int | None, float, bool]:
    """Runs qemu in the background; returns (exit code, seconds, timed out). qemu is ended by
    its PID (SIGTERM, then SIGKILL) on timeout or if this process is interrupted."""
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, start_new_session=True)
    timed_out = False
    try:
        rc = proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        timed_out = True
        rc = None
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait()
    return rc, time.monotonic() - t0, timed_out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--kernel", type=Path, required=True)
    ap.add_argument("--initrd", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--timeout", type=float, default=300)
    ap.add_argument("--kernel-version", default="")
    ap.add_argument("--beacond-s", type=float, default=4.5)
    ap.add_argument("--lpsd-s", type=float, default=30)
    ap.add_argument("--capture-n", type=int, default=10)
    args = ap.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    for name in ("console.log", "nmea.log", "transcript.txt", "report.json"):
        (out / name).unlink(missing_ok=True)
    cmd = qemu_command(args, out)
    print(
        f"hil: booting {args.kernel.name} under qemu TCG (timeout {args.timeout:.0f} s)", flush=True
    )
    rc, seconds, timed_out = run_vm(cmd, args.timeout)

    def read(name: str) -> str:
        path = out / name
        return path.read_text(errors="replace") if path.exists() else ""

    transcript, nmea = read("transcript.txt"), read("nmea.log")
    steps, done = hil_checks.parse_transcript(transcript)
    checks = [
        hil_checks.Check(
            "vm_run",
            done and not timed_out and rc == 0,
            f"qemu rc={rc}, {seconds:.1f} s"
            + (f", TIMED OUT after {args.timeout:.0f} s" if timed_out else "")
            + ("" if done else ", the VM did not reach the end of init.sh (see console.log)"),
        )
    ]
    checks += hil_checks.step_checks(steps, ["modules", "gpio_setup", "beacond_run", "udev"])
    checks.append(hil_checks.check_blink(steps, BEACOND_CONFIG))
    checks += hil_checks.check_sim_values(steps, BEACOND_CONFIG)
    checks.append(hil_checks.check_nmea(nmea, steps.get("lpsd_serial")))
    checks += hil_checks.check_camera(steps, args.capture_n)

    failed = [c for c in checks if not c.ok]
    report = {
        "kernel": args.kernel_version,
        "qemu": {"rc": rc, "seconds": round(seconds, 1), "timed_out": timed_out, "accel": "tcg"},
        "passed": len(checks) - len(failed),
        "failed": len(failed),
        "checks": [asdict(c) for c in checks],
        "steps": {
            n: {"rc": s.rc, "uptime_s": s.uptime_s, "output": s.output[-4000:]}
            for n, s in steps.items()
        },
    }
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    for c in checks:
        print(f"hil: {'PASS' if c.ok else 'FAIL'} {c.name}: {c.detail}")
    timed = [f"{n} {s.uptime_s[1] - s.uptime_s[0]:.1f}" for n, s in steps.items() if s.uptime_s]
    if timed:
        first = next(s.uptime_s[0] for s in steps.values() if s.uptime_s)
        print(f"hil: VM at init after {first:.1f} s of uptime; steps (s): {', '.join(timed)}")
    print(f"hil: report {out / 'report.json'}, console {out / 'console.log'}")
    print(f"hil: {len(checks) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
