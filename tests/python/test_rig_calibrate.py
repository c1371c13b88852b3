"""lps calibrate --rig against lps-sim-board --rig: two cameras (pinhole and fisheye) of a rig
with known extrinsics see the same ChArUco board poses; some views are seen by one camera only.

Targets: the relative rotation and translation within 3 σ of the truth (σ of the joint fit,
which refines the intrinsics too, so it includes their uncertainty) and the rotation within
0.1° (0.05° is the issue's example; measured on these 800x600 images it is not always reached,
docs/calibration.md); single-camera views serve the intrinsics only; the body frame by both
documented procedures; too few shared views: a clear error, the old file untouched.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pytest
from lps import charuco
from lps import rig_calibrate as rc
from lps.cli import main as lps_main

# Left: pinhole, forward-looking (yawed 6° left, small roll and pitch); right: a fisheye 0.12 m
# to its right, yawed 20° further right, so each camera has a region the other does not see.
RIG = """\
cameras:
  - name: left
    model: pinhole
    intrinsics: {width: 800, height: 600, fx: 900, fy: 900, cx: 401.3, cy: 297.6,
                 distortion: [-0.21, 0.12, 4.0e-4, -3.0e-4, -0.03]}
    rpy_body_camera_deg: [-91.5, 2.0, -84.0]
    t_body_camera_m: [1.2, 0.15, 1.5]
  - name: right
    model: fisheye
    intrinsics: {width: 800, height: 600, fx: 800, fy: 800, cx: 398.4, cy: 302.1,
                 k: [0.03, -0.012, 0.004, -6.0e-4]}
    rpy_body_camera_deg: [-89.0, -1.0, -104.0]
    t_body_camera_m: [1.21, 0.03, 1.49]
"""
LEFT_RPY, LEFT_T = (-91.5, 2.0, -84.0), (1.2, 0.15, 1.5)
SEED = 5
SHARED, SINGLE = 16, 2
BOARD = ["--board", "7x6", "--square-m", "0.045"]


@pytest.fixture(scope="session")
def rig_images(lps_bin, tmp_path_factory):
    root = tmp_path_factory.mktemp("rig")
    (root / "rig.yaml").write_text(RIG)
    out = root / "images"
    cmd = [str(lps_bin("lps-sim-board")), "--rig", str(root / "rig.yaml"), "--out", str(out)]
    cmd += ["--board-type", "charuco", *BOARD, "--views", str(SHARED)]
    cmd += ["--single-views", str(SINGLE), "--fill", "0.3,0.45", "--seed", str(SEED)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    truth = json.loads((out / "rig_truth.json").read_text())
    return root, out, truth


BOARD_SPEC = charuco.CharucoBoard(7, 6, 0.045, 0.7 * 0.045)


@pytest.fixture(scope="session")
def rig(rig_images):
    _, out, _ = rig_images
    return rc.calibrate_rig_folder(out, BOARD_SPEC, "pinhole", {"right": "fisheye"})


def true_pose(truth, name: str, key: str):
    cam = next(c for c in truth["cameras"] if c["name"] == name)[key]
    R = np.array(next(v for k, v in cam.items() if k.startswith("R_")))
    t = np.array(next(v for k, v in cam.items() if k.startswith("t_")))
    return R, t


def rotation_error_deg(R_est, R_true) -> np.ndarray:
    """log(R_true^T R_est): the error about the estimate's own axes (right perturbation)."""
    return np.degrees(rc._rvec(R_true.T @ R_est))


def test_relative_pose_within_sigma(rig, rig_images):
    _, _, truth = rig_images
    R_c_ref, t_c_ref = true_pose(truth, "right", "from_reference")
    R_true, t_true = R_c_ref.T, -R_c_ref.T @ t_c_ref  # right's pose in left's frame
    d = rotation_error_deg(rig.R_ref_camera["right"], R_true)
    dt = rig.t_ref_camera_m["right"] - t_true
    sr, st = rig.sigma_rot_deg["right"], rig.sigma_t_m["right"]
    print(
        f"seed {SEED}: rotation error {np.round(d, 4)} deg (|{np.linalg.norm(d):.4f}|), "
        f"sigma {np.round(sr, 4)}; translation error {np.round(dt * 1e3, 3)} mm, "
        f"sigma {np.round(st * 1e3, 3)} mm; RMS {rig.rms_px:.4f} px"
    )
    assert np.all(np.abs(d) <= 3 * sr), f"seed {SEED}: rotation {d / sr} sigma"
    assert np.all(np.abs(dt) <= 3 * st), f"seed {SEED}: translation {dt / st} sigma"
    assert np.linalg.norm(d) < 0.1
    assert np.linalg.norm(dt) < 2e-3


def test_single_camera_views_serve_the_intrinsics_only(rig, rig_images):
    _, _, truth = rig_images
    only = {v["image"][:-4]: v["seen_by"] for v in truth["views"] if len(v["seen_by"]) == 1}
    assert len(only) == 2 * SINGLE
    by_name = {c.name: c for c in rig.cameras}
    for stem, (name,) in only.items():
        assert stem not in rig.shared_views
        assert stem in by_name[name].views  # in that camera's intrinsic calibration
        other = "right" if name == "left" else "left"
        assert stem not in by_name[other].views
        rejected = {p.stem: r for p, r in by_name[other].cal.rejected}
        assert "no board found" in rejected[stem]
    assert len(rig.shared_views) == SHARED


def test_refined_intrinsics_within_three_sigma(rig, rig_images):
    root, _, _ = rig_images
    truth = rc.load_intrinsics(root / "rig.yaml", "right")
    cam = next(c for c in rig.cameras if c.name == "right")
    for k, name in enumerate(["fx", "fy", "cx", "cy"]):
        true = truth.K[[0, 1, 0, 1][k], [0, 1, 2, 2][k]]
        est = cam.K[[0, 1, 0, 1][k], [0, 1, 2, 2][k]]
        assert abs(est - true) <= 3 * cam.sigma[name], (name, est, true, cam.sigma[name])


def rpy_deg(R) -> tuple[float, float, float]:
    """Inverse of R = Rz(yaw) Ry(pitch) Rx(roll) (docs/conventions.md)."""
    return (
        math.degrees(math.atan2(R[2, 1], R[2, 2])),
        math.degrees(-math.asin(R[2, 0])),
        math.degrees(math.atan2(R[1, 0], R[0, 0])),
    )


def test_body_frame_from_mounting_and_lever_arm(rig, rig_images):
    _, _, truth = rig_images
    rc.to_body(rig, LEFT_RPY, LEFT_T)
    for name in ("left", "right"):
        R_true, t_true = true_pose(truth, name, "body")
        d = rotation_error_deg(rig.R_body_camera[name], R_true)
        dt = rig.t_body_camera_m[name] - t_true
        print(f"{name}: body rotation error {np.linalg.norm(d):.4f} deg, {dt * 1e3} mm")
        assert np.linalg.norm(d) < (1e-9 if name == "left" else 0.1)
        assert np.linalg.norm(dt) < (1e-12 if name == "left" else 2e-3)


def test_body_frame_from_a_surveyed_board(rig, rig_images):
    _, out, truth = rig_images
    # The board of view_003 "surveyed" in the body frame: the truth's pose through left's truth.
    view = json.loads((out / "left" / "truth.json").read_text())["views"][3]
    R_bl, t_bl = true_pose(truth, "left", "body")
    R_lb, t_lb = np.array(view["R_camera_board"]), np.array(view["t_camera_board_m"])
    R_body_board, t_body_board = R_bl @ R_lb, R_bl @ t_lb + t_bl
    rc.to_body(
        rig,
        body_board="view_003",
        board_rpy_body_deg=rpy_deg(R_body_board),
        board_t_body_m=tuple(t_body_board),
    )
    assert "surveyed board in view view_003" in rig.body_procedure
    for name in ("left", "right"):
        R_true, t_true = true_pose(truth, name, "body")
        d = rotation_error_deg(rig.R_body_camera[name], R_true)
        dt = rig.t_body_camera_m[name] - t_true
        print(
            f"{name}: surveyed-board body rotation error {np.linalg.norm(d):.4f} deg, "
            f"{np.round(dt * 1e3, 2)} mm"
        )
        # One view's board pose: ~0.1° and a few mm at 1 m (σ of one view, not of the rig).
        assert np.linalg.norm(d) < 0.3 and np.linalg.norm(dt) < 5e-3


def run_cli(*args) -> int:
    return lps_main(["calibrate", *map(str, args)])


CLI = ["--rig", "--board-type", "charuco", *BOARD, "--camera-model", "right=fisheye"]


def test_cli_writes_a_rig_file_lpsd_loads(rig_images, lps_bin, tmp_path, capsys):
    _, out, _ = rig_images
    images = tmp_path / "images"
    shutil.copytree(out, images, ignore=shutil.ignore_patterns("*.json"))
    rig_file = tmp_path / "rig.yaml"
    body = ["--rpy-body-camera-deg", *LEFT_RPY, "--t-body-camera-m", *LEFT_T]
    assert run_cli(images, *CLI, *body, "--out", rig_file, "--report", tmp_path / "r.png") == 0
    text = rig_file.read_text()
    assert "R_body_camera" in text and "name: right" in text and "model: fisheye" in text
    assert (tmp_path / "r_left.png").is_file() and (tmp_path / "r_right.png").is_file()
    assert "right in left: rotation vector" in capsys.readouterr().out
    # The file loads through camera::load_rig_config, and lps's fisheye model of the right
    # camera projects the true board poses as cv2.fisheye does with the written intrinsics.
    check = tmp_path / "check"
    subprocess.run(
        [str(lps_bin("lps-sim-board")), "--calibration", str(rig_file), "--camera", "right"]
        + ["--poses", str(out / "right" / "truth.json"), "--no-images", "--out", str(check)]
        + ["--board-type", "charuco", *BOARD],
        check=True,
        capture_output=True,
        timeout=60,
    )
    written = rc.load_intrinsics(rig_file, "right")
    ours = json.loads((check / "truth.json").read_text())["views"]
    true = json.loads((out / "right" / "truth.json").read_text())["views"]
    worst, n = 0.0, 0
    for a, b in zip(ours, true, strict=True):
        ids = b["charuco_ids"]  # the corners inside the right camera's image
        if not ids:
            continue
        obj = BOARD_SPEC.object_points(ids)
        ref = charuco.project(
            "fisheye",
            obj,
            np.array(a["rvec"]),
            np.array(a["t_camera_board_m"]),
            written.K,
            written.dist,
        )
        worst = max(worst, float(np.abs(np.array(a["corners_px"])[ids] - ref).max()))
        n += len(ids)
    assert n > 0 and worst < 1e-3, worst


def test_too_few_shared_views(rig_images, tmp_path, capsys):
    root, out, truth = rig_images
    images = tmp_path / "images"
    shutil.copytree(out / "left", images / "left", ignore=shutil.ignore_patterns("*.json"))
    (images / "right").mkdir()
    keep = ["view_000.png", "view_001.png", "view_002.png"]
    keep += [v["image"] for v in truth["views"] if v["seen_by"] == ["right"]]
    for name in keep:
        shutil.copy(out / "right" / name, images / "right" / name)
    existing = tmp_path / "calibration.yaml"
    existing.write_text("# the calibration in use\n")
    cli = [*CLI, "--intrinsics-from", root / "rig.yaml", "--out", existing]
    assert run_cli(images, *cli) == 1
    err = capsys.readouterr().err
    assert "only 3 views in which both left and right see the board" in err
    assert "at least 4" in err and "hint:" in err and "view_NNN" in err
    assert existing.read_text() == "# the calibration in use\n"
    # A single camera folder is not a rig.
    shutil.rmtree(images / "right")
    assert run_cli(images, *cli) == 1
    assert "a rig needs two or more" in capsys.readouterr().err
    assert existing.read_text() == "# the calibration in use\n"
