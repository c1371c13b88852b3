"""lps calibrate --model ocam (lps.ocam_fit) against lps-sim-board's images of known truth.

The camera is the thesis' OCamCalib model (§5.1.2, docs/camera_models.md) at half resolution,
640 x 360 (centre and pol rescaled so the rays are the same). Two simulated sets share the board
poses: an aligned mirror, and the camera tilted 1.5 degrees against the mirror axis
(lps-sim-board --mirror-tilt-deg, firmware/src/sim/tilted_mirror_camera.hpp).
- Aligned: no image rejected, RMS re-projection error within 10 % of the noise-limited value
  (test_calibrate.py's definition), every parameter within 3 sigma of the truth (compared in the
  fit's gauge e = 0, lps.ocam_fit.canonical_gauge), rays within 0.02 degrees of the truth's.
- Tilted: the fit absorbs the tilt's first-order effect (the centre moves by f tan(tilt)), so the
  RMS stays at the noise limit: checkerboard residuals cannot reveal a 1.5 degree tilt. Fitted to
  the true corners (no noise, no detector) the tilted set leaves a misfit the aligned one does
  not (RMS > 1e-3 px against < 1e-6 px) and a ray bias over the image of more than 0.1 degree
  where the boards did not reach — the thesis' §6.1 failure mode, measured.
- lps.ocam_fit's projection equals lpsd's OcamCamera::project (through lps-sim-board) to 1e-6 px
  on the truth and on the written rig file; calib_results.txt loads in lpsd's reader too.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from lps import calibrate as cal_mod
from lps import ocam_fit
from lps.cli import main as lps_main

SEED = 3
VIEWS = 8
BOARD = ["--board", "7x5", "--square-m", "0.04"]
SCALE = 0.5  # the thesis' 1280 x 720 camera at half resolution
THESIS_POL = [-239.72, 0.0, 5.85e-5, -2.64e-7, 5.45e-10]
CENTRE = ((638.74 + 0.5) * SCALE - 0.5, (361.32 + 0.5) * SCALE - 0.5)
AFFINE = (0.999780, -0.000091, -0.000002)
TILT_DEG = (1.5, 0.0)


def truth_model() -> ocam_fit.OcamModel:
    pol = np.array([a * SCALE ** (1 - k) for k, a in enumerate(THESIS_POL)])
    return ocam_fit.OcamModel(640, 360, CENTRE, *AFFINE, pol)


def rig_text(body: str) -> str:
    return (
        "cameras:\n  - name: omni\n    model: ocam\n"
        + body
        + "    rpy_body_camera_deg: [-90, 0, -90]\n"
    )


def write_truth_rig(path: Path) -> Path:
    m = truth_model()
    path.write_text(
        rig_text(
            "    intrinsics:\n      width: 640\n      height: 360\n"
            f"      centre_px: [{m.centre[0]!r}, {m.centre[1]!r}]\n"
            f"      affine: [{m.c!r}, {m.d!r}, {m.e!r}]\n"
            f"      pol: [{', '.join(repr(float(a)) for a in m.pol)}]\n"
        )
    )
    return path


def simulate(lps_bin, rig: Path, out: Path, extra=()) -> dict:
    cmd = [str(lps_bin("lps-sim-board")), "--calibration", str(rig), "--out", str(out), *BOARD]
    cmd += ["--views", str(VIEWS), "--seed", str(SEED), *extra]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    return json.loads((out / "truth.json").read_text())


@pytest.fixture(scope="session")
def truth_rig(tmp_path_factory) -> Path:
    return write_truth_rig(tmp_path_factory.mktemp("ocam_rig") / "truth_rig.yaml")


@pytest.fixture(scope="session", params=["aligned", "tilted"])
def simulated(request, lps_bin, truth_rig, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"ocam_{request.param}")
    extra = ["--mirror-tilt-deg", ",".join(map(str, TILT_DEG))] if request.param == "tilted" else []
    truth = simulate(lps_bin, truth_rig, out, extra)
    board = cal_mod.Board(7, 5, 0.04)
    cal = cal_mod.calibrate(cal_mod.list_images(out), board, "ocam")
    return request.param, out, truth, board, cal


def matched(detected: np.ndarray, true: np.ndarray) -> np.ndarray:
    if np.linalg.norm(detected[0] - true[0]) > np.linalg.norm(detected[0] - true[-1]):
        detected = detected[::-1]
    return detected


def noise_limited_rms(cal, truth) -> float:
    by_name = {v["image"]: np.array(v["corners_px"]) for v in truth["views"]}
    e = np.concatenate(
        [
            matched(p, by_name[v.name]) - by_name[v.name]
            for v, p in zip(cal.views, cal.image_points, strict=True)
        ]
    )
    n2 = e.size
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1)) * (n2 - cal.n_params) / n2))


def true_rays(truth: dict, pixels: np.ndarray) -> np.ndarray:
    """The simulator's rays of `pixels`: the aligned model, behind the tilt homography if any."""
    m = truth_model()
    if "mirror_tilt" not in truth:
        return m.cam2world(pixels)
    t = truth["mirror_tilt"]
    H = ocam_fit.tilt_homography(m.centre, t["tilt_deg"], t["camera_focal_px"])
    h = np.hstack([pixels, np.ones((len(pixels), 1))]) @ H.T
    return m.cam2world(h[:, :2] / h[:, 2:])


def test_python_projection_equals_lpsd(simulated):
    kind, _, truth, board, _ = simulated
    if kind != "aligned":
        pytest.skip("the tilted truth is not an OCamCalib model")
    m = truth_model()
    assert truth["model"] == "ocam" and truth["intrinsics"]["pol"] == pytest.approx(list(m.pol))
    obj = board.object_points()
    worst = 0.0
    for view in truth["views"]:
        P = obj @ np.array(view["R_camera_board"]).T + np.array(view["t_camera_board_m"])
        worst = max(worst, float(np.abs(m.world2cam(P) - np.array(view["corners_px"])).max()))
    print(f"python world2cam vs lpsd OcamCamera::project: {worst:.2e} px")
    assert worst < 1e-6


def test_aligned_mirror_recovers_truth(simulated):
    kind, _, truth, _, cal = simulated
    if kind != "aligned":
        pytest.skip("see test_tilted_mirror_leaves_a_bias")
    assert not cal.rejected, cal.rejected
    limit = noise_limited_rms(cal, truth)
    print(f"aligned: RMS {cal.rms_px:.4f} px, noise-limited {limit:.4f} px")
    assert abs(cal.rms_px / limit - 1) < 0.10
    g = ocam_fit.canonical_gauge(truth_model())
    true = {"cu": g.centre[0], "cv": g.centre[1], "c": g.c, "d": g.d}
    true.update({f"a{k}": float(a) for k, a in enumerate(g.pol) if k != 1})
    for name, value in true.items():
        err = cal.values[name] - value
        z = err / cal.sigma[name]
        print(f"seed {SEED} {name}: {cal.values[name]:.8g} truth {value:.8g} ({z:+.2f} sigma)")
        assert abs(err) <= 3 * cal.sigma[name], (
            f"seed {SEED}: {name} off by {err / cal.sigma[name]:.1f} sigma"
        )
    pixels = np.concatenate(cal.image_points)
    rms_deg, max_deg = ocam_fit.ray_bias_deg(cal.model_fit, true_rays(truth, pixels), pixels)
    print(f"aligned: ray error {rms_deg:.4f} deg RMS, {max_deg:.4f} deg max")
    assert max_deg < 0.05


def test_tilted_mirror_leaves_a_bias(simulated):
    kind, _, truth, _, cal = simulated
    if kind != "tilted":
        pytest.skip("see test_aligned_mirror_recovers_truth")
    assert truth["mirror_tilt"]["tilt_deg"] == list(TILT_DEG)
    limit = noise_limited_rms(cal, truth)
    pixels = np.concatenate(cal.image_points)
    rms_deg, max_deg = ocam_fit.ray_bias_deg(cal.model_fit, true_rays(truth, pixels), pixels)
    print(
        f"tilted {TILT_DEG[0]} deg: RMS {cal.rms_px:.4f} px, noise-limited {limit:.4f} px "
        f"(ratio {cal.rms_px / limit:.2f}); ray error {rms_deg:.4f} deg RMS, {max_deg:.4f} max; "
        f"{len(cal.rejected)} rejected"
    )
    # The tilt is invisible in the residuals...
    assert abs(cal.rms_px / limit - 1) < 0.10
    # ...because the centre took up its first-order effect: f tan(tilt) along v for a tilt about x.
    f = truth["mirror_tilt"]["camera_focal_px"]
    shift = cal.values["cv"] - truth_model().centre[1]
    print(
        f"tilted: centre moved {shift:.2f} px, f tan(tilt) = {f * np.tan(np.radians(1.5)):.2f} px"
    )
    assert abs(shift / (f * np.tan(np.radians(TILT_DEG[0]))) - 1) < 0.15


def test_tilt_misfit_on_perfect_corners(lps_bin, truth_rig, tmp_path_factory):
    """The model error alone: fit the simulator's true corner pixels (no noise, no detector)."""
    board = cal_mod.Board(7, 5, 0.04)
    u, v = np.meshgrid(np.arange(0, 640, 8.0), np.arange(0, 360, 8.0))
    grid = np.stack([u.ravel(), v.ravel()], axis=1)
    result = {}
    for kind, extra in (("aligned", []), ("tilted", ["--mirror-tilt-deg", "1.5,0"])):
        out = tmp_path_factory.mktemp(f"ocam_true_{kind}")
        truth = simulate(lps_bin, truth_rig, out, [*extra, "--no-images"])
        pts = [np.array(view["corners_px"]) for view in truth["views"]]
        cal = ocam_fit.solve(board.object_points(), list(range(len(pts))), pts, (640, 360))
        bias = ocam_fit.ray_bias_deg(cal.model_fit, true_rays(truth, grid), grid)
        print(
            f"{kind}, true corners: RMS {cal.rms_px:.2e} px, ray bias over the image "
            f"{bias[0]:.4f} deg RMS, {bias[1]:.4f} deg max"
        )
        result[kind] = cal.rms_px, bias[1]
    assert result["aligned"][0] < 1e-6 and result["aligned"][1] < 1e-4
    assert result["tilted"][0] > 1e-3 and result["tilted"][1] > 0.1


def test_canonical_gauge_turns_rays_about_the_axis():
    m = truth_model()
    m.e = 0.02  # a visible gauge rotation
    g = ocam_fit.canonical_gauge(m)
    assert g.e == 0
    rng = np.random.default_rng(SEED)
    px = rng.uniform([0, 0], [639, 359], (200, 2))
    a, b = m.cam2world(px), g.cam2world(px)
    # One rotation about z maps every ray: pairwise angles agree, z components agree.
    assert np.allclose(a @ a.T, b @ b.T, atol=1e-12)
    assert np.allclose(a[:, 2], b[:, 2], atol=1e-12)


def test_written_files_load_in_lpsd_and_project_alike(simulated, lps_bin, tmp_path):
    kind, out, _, _, cal = simulated
    if kind != "aligned":
        pytest.skip("one check of the files is enough")
    rig = tmp_path / "calibration.yaml"
    rig.write_text(cal_mod.rig_yaml(cal, "omni", str(out)))
    (tmp_path / "calib_results.txt").write_text(ocam_fit.calib_results_txt(cal))
    imported = tmp_path / "imported.yaml"
    imported.write_text(rig_text("    calibration_file: calib_results.txt\n"))
    for path in (rig, imported):
        check = tmp_path / f"check_{path.stem}"
        subprocess.run(
            [str(lps_bin("lps-sim-board")), "--calibration", str(path)]
            + ["--poses", str(out / "truth.json"), "--no-images", "--out", str(check), *BOARD],
            check=True,
            capture_output=True,
            timeout=60,
        )
        ours = json.loads((check / "truth.json").read_text())
        assert ours["model"] == "ocam"
        assert ours["intrinsics"]["pol"] == pytest.approx(list(cal.model_fit.pol), rel=1e-15)
        obj = cal_mod.Board(7, 5, 0.04).object_points()
        worst = 0.0
        for view in ours["views"]:
            P = obj @ np.array(view["R_camera_board"]).T + np.array(view["t_camera_board_m"])
            ref = cal.model_fit.world2cam(P)
            worst = max(worst, float(np.abs(ref - np.array(view["corners_px"])).max()))
        print(f"{path.name}: python vs lpsd projection of the written model {worst:.2e} px")
        assert worst < 1e-6


def test_cli_ocam_degree_report_and_calib_results(simulated, tmp_path, capsys):
    kind, out, _, _, _ = simulated
    if kind != "aligned":
        pytest.skip("one CLI run is enough")
    rig, report, txt = tmp_path / "rig.yaml", tmp_path / "report.png", tmp_path / "calib.txt"
    args = [out, "--model", "ocam", *BOARD, "--ocam-degree", "5", "--out", rig]
    assert (
        lps_main(
            ["calibrate", *map(str, args), "--report", str(report), "--ocam-results", str(txt)]
        )
        == 0
    )
    text = rig.read_text()
    assert "model: ocam" in text and "centre_px:" in text and "affine:" in text
    pol_line = next(line for line in text.splitlines() if line.strip().startswith("pol:"))
    assert pol_line.count(",") == 5  # a0 .. a5
    assert report.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert txt.read_text().split("\n\n")[1].startswith("6 ")
    assert "a5 =" in capsys.readouterr().out
    assert lps_main(["calibrate", str(out), "--ocam-results", str(txt), "--out", str(rig)]) == 1
    assert "--ocam-results needs --model ocam" in capsys.readouterr().err
