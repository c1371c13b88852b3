"""In-field refinement against known truth (issue 8, the field target): from a drive of the
default scenario, starting with the thesis' kind of calibration error, does the refinement bring
the position bias below 1 cm and the beacon re-projection below 0.05 px?

lpsd records an observation log of the default scenario (synthetic, as fast as possible) with
the true rig; lps-field-calibrate refines a copy of the config with both cameras' focal lengths
2 % long and the rear camera yawed and pitched (default 1.5 deg, 0.5 deg). Printed: per-camera RMS
re-projection before / after against the noise the centroids' sigma allow; each parameter's error
against truth in its reported sigma; and the bias (mean) and RMS of the bundle adjustment's epoch
positions against the simulator's truth, fitted with the starting and with the refined calibration.
The front camera is the gauge (docs/calibration.md): its mounting is not perturbed.
Usage: bench/field_calibrate_bench.py [--build build] [--seconds 300] [--log obs.jsonl]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "firmware/config"
REAR_R = "R_body_camera: [[0, 0, -1], [1, 0, 0], [0, -1, 0]]"
F = "fx: 811.6, fy: 811.6"


def rot(axis: int, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def config(path: Path, focal: float = 1.0, rear_delta: np.ndarray | None = None) -> None:
    text = (CFG / "default.yaml").read_text()
    text = text.replace("file: default_map.yaml", f"file: {CFG / 'default_map.yaml'}")
    text = text.replace(
        "scenario: ../../tests/scenarios/default.yaml",
        f"scenario: {ROOT / 'tests/scenarios/default.yaml'}",
    )
    text = text.replace("pace: realtime", "pace: asap")
    text = text.replace(F, f"fx: {811.6 * focal!r}, fy: {811.6 * focal!r}")
    if rear_delta is not None:
        r = rear_delta @ np.array([[0, 0, -1], [1, 0, 0], [0, -1, 0]], float)
        text = text.replace(REAR_R, f"R_body_camera: {r.tolist()!r}")
    path.write_text(text)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--seconds", type=float, default=300)
    ap.add_argument("--log", help="reuse this observation log (recorded with the true rig)")
    ap.add_argument("--focal-error", type=float, default=0.02)
    ap.add_argument("--rear-yaw-deg", type=float, default=1.5)
    ap.add_argument("--rear-pitch-deg", type=float, default=0.5)
    ap.add_argument("--free", default="f,cx,cy,k1,k2,rotation")
    args = ap.parse_args()
    bindir = Path(args.build) / "bin"
    tmp = Path(tempfile.mkdtemp(prefix="field-bench-"))
    truth_cfg, start_cfg = tmp / "truth.yaml", tmp / "start.yaml"
    config(truth_cfg)
    delta = rot(2, args.rear_yaw_deg) @ rot(1, args.rear_pitch_deg)
    config(start_cfg, 1 + args.focal_error, delta)
    log = Path(args.log) if args.log else tmp / "obs.jsonl"
    truth_csv = log.with_suffix(".truth.csv")
    if not args.log:
        subprocess.run(
            [str(bindir / "lpsd"), "--config", str(truth_cfg), "--serial", "file:/dev/null"]
            + ["--duration", str(args.seconds), "--observations", str(log)]
            + ["--truth", str(truth_csv), "--quiet"],
            check=True,
        )
    report = tmp / "report.json"
    out = subprocess.run(
        [str(bindir / "lps-field-calibrate"), "--observations", str(log), "--config"]
        + [str(start_cfg), "--out", str(tmp / "refined.yaml"), "--free", args.free]
        + ["--report", str(report)],
        check=True,
        capture_output=True,
        text=True,
    )
    print(out.stdout)
    rep = json.loads(report.read_text())
    truth_rot = delta.T  # the rotation that takes the start back to truth (body frame)
    w = truth_rot_vec = np.zeros(3)
    cos = (np.trace(truth_rot) - 1) / 2
    ang = math.acos(max(-1.0, min(1.0, cos)))
    if ang > 0:
        w = (
            ang
            / (2 * math.sin(ang))
            * np.array(
                [
                    truth_rot[2, 1] - truth_rot[1, 2],
                    truth_rot[0, 2] - truth_rot[2, 0],
                    truth_rot[1, 0] - truth_rot[0, 1],
                ]
            )
        )
    truth_rot_vec = w
    print("parameter errors against truth, in reported sigma:")
    for p in rep["parameters"]:
        name = p["name"]
        if name in ("f", "fx", "fy"):
            t = 811.6
        elif name == "cx":
            t = 727.5
        elif name == "cy":
            t = 543.5
        elif name in ("k1", "k2"):
            t = 0.0
        elif name.startswith("rotation_") and p["camera"] == "rear":
            t = truth_rot_vec["xyz".index(name[-1])]
        else:
            continue
        err = p["estimate"] - t
        scale = 180 / math.pi if name.startswith("rotation") else 1
        print(
            f"  {p['camera']:6} {name:11} error {err * scale: .3g} = {err / p['sigma']: .2f} sigma"
            + ("" if p["determined"] else "  (not determined: prior kept)")
        )
    # Epoch positions against truth: t_ns -> utc from the log's epochs, truth by utc.
    utc = {}
    for line in log.read_text().splitlines():
        r = json.loads(line)
        if r["type"] == "epoch":
            utc[r["t_ns"]] = r["utc_ns"]
    tr = np.loadtxt(truth_csv, delimiter=",", skiprows=1)
    for key in ("epochs_before", "epochs_after"):
        errs = []
        for e in rep[key]:
            u = utc[e["t_ns"]]
            true = np.array([np.interp(u, tr[:, 0], tr[:, i]) for i in (1, 2, 3)])
            errs.append(np.array(e["position_m"]) - true)
        errs = np.array(errs)
        bias, rms = errs.mean(axis=0), np.sqrt((errs**2).mean(axis=0))
        print(
            f"{key}: {len(errs)} epochs, position bias E N U = {np.round(bias * 100, 2)} cm, "
            f"RMS {np.round(rms * 100, 2)} cm"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
