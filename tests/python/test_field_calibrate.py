"""lps calibrate --field end to end: a real lpsd observation log of the default scenario (12 s,
as fast as possible), calibrated against a copy of the config whose rear camera is rotated by
1 deg; the refinement must find the rotation. Bad input must fail with a hint and leave the
output untouched."""

import json
import math
import subprocess
from pathlib import Path

import pytest
from lps.calibrate import field_calibrate
from lps.errors import LpsError

ROOT = Path(__file__).resolve().parents[2]
REAR_R = "R_body_camera: [[0, 0, -1], [1, 0, 0], [0, -1, 0]]"


def _config(tmp: Path, name: str, rear_yaw_deg: float = 0.0) -> Path:
    text = (ROOT / "firmware/config/default.yaml").read_text()
    cfg = ROOT / "firmware/config"
    text = text.replace("file: default_map.yaml", f"file: {cfg / 'default_map.yaml'}")
    text = text.replace(
        "scenario: ../../tests/scenarios/default.yaml",
        f"scenario: {ROOT / 'tests/scenarios/default.yaml'}",
    )
    text = text.replace("pace: realtime", "pace: asap")
    if rear_yaw_deg:
        c, s = math.cos(math.radians(rear_yaw_deg)), math.sin(math.radians(rear_yaw_deg))
        assert REAR_R in text
        text = text.replace(
            REAR_R, f"R_body_camera: [[{-s!r}, 0, {-c!r}], [{c!r}, 0, {-s!r}], [0, -1, 0]]"
        )
    path = tmp / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, lps_bin):
    tmp = tmp_path_factory.mktemp("field")
    truth = _config(tmp, "truth.yaml")
    log = tmp / "obs.jsonl"
    subprocess.run(
        [str(lps_bin("lpsd")), "--config", str(truth), "--serial", "file:/dev/null"]
        + ["--duration", "12", "--observations", str(log)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    return tmp, log


def test_recovers_a_one_degree_rear_camera_rotation(recorded, lps_bin):
    tmp, log = recorded
    perturbed = _config(tmp, "perturbed.yaml", rear_yaw_deg=1.0)
    out, report = tmp / "refined.yaml", tmp / "report.json"
    summary = field_calibrate(
        str(log), str(out), str(perturbed), "rotation", str(report), lps_bin("lps-field-calibrate")
    )
    assert "rear" in summary and "RMS" in summary
    rep = json.loads(report.read_text())
    rot = {p["name"]: p for p in rep["parameters"] if p["camera"] == "rear"}
    z = rot["rotation_z"]
    assert z["determined"]
    err_deg = math.degrees(abs(z["estimate"] - math.radians(-1.0)))
    # Within 3 sigma, or 0.005 deg where sigma is below the simulator's own modelling error.
    assert err_deg < max(3 * math.degrees(z["sigma"]), 0.005), (z, err_deg)
    for axis in ("rotation_x", "rotation_y"):
        assert abs(math.degrees(rot[axis]["estimate"])) < max(
            3 * math.degrees(rot[axis]["sigma"]), 0.01
        )
    cams = {c["camera"]: c for c in rep["cameras"]}
    assert cams["rear"]["rms_after_px"] < 0.05 < cams["rear"]["rms_before_px"]
    assert "cameras:" in out.read_text()


def test_bad_input_fails_with_a_hint_and_keeps_the_old_file(recorded, lps_bin, tmp_path):
    _, log = recorded
    out = tmp_path / "rig.yaml"
    out.write_text("old\n")
    binary = lps_bin("lps-field-calibrate")
    lines = log.read_text().splitlines()
    no_header = tmp_path / "no_header.jsonl"
    no_header.write_text("\n".join(lines[1:50]) + "\n")
    foreign = tmp_path / "foreign.jsonl"
    bad = [json.loads(line) for line in lines[:200]]
    for rec in bad:
        if rec["type"] == "observation":
            rec["id"] = 99
    foreign.write_text("\n".join(json.dumps(r) for r in bad) + "\n")
    short = tmp_path / "short.jsonl"
    short.write_text("\n".join(lines[:10]) + "\n")
    for path, words in ((no_header, "header"), (foreign, "not in the map"), (short, "too few")):
        with pytest.raises(LpsError) as err:
            field_calibrate(str(path), str(out), None, None, None, binary)
        assert words in str(err.value) and "hint" in str(err.value)
        assert out.read_text() == "old\n"
