"""bench/detect_quality_bench.py, issue 4's detection targets over draws of each scene: its
pooling of lps-eval's runs (what is scored, what counts as an ID within 0.5 s, wrong and ghost
IDs per decode), the bound it puts on a rate nothing was seen of, and a run of the script on two
scenes whose counts must be the sums of lps-eval's own runs."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "bench" / "detect_quality_bench.py"
spec = importlib.util.spec_from_file_location("detect_quality_bench", SCRIPT)
bench = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench)


def episode(
    scored=True, acq=0.23, frames=100, detect=1.0, visible=1.0, visible_detect=1.0, ideal=1.0
):
    return {
        "ideal_detect_rate": ideal,
        "scored": scored,
        "acq_s": acq,
        "beacon_frames": frames,
        "detect_rate": detect,
        "visible_fraction": visible,
        "detect_rate_visible": visible_detect,
    }


def run(episodes, frames=300, decodes=10, wrong=0, ghost=0, ratio=1.1, blocked=(0, 0)):
    return {
        "occluded_frames": blocked[0],
        "occluded_observations": blocked[1],
        "frames": frames,
        "decodes": decodes,
        "wrong_ids": wrong,
        "ghost_ids": ghost,
        "mislocated": 0,
        "episodes": episodes,
        "detect_rate": 0.5,
        "centroid_crlb_ratio": ratio,
        "centroid_rmse_px": 0.02,
    }


def test_pool_sums_scored_episodes_and_counts_late_ids_as_misses():
    runs = [
        run(
            [episode(detect=0.9, visible=0.8, visible_detect=1.0, ideal=0.95), episode(acq=0.6)],
            ratio=1.3,
            blocked=(30, 1),
        ),
        run(
            [episode(acq=None, frames=0), episode(scored=False, frames=50, detect=0.0)],
            decodes=20,
            wrong=1,
            ghost=1,
            ratio=0.9,
        ),
    ]
    p = bench.pool(runs)
    assert p["beacons_scored"] == 3  # the unscored episode (below SBR, or brief) is left out
    assert p["beacons_within_half_s"] == 1  # 0.6 s is late; never identified is a miss
    assert p["correct_id_rate"] == pytest.approx(1 / 3)
    assert p["beacon_frames"] == 200
    assert p["detect_rate"] == pytest.approx((90 + 100) / 200)
    assert p["detect_rate_visible"] == pytest.approx((80 + 100) / 180)
    assert p["ideal_detect_rate"] == pytest.approx((95 + 100) / 200)  # weighed by beacon-frames
    assert p["acq_median_s"] == pytest.approx((0.23 + 0.6) / 2)
    assert p["wrong_ids_per_decode"] == pytest.approx(2 / 30)
    assert p["centroid_crlb_ratio"] == pytest.approx([0.9, 1.1, 1.3])
    assert p["frames"] == 600
    assert (p["occluded_frames"], p["occluded_observations"]) == (30, 1)  # the other run has none


def test_poisson_upper_bound():
    assert bench.poisson_upper(0) == pytest.approx(2.996, abs=1e-3)  # the rule of three
    assert bench.poisson_upper(1) == pytest.approx(4.744, abs=1e-3)
    assert bench.poisson_upper(5) > bench.poisson_upper(4)


def test_script_pools_lps_eval_runs(lps_bin, tmp_path):
    build = lps_bin("lps-eval").parent.parent
    out_json = tmp_path / "dq.json"
    names = ["noon_filter_100m", "noon_filter_25m", "night"]
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--build", str(build), "--seeds", "1-2"]
        + ["--scenarios", ",".join(names), "--clutter-frames", "0", "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out_json.read_text())
    for name in names:
        direct = subprocess.run(
            [lps_bin("lps-eval"), "detect", "--seeds", "1-2"]
            + ["--scenario", str(ROOT / "tests" / "scenarios" / f"{name}.yaml")],
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        )
        runs = json.loads(direct.stdout)["runs"]
        row = result["scenarios"][name]
        assert row["runs"] == 2
        assert row["beacon_frames"] == sum(r["beacon_frames"] for r in runs)
        assert row["decodes"] == sum(r["decodes"] for r in runs)
        assert row["beacons_scored"] == sum(r["beacons_scored"] for r in runs)
    field = result["daylight_field"]  # night is not a daylight field scene
    assert field["runs"] == 4
    assert field["beacon_frames"] == sum(result["scenarios"][n]["beacon_frames"] for n in names[:2])
    targets = {t["target"]: t for t in result["targets"]}
    assert "median acquisition <= 0.25 s" in targets
    assert not any("ghost" in t for t in targets)  # no clutter runs asked for
    measured = targets["detection >= 0.99 of beacon-frames after acquisition"]["measured"]
    assert "worst noon_filter_" in measured and "an ideal detector would see" in measured
    assert out.stdout.count("\n") >= 6 and "== targets" in out.stdout
