"""lps beacon bench through the real binaries: lps-sim renders tests/scenarios/bench.yaml to a
replay in tmp, lps-beacon-bench measures it, lps.beacon_bench judges it (docs/host_tools.md)."""

import json
import subprocess
from pathlib import Path

import pytest
import yaml
from lps import beacon_bench, cli

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "tests" / "scenarios" / "bench.yaml"
# The bench scenario's sensor: 10 bit over a 10,000 e full well, 3 e read noise, black 60 DN.
REPLAY_OPTIONS = {
    "camera_fps": 300,
    "frames_per_chip": 2,
    "dn_per_e": 1023 / 10000,
    "read_noise_e": 3.0,
    "black_level_dn": 60,
}
GOOD = [3, 17, 42]  # keep time within 100 ppm
DRIFTING = 7  # 300 ppm fast
EXPECTED = [3, 17, 7]  # 42 is on the bench but not expected


def scenario_beacons():
    return {b["id"]: b for b in yaml.safe_load(SCENARIO.read_text())["beacons"]["list"]}


@pytest.fixture(scope="module")
def replay(lps_bin, tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "bench.lpsr"
    subprocess.run(
        [lps_bin("lps-sim"), "--scenario", SCENARIO, "--out", path, "--seconds", "2"],
        check=True,
        capture_output=True,
    )
    yield path
    path.unlink()


@pytest.fixture(scope="module")
def report(lps_bin, replay):
    return beacon_bench.run_bench(
        replay=str(replay), options=REPLAY_OPTIONS, binary=lps_bin("lps-beacon-bench")
    )


@pytest.fixture
def build_dir(lps_bin, monkeypatch):
    monkeypatch.setenv("LPS_BUILD_DIR", str(lps_bin("lps-beacon-bench").parents[1]))


def test_every_beacon_is_identified_once_with_its_position(report):
    assert sorted(b["id"] for b in report["beacons"]) == sorted(GOOD + [DRIFTING])
    assert report["unidentified"] == []
    for b in report["beacons"]:
        assert b["tracks"] == 1 and b["observations"] > 100
        assert b["first_identified_s"] < 0.5  # one code period is 0.233 s
        assert b["confidence_min"] >= 0.45 and b["amplitude_dn"] > 100
        assert abs(b["y_px"] - 543.5) < 0.5


def test_measured_chip_period_matches_the_scenario_truth(report):
    """The beacon clock runs at (1 + drift): its chips last chip / (1 + drift) camera time."""
    configured = report["configured"]["chip_period_ns"]
    truth = scenario_beacons()
    for b in report["beacons"]:
        true_ns = configured / (1 + 1e-6 * truth[b["id"]]["drift_ppm"])
        period = b["chip_period"]
        assert period["method"] == "light_curve"
        error_ppm = 1e6 * (period["measured_ns"] - true_ns) / true_ns
        assert abs(error_ppm) < 50, (b["id"], error_ppm, period)


def test_good_beacons_pass_the_drifting_one_fails_by_ppm_the_unexpected_is_flagged(report):
    rows = {r.id: r for r in beacon_bench.evaluate(report, EXPECTED)}
    for beacon_id in (3, 17):
        assert rows[beacon_id].passed, rows[beacon_id]
    drifting = rows[DRIFTING]
    assert not drifting.passed and not drifting.period_ok
    assert drifting.seen and drifting.id_ok and drifting.brightness_ok
    assert -350 < drifting.error_ppm < -250
    assert any("ppm" in reason for reason in drifting.reasons)
    assert rows[42].reasons == ["unexpected ID"]
    assert not beacon_bench.passed(list(rows.values()), report)


def test_a_missing_beacon_and_a_brightness_floor_fail(report):
    rows = {r.id: r for r in beacon_bench.evaluate(report, GOOD + [DRIFTING, 99], None, 400, 0)}
    assert rows[99].reasons == ["not seen"]
    assert all(rows[i].passed for i in GOOD + [DRIFTING])
    dim = {r.id: r for r in beacon_bench.evaluate(report, GOOD, None, 100, 400)}
    assert "brightness below 400 DN" in dim[42].reasons and dim[3].brightness_ok


def test_cli_table_and_exit_code(build_dir, replay, capsys):
    replay_args = ["--replay", str(replay), "--camera-fps", "300", "--frames-per-chip", "2"]
    replay_args += ["--dn-per-e", "0.1023", "--read-noise-e", "3", "--black-level-dn", "60"]
    assert cli.main(["beacon", "bench", *replay_args, "--expect", "3,17,7"]) == 1
    out = capsys.readouterr().out
    assert "FAIL: unexpected ID" in out and "chip period -" in out
    assert out.count("PASS") == 2
    # Everything on the bench expected and a tolerance that admits 300 ppm: all pass.
    argv = ["beacon", "bench", *replay_args, "--expect", "3,7,17,42", "--ppm-tolerance", "400"]
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.count("PASS") == 4


def test_cli_on_the_scenario(build_dir, capsys):
    argv = ["beacon", "bench", "--scenario", str(SCENARIO), "--seconds", "1", "--expect", "3:17"]
    assert cli.main(argv) == 1
    out = capsys.readouterr().out
    for beacon_id in range(3, 18):  # 4..16 were expected (the range) and are not there
        assert f"{beacon_id:>5}  " in out
    assert "not seen" in out


def test_errors(lps_bin, build_dir, tmp_path, capsys):
    bench = lps_bin("lps-beacon-bench")
    missing = tmp_path / "missing.lpsr"
    options = ["--camera-fps", "300", "--frames-per-chip", "2", "--dn-per-e", "0.1"]
    options += ["--read-noise-e", "3", "--black-level-dn", "60"]
    p = subprocess.run([bench, "--replay", missing, *options], capture_output=True, text=True)
    assert p.returncode == 1 and str(missing) in p.stderr
    bad = tmp_path / "bad.lpsr"
    bad.write_bytes(b"LPSRPLAY" + bytes(100))
    p = subprocess.run([bench, "--replay", bad, *options], capture_output=True, text=True)
    assert p.returncode == 1 and "bad.lpsr" in p.stderr
    p = subprocess.run([bench, "--replay", bad], capture_output=True, text=True)
    assert p.returncode == 2 and "--camera-fps" in p.stderr
    p = subprocess.run([bench, "--scenario", SCENARIO, "--dn-per-e", "1"], capture_output=True)
    assert p.returncode == 2
    p = subprocess.run([bench, "--replay", bad, "--seconds", "-1"], capture_output=True)
    assert p.returncode == 2
    # The CLI: a missing file and a bad --expect are LpsErrors (exit 1 with the message).
    assert cli.main(["beacon", "bench", "--replay", str(missing), "--expect", "1"]) == 1
    assert "no such file" in capsys.readouterr().err
    assert cli.main(["beacon", "bench", "--scenario", str(SCENARIO), "--expect", "x"]) == 1
    assert "--expect" in capsys.readouterr().err
    assert cli.main(["beacon", "bench", "--scenario", str(SCENARIO)]) == 1


def test_report_is_plain_json(report):
    text = json.dumps(report)
    assert "NaN" not in text and "Infinity" not in text
