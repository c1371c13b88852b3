"""lps calibrate against lps-sim-board's images of known truth (pinhole and fisheye), and bad input.

The noise-limited re-projection error: the simulator's true corner pixels give each detected
corner's error e (detection noise and the detector's own bias together: everything the images
let a corner detector get wrong). A least-squares fit of p parameters to 2n coordinates leaves
residuals of E|r|^2 = E|e|^2 (2n - p) / (2n), so the best RMS re-projection error the images
allow is sqrt(mean |e|^2 (2n - p) / (2n)). The calibration must reach it within 10 %.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest
from lps import calibrate as cal_mod
from lps.cli import main as lps_main

SENSOR = {
    "pinhole": ["--intrinsics", "800,600,900,900,401.3,297.6"],
    "fisheye": ["--intrinsics", "800,600,300,300,398.4,302.1"],
}
DISTORTION = {"pinhole": "-0.21,0.12,4e-4,-3e-4,-0.03", "fisheye": "0.03,-0.012,0.004,-6e-4"}
SEED = 7


def simulate(lps_bin, out: Path, model: str, views: int = 15, extra=()) -> dict:
    cmd = [str(lps_bin("lps-sim-board")), "--out", str(out), "--model", model, *SENSOR[model]]
    cmd += ["--distortion", DISTORTION[model], "--views", str(views), "--seed", str(SEED), *extra]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return json.loads((out / "truth.json").read_text())


@pytest.fixture(scope="session", params=["pinhole", "fisheye"])
def simulated(request, lps_bin, tmp_path_factory):
    model = request.param
    out = tmp_path_factory.mktemp(f"board_{model}")
    truth = simulate(lps_bin, out, model)
    board = cal_mod.Board(
        truth["board"]["cols"], truth["board"]["rows"], truth["board"]["square_m"]
    )
    cal = cal_mod.calibrate(cal_mod.list_images(out), board, model)
    return model, out, truth, board, cal


def matched_error(detected: np.ndarray, true: np.ndarray) -> np.ndarray:
    # The detector may start from either end of the board (a 180-degree turn of the order).
    if np.linalg.norm(detected[0] - true[0]) > np.linalg.norm(detected[0] - true[-1]):
        detected = detected[::-1]
    return detected - true


def noise_limited_rms(cal, truth, board) -> tuple[float, float]:
    errors = []
    by_name = {v["image"]: np.array(v["corners_px"]) for v in truth["views"]}
    for path, pts in zip(cal.views, cal.image_points, strict=True):
        errors.append(matched_error(pts, by_name[path.name]))
    e = np.concatenate(errors)
    n2 = e.size
    mean_sq = float(np.mean(np.sum(e * e, axis=1)))
    return float(np.sqrt(mean_sq * (n2 - cal.n_params) / n2)), float(np.sqrt(mean_sq / 2))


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
    assert abs(cal.values["fx"] / true["fx"] - 1) < 2e-3
    assert abs(cal.values["cx"] - true["cx"]) < 2.0


def test_rms_within_ten_percent_of_noise_limit(simulated):
    model, _, truth, board, cal = simulated
    limit, sigma_axis = noise_limited_rms(cal, truth, board)
    print(
        f"{model}: RMS {cal.rms_px:.4f} px, noise-limited {limit:.4f} px "
        f"(corner sigma {sigma_axis:.4f} px/axis)"
    )
    assert abs(cal.rms_px / limit - 1) < 0.10


def test_written_file_loads_and_projects_like_opencv(simulated, lps_bin, tmp_path):
    model, out, truth, _, cal = simulated
    rig = tmp_path / "calibration.yaml"
    rig.write_text(cal_mod.rig_yaml(cal, "front"))
    # lps-sim-board loads the file through camera::load_rig_config and projects the true
    # board poses with the written model's project().
    check = tmp_path / "check"
    subprocess.run(
        [
            str(lps_bin("lps-sim-board")),
            "--calibration",
            str(rig),
            "--poses",
            str(out / "truth.json"),
        ]
        + ["--no-images", "--out", str(check)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    ours = json.loads((check / "truth.json").read_text())
    assert ours["model"] == model
    obj = cal_mod.Board(
        **{k: truth["board"][k] for k in ("cols", "rows", "square_m")}
    ).object_points()
    worst = 0.0
    for view in ours["views"]:
        rvec, tvec = np.array(view["rvec"]), np.array(view["t_camera_board_m"])
        if model == "pinhole":
            ref, _ = cv2.projectPoints(obj, rvec, tvec, cal.K, cal.dist)
        else:
            ref, _ = cv2.fisheye.projectPoints(obj.reshape(-1, 1, 3), rvec, tvec, cal.K, cal.dist)
        worst = max(worst, float(np.abs(ref.reshape(-1, 2) - np.array(view["corners_px"])).max()))
    assert worst < 1e-3, worst


def run_cli(*args) -> int:
    return lps_main(["calibrate", *map(str, args)])


@pytest.fixture
def existing(tmp_path):
    path = tmp_path / "calibration.yaml"
    path.write_text("# the calibration in use\n")
    return path


def test_images_without_a_board(tmp_path, existing, capsys):
    images = tmp_path / "empty"
    images.mkdir()
    rng = np.random.default_rng(SEED)
    for k in range(8):
        cv2.imwrite(str(images / f"img_{k}.png"), rng.integers(0, 255, (300, 400), dtype=np.uint8))
    assert run_cli(images, "--out", existing) == 1
    err = capsys.readouterr().err
    assert "only 0 usable views" in err and "no board found" in err and "hint:" in err
    assert existing.read_text() == "# the calibration in use\n"


def test_board_of_the_wrong_size_and_too_few_views(lps_bin, tmp_path, existing, capsys):
    images = tmp_path / "few"
    simulate(lps_bin, images, "pinhole", views=3)
    assert run_cli(images, "--board", "8x6", "--out", existing) == 1
    err = capsys.readouterr().err
    assert "not 8x6" in err and "--board 9x6" in err
    assert existing.read_text() == "# the calibration in use\n"
    assert run_cli(images, "--board", "9x6", "--out", existing) == 1
    err = capsys.readouterr().err
    assert "only 3 usable views" in err and "at least 6" in err and "hint:" in err
    assert existing.read_text() == "# the calibration in use\n"


def test_cli_writes_rig_and_report(simulated, tmp_path, capsys):
    model, out, _, _, _ = simulated
    if model != "pinhole":
        pytest.skip("one CLI run is enough")
    rig, report = tmp_path / "calibration.yaml", tmp_path / "report.png"
    assert (
        run_cli(out, "--model", model, "--out", rig, "--report", report, "--camera-name", "rear")
        == 0
    )
    assert "name: rear" in rig.read_text()
    assert report.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "RMS re-projection error" in capsys.readouterr().out
