#!/usr/bin/env python3
"""ChArUco and rig calibration against lps-sim-board's truth (docs/calibration.md).

ChArUco case, per model (pinhole, fisheye): a 1456 x 1088 sensor, `--views` views of a 10x7-square
DICT_4X4_50 board, the last 3 partly out of the frame; printed: the RMS against the noise limit
(test_calibrate.py's formula), the corner error split into image noise (noisy - noise-free
detection) and the detector's bias (noise-free detection - truth), the same error with the
chessboard path's cornerSubPix window (0.3 x spacing) as the peer, and each parameter's error in σ.
Rig case: a pinhole (6 mm) and a fisheye camera 0.12 m apart, yawed 20° apart, `--views`
shared views of a 7x6-square board and 3 single-camera views each; printed: the relative
rotation and translation errors against the joint fit's σ, and against the σ of the fit with the
intrinsics held fixed (which ignores their uncertainty).
Usage: bench/calibrate_charuco_bench.py [--build build] [--views 15] [--seed 1]
                                        [--cases charuco,rig]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

import cv2  # noqa: E402
from lps import calibrate as cal_mod  # noqa: E402
from lps import charuco  # noqa: E402
from lps import rig_calibrate as rc  # noqa: E402

SENSOR = "1456,1088"
MODELS = {
    "pinhole": ("1740,1740,731.3,540.8", "-0.21,0.12,4e-4,-3e-4,-0.03"),
    "fisheye": ("560,560,729.6,545.2", "0.03,-0.012,0.004,-6e-4"),
}
RIG = """\
cameras:
  - name: left
    model: pinhole
    intrinsics: {width: 1456, height: 1088, fx: 1740, fy: 1740, cx: 731.3, cy: 540.8,
                 distortion: [-0.21, 0.12, 4.0e-4, -3.0e-4, -0.03]}
    rpy_body_camera_deg: [-91.5, 2.0, -84.0]
    t_body_camera_m: [1.2, 0.15, 1.5]
  - name: right
    model: fisheye
    intrinsics: {width: 1456, height: 1088, fx: 1450, fy: 1450, cx: 729.6, cy: 545.2,
                 k: [0.03, -0.012, 0.004, -6.0e-4]}
    rpy_body_camera_deg: [-89.0, -1.0, -104.0]
    t_body_camera_m: [1.21, 0.03, 1.49]
"""


def errors_by_id(ids_list, pts_list, names, truth) -> np.ndarray:
    by_name = {v["image"]: v for v in truth["views"]}
    out = []
    for name, ids, pts in zip(names, ids_list, pts_list, strict=True):
        v = by_name[name]
        true = dict(zip(v["charuco_ids"], map(np.array, v["charuco_px"]), strict=True))
        out.append(np.array([p - true[int(i)] for i, p in zip(ids, pts, strict=True)]))
    return np.concatenate(out)


def detect_set(folder: Path, board, window: float | None):
    """(names, ids, corners) of every image; window: cornerSubPix half-window / spacing (None:
    lps.charuco's own rule)."""
    det = charuco.Detector(board)
    names, ids_l, pts_l = [], [], []
    for path in sorted(folder.glob("view_*.png")):
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        ids, pts, _ = det.detect(gray)
        if ids is None:
            continue
        if window is not None:
            c, i = det.detector.detectBoard(gray)[:2]
            order = np.argsort(i.ravel())
            ids, raw = i.ravel()[order], c.reshape(-1, 2)[order].astype(np.float32)
            grid = dict(zip(ids, raw, strict=True))
            sp = [np.linalg.norm(grid[k] - grid[k + 1]) for k in grid if k + 1 in grid]
            half = int(np.clip(window * min(sp), 3, 11))
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
            pts = cv2.cornerSubPix(gray, raw.reshape(-1, 1, 2), (half, half), (-1, -1), crit)
            pts = pts.reshape(-1, 2).astype(np.float64)
        names.append(path.name)
        ids_l.append(ids)
        pts_l.append(pts)
    return names, ids_l, pts_l


def rms_axis(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e * e)))


def charuco_case(sim: Path, model: str, views: int, seed: int) -> None:
    K, D = MODELS[model]
    board = charuco.CharucoBoard(10, 7, 0.04, 0.028)
    with tempfile.TemporaryDirectory() as tmp:
        noisy, clean = Path(tmp) / "noisy", Path(tmp) / "clean"
        base = [str(sim), "--model", model, "--intrinsics", f"{SENSOR},{K}", "--distortion", D]
        base += ["--board-type", "charuco", "--board", "10x7", "--square-m", "0.04"]
        base += ["--views", str(views), "--seed", str(seed), "--partial-views", "3"]
        t0 = time.perf_counter()
        subprocess.run([*base, "--out", str(noisy)], check=True, capture_output=True)
        subprocess.run([*base, "--out", str(clean), "--no-noise"], check=True, capture_output=True)
        t_sim = time.perf_counter() - t0
        truth = json.loads((noisy / "truth.json").read_text())
        t0 = time.perf_counter()
        cal = charuco.calibrate(cal_mod.list_images(noisy), board, model)
        t_cal = time.perf_counter() - t0
        e = errors_by_id(cal.ids, cal.image_points, [p.name for p in cal.views], truth)
        n2 = e.size
        limit = float(np.sqrt(np.mean(np.sum(e * e, axis=1)) * (n2 - cal.n_params) / n2))
        # Noise vs bias on the views detected in both renders, per shared corner id.
        nn, ni, npts = detect_set(noisy, board, None)
        cn, ci, cpts = detect_set(clean, board, None)
        cmap = {n: dict(zip(i, p, strict=True)) for n, i, p in zip(cn, ci, cpts, strict=True)}
        noise = np.concatenate(
            [
                np.array([p - cmap[n][k] for k, p in zip(i, pts, strict=True) if k in cmap[n]])
                for n, i, pts in zip(nn, ni, npts, strict=True)
                if n in cmap
            ]
        )
        bias = errors_by_id(ci, cpts, cn, json.loads((clean / "truth.json").read_text()))
        pn, pi, ppts = detect_set(noisy, board, 0.3)
        peer = errors_by_id(pi, ppts, pn, truth)
        t = truth["intrinsics"]
        coeffs = t["distortion"] if model == "pinhole" else t["k"]
        true = dict(fx=t["fx"], fy=t["fy"], cx=t["cx"], cy=t["cy"], k1=coeffs[0], k2=coeffs[1])
        partial = [v["image"] for v in truth["views"][-3:]]
        used = {p.name: len(i) for p, i in zip(cal.views, cal.ids, strict=True)}
        print(
            f"charuco {model}: {len(cal.views)}/{views} views used "
            f"(partial: {', '.join(f'{n} {used.get(n, 0)} corners' for n in partial)}), "
            f"{e.shape[0]} corners; RMS {cal.rms_px:.4f} px, noise-limited {limit:.4f} px, "
            f"ratio {cal.rms_px / limit:.3f}"
        )
        print(
            f"  corner error {rms_axis(e):.4f} px/axis = noise {rms_axis(noise):.4f} (+) "
            f"detector bias {rms_axis(bias):.4f}; chessboard-path window (0.3 x spacing): "
            f"{rms_axis(peer):.4f} px/axis ({rms_axis(peer) / rms_axis(e):.2f}x ours)"
        )
        print(
            "  error/sigma: "
            + ", ".join(f"{n} {(cal.values[n] - v) / cal.sigma[n]:+.2f}" for n, v in true.items())
        )
        print(f"  time: simulate {t_sim:.1f} s (both renders), detect + calibrate {t_cal:.1f} s")


def rig_case(sim: Path, views: int, seed: int) -> None:
    board = charuco.CharucoBoard(7, 6, 0.045, 0.7 * 0.045)
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "rig.yaml").write_text(RIG)
        out = Path(tmp) / "images"
        cmd = [str(sim), "--rig", str(Path(tmp) / "rig.yaml"), "--out", str(out)]
        cmd += ["--board-type", "charuco", "--board", "7x6", "--square-m", "0.045"]
        cmd += ["--views", str(views), "--single-views", "3", "--fill", "0.3,0.45"]
        cmd += ["--seed", str(seed)]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        t_sim = time.perf_counter() - t0
        truth = json.loads((out / "rig_truth.json").read_text())
        cam = next(c for c in truth["cameras"] if c["name"] == "right")["from_reference"]
        R_true = np.array(cam["R_camera_reference"]).T
        t_true = -R_true @ np.array(cam["t_camera_reference_m"])
        t0 = time.perf_counter()
        rig = rc.calibrate_rig_folder(out, board, "pinhole", {"right": "fisheye"})
        t_cal = time.perf_counter() - t0
        fixed = rc.calibrate_rig(rig.cameras, "left", 4, None, free_intrinsics=False)
        for label, r in (("joint (intrinsics refined)", rig), ("intrinsics fixed", fixed)):
            d = np.degrees(rc._rvec(R_true.T @ r.R_ref_camera["right"]))
            dt = r.t_ref_camera_m["right"] - t_true
            sr, st = r.sigma_rot_deg["right"], r.sigma_t_m["right"]
            print(
                f"rig {label}: {len(r.shared_views)} shared views, RMS {r.rms_px:.4f} px; "
                f"rotation error {np.linalg.norm(d):.4f} deg, per axis / sigma "
                + " ".join(f"{x:+.2f}" for x in d / sr)
                + f" (sigma {' '.join(f'{x:.4f}' for x in sr)} deg); translation error "
                f"{np.linalg.norm(dt) * 1e3:.3f} mm, / sigma "
                + " ".join(f"{x:+.2f}" for x in dt / st)
                + f" (sigma {' '.join(f'{x * 1e3:.3f}' for x in st)} mm)"
            )
        print(f"  time: simulate {t_sim:.1f} s, calibrate (both cameras + rig) {t_cal:.1f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--views", type=int, default=15)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cases", default="charuco,rig")
    args = ap.parse_args()
    sim = Path(args.build) / "bin" / "lps-sim-board"
    if not sim.is_file():
        print(f"{sim} missing: build lps-sim-board first", file=sys.stderr)
        return 1
    cases = args.cases.split(",")
    if "charuco" in cases:
        for model in MODELS:
            charuco_case(sim, model, args.views, args.seed)
    if "rig" in cases:
        rig_case(sim, args.views, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
