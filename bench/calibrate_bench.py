"""Checkerboard calibration against known truth: re-projection error vs what the images allow.

For each model, lps-sim-board renders the same board poses twice (noisy, and noise-free), then
lps calibrate's library calibrates the noisy set. Printed per model:
- RMS re-projection error / the noise-limited value (sqrt(mean |e|^2 (2n - p) / 2n), e the
  detected corners' error against the simulator's true pixels: the issue's target is 1 +- 0.10);
- the corner error split into image noise (noisy - noise-free detection) and the detector's
  own bias (noise-free detection - truth);
- each intrinsic parameter's error in its reported sigma.
Usage: bench/calibrate_bench.py [--build build] [--views 15] [--seed 1] [--size 1456x1088]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))

from lps import calibrate as cal_mod  # noqa: E402

MODELS = {
    "pinhole": (1.195, "-0.21,0.12,4e-4,-3e-4,-0.03"),  # fx = 1.195 W (a 6 mm lens, 3.45 um)
    "fisheye": (0.385, "0.03,-0.012,0.004,-6e-4"),  # fx = 0.385 W (2.7 mm)
}


def match(detected: np.ndarray, true: np.ndarray) -> np.ndarray:
    if np.linalg.norm(detected[0] - true[0]) > np.linalg.norm(detected[0] - true[-1]):
        detected = detected[::-1]
    return detected


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--views", type=int, default=15)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--size", default="1456x1088")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    sim = Path(args.build) / "bin" / "lps-sim-board"
    board = cal_mod.Board(9, 6, 0.04)
    for model, (f_rel, dist) in MODELS.items():
        with tempfile.TemporaryDirectory() as tmp:
            dirs = {}
            for name, extra in (("noisy", []), ("clean", ["--no-noise"])):
                out = Path(tmp) / name
                intr = f"{w},{h},{f_rel * w},{f_rel * w},{0.502 * (w - 1)},{0.497 * (h - 1)}"
                subprocess.run(
                    [str(sim), "--out", str(out), "--model", model, "--intrinsics", intr]
                    + ["--distortion", dist, "--views", str(args.views), "--seed", str(args.seed)]
                    + extra,
                    check=True,
                    capture_output=True,
                )
                dirs[name] = out
            truth = json.loads((dirs["noisy"] / "truth.json").read_text())
            cal = cal_mod.calibrate(cal_mod.list_images(dirs["noisy"]), board, model)
            by_name = {v["image"]: np.array(v["corners_px"]) for v in truth["views"]}
            total, noise, bias = [], [], []
            for path, pts in zip(cal.views, cal.image_points, strict=True):
                true = by_name[path.name]
                pts = match(pts, true)
                total.append(pts - true)
                gray = cv2.imread(str(dirs["clean"] / path.name), cv2.IMREAD_GRAYSCALE)
                clean, _ = cal_mod.detect_corners(gray, board)
                if clean is not None:
                    clean = match(clean, true)
                    noise.append(pts - clean)
                    bias.append(clean - true)
            rms2 = lambda e: float(np.sqrt(np.mean(np.sum(np.concatenate(e) ** 2, axis=1))))  # noqa: E731
            n2 = 2 * sum(len(e) for e in total)
            limit = rms2(total) * np.sqrt((n2 - cal.n_params) / n2)
            t = truth["intrinsics"]
            coeffs = t["distortion"] if model == "pinhole" else t["k"]
            true = dict(fx=t["fx"], fy=t["fy"], cx=t["cx"], cy=t["cy"], k1=coeffs[0], k2=coeffs[1])
            sig = " ".join(
                f"{k} {(cal.values[k] - v) / cal.sigma[k]:+.2f}" for k, v in true.items()
            )
            print(
                f"calibrate {model:7s} {w}x{h} {len(cal.views)} views: RMS {cal.rms_px:.4f} px, "
                f"noise-limited {limit:.4f} px, ratio {cal.rms_px / limit:.3f} (target 1 +- 0.10); "
                f"corner error {rms2(total):.4f} px = noise {rms2(noise):.4f} (+) detector bias "
                f"{rms2(bias):.4f}; parameter error / sigma: {sig}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
