"""Checkerboard calibration against known truth: re-projection error vs what the images allow.

For each model, lps-sim-board renders the same board poses twice (noisy, and noise-free), then
lps calibrate's library calibrates the noisy set. Printed per model:
- RMS re-projection error / the noise-limited value (sqrt(mean |e|^2 (2n - p) / 2n), e the
  detected corners' error against the simulator's true pixels: the issue's target is 1 +- 0.10);
- the corner error split into image noise (noisy - noise-free detection) and the detector's
  own bias (noise-free detection - truth);
- each intrinsic parameter's error in its reported sigma.
Ocam (lps.ocam_fit): the thesis' OCamCalib model (1280 x 720, docs/camera_models.md) with an
aligned mirror and with the camera tilted against the mirror axis (lps-sim-board
--mirror-tilt-deg): RMS / noise limit, parameter error / sigma (in the fit's gauge e = 0), the
centre's move against f tan(tilt), and the ray bias over the image (every 16th pixel, after the
best rotation) of the fit to the noisy images and of a fit to the true corners (model error only;
also at the board corners, the region the boards covered).
Usage: bench/calibrate_bench.py [--build build] [--views 15] [--seed 1] [--size 1456x1088]
                                [--models pinhole,fisheye,ocam] [--ocam-tilts 0,1.5]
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
from lps import ocam_fit  # noqa: E402

MODELS = {
    "pinhole": (1.195, "-0.21,0.12,4e-4,-3e-4,-0.03"),  # fx = 1.195 W (a 6 mm lens, 3.45 um)
    "fisheye": (0.385, "0.03,-0.012,0.004,-6e-4"),  # fx = 0.385 W (2.7 mm)
}


def match(detected: np.ndarray, true: np.ndarray) -> np.ndarray:
    if np.linalg.norm(detected[0] - true[0]) > np.linalg.norm(detected[0] - true[-1]):
        detected = detected[::-1]
    return detected


THESIS_OCAM = dict(
    centre=(638.74, 361.32),  # ours: MATLAB's 1-based (row 362.32, col 639.74) minus one
    affine=(0.999780, -0.000091, -0.000002),
    pol=[-239.72, 0.0, 5.85e-5, -2.64e-7, 5.45e-10],
)


def ocam_case(sim: Path, views: int, seed: int, tilt: float) -> None:
    truth_model = ocam_fit.OcamModel(
        1280, 720, THESIS_OCAM["centre"], *THESIS_OCAM["affine"], np.array(THESIS_OCAM["pol"])
    )
    board = cal_mod.Board(9, 6, 0.04)
    with tempfile.TemporaryDirectory() as tmp:
        rig = Path(tmp) / "rig.yaml"
        rig.write_text(
            "cameras:\n  - name: omni\n    model: ocam\n    intrinsics:\n"
            "      width: 1280\n      height: 720\n"
            f"      centre_px: [{THESIS_OCAM['centre'][0]}, {THESIS_OCAM['centre'][1]}]\n"
            f"      affine: [{', '.join(map(str, THESIS_OCAM['affine']))}]\n"
            f"      pol: [{', '.join(map(str, THESIS_OCAM['pol']))}]\n"
            "    rpy_body_camera_deg: [-90, 0, -90]\n"
        )
        out = Path(tmp) / "noisy"
        cmd = [str(sim), "--calibration", str(rig), "--out", str(out), "--views", str(views)]
        cmd += (
            ["--seed", str(seed), "--mirror-tilt-deg", f"{tilt},0"]
            if tilt
            else ["--seed", str(seed)]
        )
        subprocess.run(cmd, check=True, capture_output=True)
        truth = json.loads((out / "truth.json").read_text())
        cal = cal_mod.calibrate(cal_mod.list_images(out), board, "ocam")
        by_name = {v["image"]: np.array(v["corners_px"]) for v in truth["views"]}
        err = np.concatenate(
            [
                match(p, by_name[v.name]) - by_name[v.name]
                for v, p in zip(cal.views, cal.image_points, strict=True)
            ]
        )
        n2 = err.size
        limit = float(np.sqrt(np.mean(np.sum(err**2, axis=1)) * (n2 - cal.n_params) / n2))
        H = np.eye(3)
        if tilt:
            t = truth["mirror_tilt"]
            H = ocam_fit.tilt_homography(truth_model.centre, t["tilt_deg"], t["camera_focal_px"])
        u, v = np.meshgrid(np.arange(0, 1280, 16.0), np.arange(0, 720, 16.0))
        grid = np.stack([u.ravel(), v.ravel()], axis=1)
        h = np.hstack([grid, np.ones((len(grid), 1))]) @ H.T
        true_rays = truth_model.cam2world(h[:, :2] / h[:, 2:])
        bias = ocam_fit.ray_bias_deg(cal.model_fit, true_rays, grid)
        pts = [np.array(v["corners_px"]) for v in truth["views"]]
        exact = ocam_fit.solve(board.object_points(), list(range(len(pts))), pts, (1280, 720))
        exact_bias = ocam_fit.ray_bias_deg(exact.model_fit, true_rays, grid)
        # Where the boards were: the true corners, their true rays through the same homography.
        corners = np.concatenate(pts)
        hc = np.hstack([corners, np.ones((len(corners), 1))]) @ H.T
        covered = ocam_fit.ray_bias_deg(
            exact.model_fit, truth_model.cam2world(hc[:, :2] / hc[:, 2:]), corners
        )
        g = ocam_fit.canonical_gauge(truth_model)
        true = {"cu": g.centre[0], "cv": g.centre[1], "c": g.c, "d": g.d, "a0": g.pol[0]}
        true.update({f"a{k}": float(a) for k, a in enumerate(g.pol) if k > 1})
        sig = " ".join(f"{k} {(cal.values[k] - x) / cal.sigma[k]:+.2f}" for k, x in true.items())
        shift = cal.values["cv"] - g.centre[1]
        f_tan = truth["mirror_tilt"]["camera_focal_px"] * np.tan(np.radians(tilt)) if tilt else 0.0
        print(
            f"calibrate ocam    1280x720 tilt {tilt:g} deg, {len(cal.views)} views "
            f"({len(cal.rejected)} rejected): RMS {cal.rms_px:.4f} px, "
            f"noise-limited {limit:.4f} px, "
            f"ratio {cal.rms_px / limit:.3f}; parameter error / sigma: {sig}; centre moved "
            f"{shift:+.2f} px (f tan(tilt) {f_tan:.2f}); ray bias over the image "
            f"{bias[0]:.4f} deg RMS {bias[1]:.4f} max; fit to the true corners: RMS "
            f"{exact.rms_px:.2e} px, ray bias {exact_bias[0]:.4f} deg RMS {exact_bias[1]:.4f} max "
            f"over the image, {covered[0]:.4f} RMS {covered[1]:.4f} max at the board corners"
        )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default="build")
    ap.add_argument("--views", type=int, default=15)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--size", default="1456x1088")
    ap.add_argument("--models", default="pinhole,fisheye,ocam")
    ap.add_argument("--ocam-tilts", default="0,1.5", help="ocam: mirror tilts, degrees")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    sim = Path(args.build) / "bin" / "lps-sim-board"
    board = cal_mod.Board(9, 6, 0.04)
    models = args.models.split(",")
    for model, (f_rel, dist) in MODELS.items():
        if model not in models:
            continue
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
    if "ocam" in models:
        for tilt in (float(x) for x in args.ocam_tilts.split(",")):
            ocam_case(sim, args.views, args.seed, tilt)
    return 0


if __name__ == "__main__":
    sys.exit(main())
