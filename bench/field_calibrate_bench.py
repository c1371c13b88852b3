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
import yaml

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


def load_rig(path: Path) -> dict:
    """Camera name -> (fx, fy, cx, cy, distortion[5], R_body_camera, t_body_camera) from an lpsd
    config (rig: cameras:) or a rig YAML (cameras:), pinhole cameras only."""
    doc = yaml.safe_load(path.read_text())
    cams = doc["rig"]["cameras"] if "rig" in doc else doc["cameras"]
    out = {}
    for c in cams:
        k = c["intrinsics"]
        assert c["model"] == "pinhole", c["model"]
        d = list(k.get("distortion", [])) + [0.0] * 5
        out[c["name"]] = (
            float(k["fx"]),
            float(k["fy"]),
            float(k["cx"]),
            float(k["cy"]),
            np.array(d[:5], float),
            np.array(c["R_body_camera"], float),
            np.array(c["t_body_camera_m"], float),
        )
    return out


def project(cam: tuple, p_body: np.ndarray) -> np.ndarray:
    """OpenCV's pinhole with k1 k2 p1 p2 k3 (docs/camera_models.md) of body-frame points (N x 3)."""
    fx, fy, cx, cy, (k1, k2, p1, p2, k3), r_bc, t_bc = cam
    pc = (p_body - t_bc) @ r_bc  # R_body_camera^T (p - t), row-wise
    x, y = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([fx * xd + cx, fy * yd + cy], axis=1)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_world_body from the truth CSV's roll/pitch/yaw in degrees (ZYX, docs/conventions.md)."""
    return rot(2, yaw) @ rot(1, pitch) @ rot(0, roll)


def calibration_error_px(log: Path, truth_csv: Path, true_rig: dict, rig: dict) -> dict:
    """Per camera, the RMS distance between where `rig` and the true rig put each observed
    beacon, both from the true pose: the calibration's own re-projection error at the beacons,
    without the centroids' noise (which the fit's residual RMS contains and no calibration can
    remove)."""
    beacons = {
        int(b["id"]): np.array(b["enu_m"], float)
        for b in yaml.safe_load((CFG / "default_map.yaml").read_text())["beacons"]
    }
    obs, offset = [], None
    for line in log.read_text().splitlines():
        r = json.loads(line)
        if r["type"] == "observation":
            obs.append((r["t_ns"], r["camera"], r["id"]))
        elif r["type"] == "epoch" and offset is None:
            offset = r["utc_ns"] - r["t_ns"]
    tr = np.loadtxt(truth_csv, delimiter=",", skiprows=1)
    pts_by_cam = {}
    for name in true_rig:
        rows = [(t, b) for t, c, b in obs if c == name]
        if not rows:
            continue
        u = np.array([t + offset for t, _ in rows], float)
        cols = [np.interp(u, tr[:, 0], tr[:, i]) for i in range(1, 7)]
        pts = []
        for i, (_, b) in enumerate(rows):
            rwb = rpy_matrix(*(cols[j][i] for j in (3, 4, 5)))
            pw = np.array([cols[0][i], cols[1][i], cols[2][i]])
            pts.append(rwb.T @ (beacons[b] - pw))
        pts_by_cam[name] = np.array(pts)

    def residuals(x: np.ndarray) -> dict:
        # The body frame moved by (rotation x[:3], translation x[3:]) for the candidate rig.
        r = rot_vec(x[:3])
        return {
            n: (project(rig[n], p @ r.T + x[3:]) - project(true_rig[n], p)).ravel()
            for n, p in pts_by_cam.items()
        }

    # Gauss-Newton on the 6 gauge parameters (numeric Jacobian, a handful of iterations).
    x = np.zeros(6)
    for _ in range(8):
        f0 = np.concatenate(list(residuals(x).values()))
        jac = np.empty((f0.size, 6))
        for k in range(6):
            dx = np.zeros(6)
            dx[k] = 1e-7 if k < 3 else 1e-5
            jac[:, k] = (np.concatenate(list(residuals(x + dx).values())) - f0) / dx[k]
        step = np.linalg.lstsq(jac, -f0, rcond=None)[0]
        x += step
        if np.abs(step[:3]).max() < 1e-12 and np.abs(step[3:]).max() < 1e-9:
            break
    rms = lambda d: float(np.sqrt((d.reshape(-1, 2) ** 2).sum(axis=1).mean()))  # noqa: E731
    return {
        "true_poses": {n: rms(d) for n, d in residuals(np.zeros(6)).items()},
        "up_to_gauge": {n: rms(d) for n, d in residuals(x).items()},
        "gauge_rotation_deg": np.degrees(x[:3]).tolist(),
        "gauge_translation_mm": (1000 * x[3:]).tolist(),
    }


def rot_log(r: np.ndarray) -> np.ndarray:
    """The rotation vector (rad) of rotation matrix r."""
    ang = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))
    if ang < 1e-15:
        return np.zeros(3)
    return (
        ang
        / (2 * math.sin(ang))
        * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    )


def rot_vec(w: np.ndarray) -> np.ndarray:
    """Rodrigues: the rotation matrix of rotation vector w (rad)."""
    t = float(np.linalg.norm(w))
    if t < 1e-15:
        return np.eye(3)
    k = w / t
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(t) * kx + (1 - math.cos(t)) * kx @ kx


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
    # A rotation's error is the rotation between the estimate and the truth, log(R_est R_true^T)
    # in the body frame (what the covariance of the left perturbation describes), not the
    # difference of the rotation vectors: with the rear yawed 1.5 deg, a pitch error d adds
    # d x phi / 2 to the vector's x component (0.0038 deg for d = 0.29 deg), which compared with
    # the well-determined roll's sigma (1.5e-5 deg) read as a 250-sigma roll error.
    est_rot = {
        p["name"][-1]: p["estimate"]
        for p in rep["parameters"]
        if p["name"].startswith("rotation_") and p["camera"] == "rear"
    }
    rot_err = np.zeros(3)
    if est_rot:
        phi = np.array([est_rot.get(a, 0.0) for a in "xyz"])
        rot_err = rot_log(rot_vec(phi) @ rot_vec(truth_rot_vec).T)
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
        if name.startswith("rotation_") and p["camera"] == "rear":
            err = rot_err["xyz".index(name[-1])]
        scale = 180 / math.pi if name.startswith("rotation") else 1
        print(
            f"  {p['camera']:6} {name:11} error {err * scale: .3g} = {err / p['sigma']: .2f} sigma"
            + ("" if p["determined"] else "  (not determined: prior kept)")
        )
    true_rig = load_rig(truth_cfg)
    for label, rig_path in (("start", start_cfg), ("refined", tmp / "refined.yaml")):
        ce = calibration_error_px(log, truth_csv, true_rig, load_rig(rig_path))
        print(
            f"calibration error at the beacons, {label} vs true model (RMS px): with the true"
            " poses "
            + ", ".join(f"{k} {v:.4f}" for k, v in ce["true_poses"].items())
            + "; up to the body frame's gauge "
            + ", ".join(f"{k} {v:.4f}" for k, v in ce["up_to_gauge"].items())
            + f" (gauge rotation {np.round(ce['gauge_rotation_deg'], 4)} deg,"
            + f" translation {np.round(ce['gauge_translation_mm'], 2)} mm)"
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
