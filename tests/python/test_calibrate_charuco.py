"""lps calibrate --board-type charuco against lps-sim-board's ChArUco images of known truth.

Same targets as test_calibrate.py (pinhole and fisheye): the parameters within 3 σ of the truth
and the RMS re-projection error within 10 % of the noise-limited value sqrt(mean|e|² (2n-p)/2n),
e the detected corners' true errors (matched by ChArUco id). The last views of each set put the
board partly out of the frame: ChArUco uses them, the chessboard path cannot.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from lps import calibrate as cal_mod
from lps import charuco
from lps.cli import main as lps_main

SENSOR = {
    "pinhole": ["--intrinsics", "800,600,900,900,401.3,297.6"],
    "fisheye": ["--intrinsics", "800,600,300,300,398.4,302.1"],
}
DISTORTION = {"pinhole": "-0.21,0.12,4e-4,-3e-4,-0.03", "fisheye": "0.03,-0.012,0.004,-6e-4"}
SEED = 11
BOARD = ["--board", "9x7", "--square-m", "0.04", "--marker-ratio", "0.7"]
PARTIAL = 3


def simulate(lps_bin, out: Path, model: str, views: int, extra=()) -> dict:
    cmd = [str(lps_bin("lps-sim-board")), "--out", str(out), "--model", model, *SENSOR[model]]
    cmd += ["--distortion", DISTORTION[model], "--views", str(views), "--seed", str(SEED)]
    cmd += ["--board-type", "charuco", *extra]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    return json.loads((out / "truth.json").read_text())


def board_of(truth) -> charuco.CharucoBoard:
    b = truth["board"]
    return charuco.CharucoBoard(*b["squares"], b["square_m"], b["marker_m"], b["dictionary"])


@pytest.fixture(scope="session", params=["pinhole", "fisheye"])
def simulated(request, lps_bin, tmp_path_factory):
    model = request.param
    out = tmp_path_factory.mktemp(f"charuco_{model}")
    truth = simulate(lps_bin, out, model, 16, [*BOARD, "--partial-views", str(PARTIAL)])
    board = board_of(truth)
    cal = charuco.calibrate(cal_mod.list_images(out), board, model)
    return model, out, truth, board, cal


def corner_errors(cal, truth) -> np.ndarray:
    by_name = {v["image"]: v for v in truth["views"]}
    errors = []
    for path, ids, pts in zip(cal.views, cal.ids, cal.image_points, strict=True):
        view = by_name[path.name]
        true = dict(zip(view["charuco_ids"], map(np.array, view["charuco_px"]), strict=True))
        errors.append(np.array([p - true[int(i)] for i, p in zip(ids, pts, strict=True)]))
    return np.concatenate(errors)


def test_recovers_truth_within_three_sigma(simulated):
    model, _, truth, _, cal = simulated
    t = truth["intrinsics"]
    true = {"fx": t["fx"], "fy": t["fy"], "cx": t["cx"], "cy": t["cy"]}
    coeffs = t["distortion"] if model == "pinhole" else t["k"]
    true.update(k1=coeffs[0], k2=coeffs[1])
    assert not cal.rejected, cal.rejected
    for name, value in true.items():
        err = cal.values[name] - value
        sigma = cal.sigma[name]
        print(
            f"seed {SEED} {model} {name}: {cal.values[name]:.6g} truth {value:.6g} "
            f"({err / sigma:+.2f} sigma)"
        )
        assert abs(err) <= 3 * sigma, f"seed {SEED}: {name} off by {err / sigma:.1f} sigma"
    assert abs(cal.values["fx"] / true["fx"] - 1) < 3e-3


def test_detected_ids_match_the_truth(simulated):
    _, _, truth, _, cal = simulated
    e = corner_errors(cal, truth)
    # A wrong id (layout, dictionary or orientation) would put a corner a square away.
    assert np.abs(e).max() < 0.5, np.abs(e).max()


def test_rms_within_ten_percent_of_noise_limit(simulated):
    model, _, truth, _, cal = simulated
    e = corner_errors(cal, truth)
    n2 = e.size
    mean_sq = float(np.mean(np.sum(e * e, axis=1)))
    limit = float(np.sqrt(mean_sq * (n2 - cal.n_params) / n2))
    print(
        f"{model}: RMS {cal.rms_px:.4f} px, noise-limited {limit:.4f} px "
        f"(corner error {np.sqrt(mean_sq / 2):.4f} px/axis, {e.shape[0]} corners)"
    )
    assert abs(cal.rms_px / limit - 1) < 0.10


def test_partial_views_are_used_and_the_chessboard_path_cannot(simulated):
    model, out, truth, board, cal = simulated
    partial = [v["image"] for v in truth["views"][-PARTIAL:]]
    used = {p.name: len(ids) for p, ids in zip(cal.views, cal.ids, strict=True)}
    chess = cal_mod.Board(board.cols, board.rows, board.square_m)
    for name in partial:
        assert name in used, f"{name} (board partly out of the frame) was not used"
        assert used[name] < board.n_corners
        gray = cv2.imread(str(out / name), cv2.IMREAD_GRAYSCALE)
        corners, reason = cal_mod.detect_corners(gray, chess)
        assert corners is None and reason, f"the chessboard path used {name}"


def test_written_file_loads_and_projects_like_opencv(simulated, lps_bin, tmp_path):
    model, out, truth, board, cal = simulated
    if model != "fisheye":
        pytest.skip("one model is enough: the file format is the chessboard path's")
    rig = tmp_path / "calibration.yaml"
    rig.write_text(cal_mod.rig_yaml(cal, "front"))
    check = tmp_path / "check"
    subprocess.run(
        [str(lps_bin("lps-sim-board")), "--calibration", str(rig), "--poses"]
        + [str(out / "truth.json"), "--no-images", "--out", str(check), "--board-type", "charuco"]
        + BOARD[:4],
        check=True,
        capture_output=True,
        timeout=60,
    )
    ours = json.loads((check / "truth.json").read_text())
    obj = cal_mod.Board(board.cols, board.rows, board.square_m).object_points()
    worst = 0.0
    for view in ours["views"]:
        rvec, tvec = np.array(view["rvec"]), np.array(view["t_camera_board_m"])
        ref = charuco.project(model, obj, rvec, tvec, cal.K, cal.dist)
        px = np.array(view["corners_px"])
        # Corners of a partial view far outside the image are outside the fitted domain.
        inside = (px[:, 0] > 0) & (px[:, 0] < cal.width) & (px[:, 1] > 0) & (px[:, 1] < cal.height)
        worst = max(worst, float(np.abs(ref - px)[inside].max()))
    assert worst < 1e-3, worst


def run_cli(*args) -> int:
    return lps_main(["calibrate", *map(str, args)])


@pytest.fixture
def existing(tmp_path):
    path = tmp_path / "calibration.yaml"
    path.write_text("# the calibration in use\n")
    return path


CHARUCO_CLI = ["--board-type", "charuco", "--square-m", "0.04", "--marker-m", "0.028"]


def test_images_without_a_board(tmp_path, existing, capsys):
    images = tmp_path / "empty"
    images.mkdir()
    rng = np.random.default_rng(SEED)
    for k in range(8):
        cv2.imwrite(str(images / f"img_{k}.png"), rng.integers(0, 255, (300, 400), dtype=np.uint8))
    assert run_cli(images, *CHARUCO_CLI, "--board", "9x7", "--out", existing) == 1
    err = capsys.readouterr().err
    assert "only 0 usable views" in err and "no board found" in err and "hint:" in err
    assert existing.read_text() == "# the calibration in use\n"


def test_wrong_board_wrong_dictionary_and_too_few_views(lps_bin, tmp_path, existing, capsys):
    images = tmp_path / "few"
    simulate(lps_bin, images, "pinhole", 3, BOARD)
    # A smaller board than the one printed: markers it does not have.
    assert run_cli(images, *CHARUCO_CLI, "--board", "5x4", "--out", existing) == 1
    err = capsys.readouterr().err
    assert "are not on a 5x4 board" in err and "--board" in err
    assert existing.read_text() == "# the calibration in use\n"
    # Another dictionary: no marker decodes.
    cli = [*CHARUCO_CLI, "--board", "9x7", "--dictionary", "DICT_5X5_100"]
    assert run_cli(images, *cli, "--out", existing) == 1
    err = capsys.readouterr().err
    assert "no board found" in err and "--dictionary" in err
    assert existing.read_text() == "# the calibration in use\n"
    assert run_cli(images, *CHARUCO_CLI, "--board", "9x7", "--out", existing) == 1
    err = capsys.readouterr().err
    assert "only 3 usable views" in err and "at least 6" in err and "hint:" in err
    assert existing.read_text() == "# the calibration in use\n"


def test_bad_board_options(tmp_path, existing, capsys):
    images = tmp_path / "x"
    images.mkdir()
    assert run_cli(images, *CHARUCO_CLI[:4], "--marker-m", "0.05", "--out", existing) == 1
    assert "--marker-m 0.05: must be between 0 and --square-m" in capsys.readouterr().err
    assert run_cli(images, *CHARUCO_CLI, "--board", "12x9", "--out", existing) == 1
    assert "DICT_4X4_50 has 50 markers" in capsys.readouterr().err
    assert existing.read_text() == "# the calibration in use\n"


def test_cli_writes_rig_and_report(simulated, tmp_path, capsys):
    model, out, _, _, _ = simulated
    if model != "pinhole":
        pytest.skip("one CLI run is enough")
    images = tmp_path / "images"
    shutil.copytree(out, images, ignore=shutil.ignore_patterns("*.json"))
    rig, report = tmp_path / "calibration.yaml", tmp_path / "report.png"
    cli = [*CHARUCO_CLI, "--board", "9x7", "--model", model, "--camera-name", "rear"]
    assert run_cli(images, *cli, "--out", rig, "--report", report) == 0
    assert "name: rear" in rig.read_text() and "model: pinhole" in rig.read_text()
    assert report.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "RMS re-projection error" in capsys.readouterr().out
