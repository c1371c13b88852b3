"""`lps-eval detect` from the command line: one object per run, `--seeds FIRST-LAST` running the
scenario once per seed with a min / median / max summary of each figure (docs/detection.md), and
its argument errors named on stderr with exit 2."""

import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "tests" / "scenarios" / "noon_filter_100m.yaml")


def run(lps_bin, *args, frames=60):
    return subprocess.run(
        [lps_bin("lps-eval"), "detect", "--scenario", SCENARIO, "--frames", str(frames), *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_one_run_names_its_seed_and_exposure(lps_bin):
    out = run(lps_bin, "--seed", "5", "--exposure-us", "300")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["seed"] == 5 and d["exposure_us"] == 300
    assert d["frames"] == 60


def test_seeds_give_each_run_and_a_summary(lps_bin):
    out = run(lps_bin, "--seeds", "2-4", frames=122)  # the scenario's: past the acquisition
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["seeds"] == [2, 4]
    assert [r["seed"] for r in d["runs"]] == [2, 3, 4]
    rmse = sorted(r["centroid_rmse_px"] for r in d["runs"])
    s = d["summary"]["centroid_rmse_px"]
    assert (s["min"], s["median"], s["max"], s["n"]) == (rmse[0], rmse[1], rmse[2], 3)
    assert len(set(rmse)) == 3  # three draws, three different noises
    assert d["summary"]["ghost_ids"]["max"] == 0


def test_bad_arguments_are_named(lps_bin):
    for args, want in [
        (["--seed", "2", "--seeds", "1-2"], "not both"),
        (["--seeds", "3-1"], "FIRST <= LAST"),
        (["--seeds", "1-2x"], "FIRST-LAST"),
        (["--exposure-us", "0"], "--exposure-us"),
        (["--exposure-us", "5000"], "exposure"),
    ]:
        out = run(lps_bin, *args)
        assert out.returncode == 2, (args, out.stdout)
        assert out.stderr.startswith("lps-eval detect: error: "), out.stderr
        assert want in out.stderr, (args, out.stderr)
