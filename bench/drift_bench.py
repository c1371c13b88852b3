"""The drift monitor against its target (issue 8 part 3): it flags a 0.5 deg mount rotation
within 30 s of driving, and never flags in 1 hour of the default scenario without one.

Bump runs: the default scenario (lpsd's default config, pace asap) with a vehicle.mount_error of
the front camera (yaw, pitch, roll in turn, 0.5 deg, at --bump-at s) for each seed; printed per
run: seconds from the bump to the first $PLPS drift letter F, the monitor's final estimate of the
front-minus-rear rotation, and the integrity the bumped fixes get. Median and max over runs.
Position bias: the same yaw bump with the chi-square test relaxed (min_bearing_sigma_deg 0.2, so
the bumped fixes pass) against the simulator's truth, mean horizontal error before / after.
False flags: --hour-seconds of sensor time without a bump (the default pass driven back and
forth, turning in place at its ends, or --hour-drive default: the pass once, then parked) and
the number of epochs flagged. Figures in docs/calibration.md "Drift monitor".
Usage: bench/drift_bench.py [--build build] [--seeds 1,2] [--axes yaw,pitch,roll]
       [--hour-seconds 3600] [--hour-drive shuttle|default] [--hour-nmea FILE (reuse a run)]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "firmware/config"
SCENARIO = ROOT / "tests/scenarios/default.yaml"
AXES = {"roll": 0, "pitch": 1, "yaw": 2}
SPEED_MPS = 200 / 60  # the default pass: x = 0 -> 200 m in 60 s
BIAS_SIGMA_DEG = 0.2  # the bias run's bearing floor: loose enough that bumped fixes pass


def scenario(
    path: Path, seed: int, bump: tuple[str, list[float], float] | None, shuttle_s: float = 0
) -> None:
    text = SCENARIO.read_text()
    text = text.replace("seed: 1\n", f"seed: {seed}\n", 1)
    if bump:
        cam, rot, start = bump
        text = text.replace(
            "vehicle:\n",
            f"vehicle:\n  mount_error: {{camera: {cam}, rotation_deg: {rot}, start_s: {start}}}\n",
            1,
        )
    if shuttle_s > 0:
        head, tail = text.split("  trajectory:\n", 1)
        # The shuttle's own path, without the pass's braking (its 0.01 s segments are shorter than
        # the blend) or the trajectory's comments.
        skip = ("waypoints", "- {t_s", "blend_s", "#")
        rest = [ln for ln in tail.split("\n") if not ln.strip().startswith(skip)]
        wps, t, yaw = [(0.0, 0, 0.0)], 0.0, 0.0
        while t < shuttle_s + 140:
            for x_end in (200, 0):  # drive the pass, then turn in place in 6 s
                t += 60
                wps.append((t, x_end, yaw))
                t += 3
                wps.append((t, x_end, yaw + 90))
                t += 3
                yaw += 180
                wps.append((t, x_end, yaw))
            if yaw >= 360:
                yaw -= 360
                t += 0.01
                wps.append((t, 0, yaw))
        lines = "".join(
            f"      - {{t_s: {a:.2f}, position_m: [{x}, 80, 0], rpy_deg: [0, 0, {y:.1f}]}}\n"
            for a, x, y in wps
        )
        text = head + "  trajectory:\n    waypoints:\n" + lines + "\n".join(rest)
    path.write_text(text)


def config(path: Path, scen: Path, extra: str = "", sigma_deg: float | None = None) -> None:
    text = (CFG / "default.yaml").read_text()
    text = text.replace("file: default_map.yaml", f"file: {CFG / 'default_map.yaml'}")
    text = text.replace("scenario: ../../tests/scenarios/default.yaml", f"scenario: {scen}")
    text = text.replace("pace: realtime", "pace: asap")
    if sigma_deg is not None:
        text, n = re.subn(
            r"min_bearing_sigma_deg: \S+", f"min_bearing_sigma_deg: {sigma_deg}", text
        )
        assert n == 1, "default.yaml no longer sets resection.min_bearing_sigma_deg"
    path.write_text(text + extra)


def hms(field: str) -> float:
    return int(field[0:2]) * 3600 + int(field[2:4]) * 60 + float(field[4:])


def plps(nmea: Path) -> list[list[str]]:
    out = []
    for line in nmea.read_text(errors="replace").splitlines():
        if line.startswith("$PLPS,") and "*" in line:
            out.append(line[1 : line.index("*")].split(","))
    return out


def run_lpsd(bindir: Path, cfg: Path, seconds: float, tmp: Path, tag: str, truth: bool = False):
    nmea = tmp / f"{tag}.nmea"
    cmd = [str(bindir / "lpsd"), "--config", str(cfg), "--serial", f"file:{nmea}"]
    cmd += ["--duration", str(seconds)]
    if truth:
        cmd += ["--truth", str(tmp / f"{tag}.truth.csv")]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    summary = {}
    for line in p.stderr.splitlines():
        if "summary " in line:
            summary = json.loads(line.split("summary ", 1)[1])
    return nmea, summary


def sim_times(words: list[list[str]], truth_csv: Path) -> dict[str, float]:
    """hhmmss.ss -> simulation time, from the truth's x on the default pass (x = v t)."""
    tr = np.loadtxt(truth_csv, delimiter=",", skiprows=1)
    by_utc = {}
    for row in tr:
        utc_s = row[0] * 1e-9
        day = utc_s % 86400
        by_utc[f"{int(day // 3600):02d}{int(day % 3600 // 60):02d}{day % 60:05.2f}"] = (
            row[1] / SPEED_MPS
        )
    return by_utc


def bump_runs(bindir: Path, tmp: Path, seeds: list[int], axes: list[str], at: float, after: float):
    latencies = []
    for axis in axes:
        rot = [0.0, 0.0, 0.0]
        rot[AXES[axis]] = 0.5
        for seed in seeds:
            scen, cfg = tmp / f"b_{axis}_{seed}.yaml", tmp / f"b_{axis}_{seed}_cfg.yaml"
            scenario(scen, seed, ("front", rot, at))
            config(cfg, scen)
            nmea, summ = run_lpsd(bindir, cfg, at + after, tmp, f"b_{axis}_{seed}", truth=True)
            words = plps(nmea)
            t_of = sim_times(words, tmp / f"b_{axis}_{seed}.truth.csv")
            flagged = [t_of[w[1]] for w in words if len(w) > 15 and w[15] == "F" and w[1] in t_of]
            early = [t for t in flagged if t < at]
            first = min((t for t in flagged if t >= at), default=None)
            states = [w[13] for w in words if w[1] in t_of and t_of[w[1]] > at + 1]
            d = summ.get("drift", {})
            cams = d.get("cameras", {})
            rel = np.array(cams.get("front", {}).get("rotation_deg", [0, 0, 0])) - np.array(
                cams.get("rear", {}).get("rotation_deg", [0, 0, 0])
            )
            lat = None if first is None else first - at
            latencies.append(lat)
            share = {s: round(100 * states.count(s) / max(1, len(states))) for s in "VDCN"}
            print(
                f"  {axis:5s} seed {seed}: flagged {'never' if lat is None else f'{lat:.1f} s'}"
                f" after the bump; flagged before it: {len(early)} epochs; front - rear "
                f"estimate [{rel[0]:+.3f} {rel[1]:+.3f} {rel[2]:+.3f}] deg (true {rot}); "
                f"state after the bump V/D/C/N % {share}",
                flush=True,
            )
    got = [x for x in latencies if x is not None]
    if got:
        print(
            f"time to flag: median {statistics.median(got):.1f} s, max {max(got):.1f} s over "
            f"{len(latencies)} runs ({len(latencies) - len(got)} never flagged); target <= 30 s"
        )
    else:
        print("time to flag: never flagged")


def bias_run(bindir: Path, tmp: Path, at: float, after: float) -> None:
    scen, cfg = tmp / "bias.yaml", tmp / "bias_cfg.yaml"
    scenario(scen, 1, ("front", [0.0, 0.0, 0.5], at))
    config(cfg, scen, sigma_deg=BIAS_SIGMA_DEG)
    nmea, _ = run_lpsd(bindir, cfg, at + after, tmp, "bias", truth=True)
    tr = np.loadtxt(tmp / "bias.truth.csv", delimiter=",", skiprows=1)
    truth = {}
    for row in tr:
        day = row[0] * 1e-9 % 86400
        truth[f"{int(day // 3600):02d}{int(day % 3600 // 60):02d}{day % 60:05.2f}"] = row[1:4]
    before, after_e = [], []
    for w in plps(nmea):
        if w[1] not in truth or not w[2] or w[13] not in "VD":
            continue
        x = np.array([float(w[2]), float(w[3]), float(w[4])])
        t = truth[w[1]][0] / SPEED_MPS
        e = x - truth[w[1]]
        if 2 < t < at:
            before.append(e)
        elif t > at + 1:
            after_e.append(e)
    for name, es in (("before", before), ("after", after_e)):
        if es:
            m = np.mean(es, axis=0)
            print(
                f"position error {name} the 0.5 deg front yaw bump "
                f"(bearing floor {BIAS_SIGMA_DEG} deg, "
                f"{len(es)} fixes): mean [{100 * m[0]:+.1f} {100 * m[1]:+.1f} {100 * m[2]:+.1f}] "
                f"cm, mean horizontal {100 * np.mean([np.hypot(v[0], v[1]) for v in es]):.1f} cm"
            )


def hour_run(bindir: Path, tmp: Path, seconds: float, drive: str, reuse: str | None) -> None:
    if reuse:
        nmea, summ = Path(reuse), {}
    else:
        scen, cfg = tmp / "hour.yaml", tmp / "hour_cfg.yaml"
        scenario(scen, 1, None, shuttle_s=seconds if drive == "shuttle" else 0)
        config(cfg, scen)
        nmea, summ = run_lpsd(bindir, cfg, seconds, tmp, "hour")
    words = plps(nmea)
    letters = [w[15] if len(w) > 15 else "" for w in words]
    flagged = letters.count("F")
    print(
        f"false flags: {flagged} of {len(words)} epochs flagged over {len(words) / 10:.0f} s "
        f"({drive}); drift letters O {letters.count('O')}, U {letters.count('U')}, none "
        f"{letters.count('')}; target 0"
    )
    if summ.get("drift"):
        print(f"  final monitor state: {json.dumps(summ['drift'])}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--axes", default="yaw,pitch,roll")
    ap.add_argument("--bump-at", type=float, default=10)
    ap.add_argument("--after", type=float, default=40, help="seconds run after the bump")
    ap.add_argument("--hour-seconds", type=float, default=3600, help="0: skip")
    ap.add_argument("--hour-drive", choices=["shuttle", "default"], default="shuttle")
    ap.add_argument("--hour-nmea", help="count the flags of this earlier run's NMEA instead")
    args = ap.parse_args()
    bindir = Path(args.build) / "bin"
    with tempfile.TemporaryDirectory(prefix="drift-bench-") as d:
        tmp = Path(d)
        seeds = [int(s) for s in args.seeds.split(",") if s]
        axes = [a for a in args.axes.split(",") if a]
        print(f"bump runs: 0.5 deg front-camera rotation at t = {args.bump_at} s, pace asap")
        bump_runs(bindir, tmp, seeds, axes, args.bump_at, args.after)
        bias_run(bindir, tmp, args.bump_at, min(args.after, 40))
        if args.hour_seconds > 0 or args.hour_nmea:
            hour_run(bindir, tmp, args.hour_seconds, args.hour_drive, args.hour_nmea)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
