"""The drift monitor end to end on the real lpsd (default scenario, pace asap, `--duration` in
sensor time): a 0.5 deg rotation of the front camera's mount at t = 10 s (the scenario's
vehicle.mount_error) must raise the $PLPS drift letter and STATUS drift=flagged by t = 40 s; the
same drive without it must never flag; one camera alone must say not observable, never flagged."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest
from lps import device, export, log
from lps.logfile import read_log_file
from nmea_rules import check_plps

ROOT = Path(__file__).resolve().parents[2]
CFG = ROOT / "firmware/config"


def _setup(tmp: Path, bump: str | None, cameras: str | None = None) -> Path:
    scen = (ROOT / "tests/scenarios/default.yaml").read_text()
    if bump:
        scen = scen.replace("vehicle:\n", f"vehicle:\n  mount_error: {bump}\n", 1)
    (tmp / "scenario.yaml").write_text(scen)
    text = (CFG / "default.yaml").read_text()
    text = text.replace("file: default_map.yaml", f"file: {CFG / 'default_map.yaml'}")
    text = text.replace(
        "scenario: ../../tests/scenarios/default.yaml", f"scenario: {tmp / 'scenario.yaml'}"
    )
    text = text.replace("pace: realtime", "pace: asap")
    if cameras:
        text = text.replace("cameras: [front, rear]", f"cameras: {cameras}")
    cfg = tmp / "lpsd.yaml"
    cfg.write_text(text)
    return cfg


def _hms(field: str) -> float:
    return int(field[0:2]) * 3600 + int(field[2:4]) * 60 + float(field[4:])


def _letter(w: list[str]) -> str:
    """$PLPS field 15, the drift letter ("" when the epoch carries none: a stalled source)."""
    return w[15] if len(w) > 15 else ""


def _plps(text: str) -> list[list[str]]:
    out = []
    for line in text.splitlines():
        if line.startswith("$PLPS,"):
            check_plps(line + "\r\n")
            out.append(line[1 : line.index("*")].split(","))
    return out


def _run_to_file(lps_bin, tmp: Path, cfg: Path, seconds: float) -> tuple[list, dict]:
    nmea = tmp / "out.nmea"
    p = subprocess.run(
        [str(lps_bin("lpsd")), "--config", str(cfg), "--serial", f"file:{nmea}"]
        + ["--duration", str(seconds)],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    summary = next(
        json.loads(ln.split("summary ", 1)[1]) for ln in p.stderr.splitlines() if "summary " in ln
    )
    return _plps(nmea.read_text()), summary


def test_a_half_degree_front_camera_bump_is_flagged_within_30_s(lps_bin, tmp_path):
    cfg = _setup(tmp_path, "{camera: front, rotation_deg: [0, 0, 0.5], start_s: 10}")
    link = tmp_path / "lpsd.pty"
    proc = subprocess.Popen(
        # asap runs ahead of this reader (by what the pty buffers, several seconds of sensor
        # time): run to just before the pass ends at 60 s, so lpsd is still up and driving for
        # the STATUS and GET below (it is stopped in `finally`).
        [str(lps_bin("lpsd")), "--config", str(cfg), "--pty", str(link), "--duration", "58"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 20
        while not link.exists():
            assert proc.poll() is None and time.monotonic() < deadline, "lpsd made no pty"
            time.sleep(0.05)
        dev = device.open_port(str(link), 921600, timeout=0.2)
        t0 = None
        flagged_at = None
        early = []
        buf = b""
        deadline = time.monotonic() + 300
        # Read on past the flag to t = 45 s: the estimate forgets the 10 s before the bump with
        # drift.time_constant_s (15 s), so just after the flag it is still pulled towards 0.
        t = 0.0
        while (
            (flagged_at is None or t < 45) and time.monotonic() < deadline and proc.poll() is None
        ):
            buf += dev.read(4096)
            *lines, buf = buf.split(b"\n")
            for raw in lines:
                line = raw.decode("latin-1").strip()
                if not line.startswith("$PLPS,"):
                    continue
                w = _plps(line)[0]
                # Sensor time of the epoch: the first epoch closes 0.2-0.3 s into the scenario.
                t = _hms(w[1]) - (t0 if t0 is not None else _hms(w[1])) + 0.25
                t0 = t0 if t0 is not None else _hms(w[1])
                if _letter(w) == "F":
                    if t < 10:
                        early.append(t)
                    elif flagged_at is None:
                        flagged_at = t
        assert not early, f"flagged before the bump at t = {early[:5]}"
        assert flagged_at is not None, "never flagged"
        assert flagged_at <= 40, f"flagged at t = {flagged_at:.1f} s, target <= 40 s"
        st = device.status(dev)
        assert st["drift"] == "flagged", st
        # Both cameras' figures (|d| / sigma, deg) in the GET parameter `drift` (STATUS has room
        # for them only when short): only the relative rotation is observable, so each camera
        # carries about half of it in the minimum-norm gauge, and `rel` is the bump.
        value = device.get(dev, "drift")
        state, front, rear, rel = value.split(";")
        assert state == "flagged", value
        sigmas = []
        for cam, name in ((front, "front"), (rear, "rear")):
            assert cam.startswith(name + ":"), value
            mag, sigma = (float(x) for x in cam[len(name) + 1 :].split("/"))
            assert 0.15 < mag < 0.4, value
            sigmas.append(sigma)
        # 35 s after the bump: within 3 sigma of it (or 0.05 deg).
        tol = max(0.05, 3 * (sigmas[0] ** 2 + sigmas[1] ** 2) ** 0.5)
        assert abs(float(rel.split(":")[1]) - 0.5) < tol, (value, tol)
        dev.close()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=20)


def test_no_bump_never_flags(lps_bin, tmp_path):
    cfg = _setup(tmp_path, None)
    words, summary = _run_to_file(lps_bin, tmp_path, cfg, 75)
    letters = [_letter(w) for w in words]
    assert "F" not in letters, f"flagged at {[w[1] for w in words if _letter(w) == 'F'][:5]}"
    assert letters.count("O") > 0.8 * len(letters), letters.count("O")
    d = summary["drift"]
    assert d["state"] == "ok" and d["max_relative_deg"] < 0.05, d


def test_one_camera_is_not_observable_and_never_flags(lps_bin, tmp_path):
    cfg = _setup(tmp_path, "{camera: front, rotation_deg: [0, 0, 0.5], start_s: 5}", "[front]")
    words, summary = _run_to_file(lps_bin, tmp_path, cfg, 30)
    letters = {_letter(w) for w in words}
    assert letters == {"U"}, letters
    assert summary["drift"]["state"] == "not_observable", summary["drift"]


def test_a_bad_drift_key_is_refused_with_its_name(lps_bin, tmp_path):
    cfg = _setup(tmp_path, None)
    cfg.write_text(cfg.read_text() + "drift:\n  time_constant_s: 0.1\n")
    p = subprocess.run(
        [str(lps_bin("lpsd")), "--config", str(cfg), "--serial", "file:/dev/null"]
        + ["--duration", "0.1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode != 0 and "drift.time_constant_s" in p.stderr, p.stderr
    cfg.write_text(cfg.read_text().replace("time_constant_s: 0.1", "tau: 5"))
    p = subprocess.run(
        [str(lps_bin("lpsd")), "--config", str(cfg), "--serial", "file:/dev/null"]
        + ["--duration", "0.1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode != 0 and "tau" in p.stderr, p.stderr


def _sentence(body: str) -> str:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"${body}*{x:02X}\r\n"


OLD_PLPS = "PLPS,115305.12,125.400,-48.200,1.200,1.50,-0.80,30.00,0.011,0.008,0.05,7,1,V,0.12"


def test_host_tools_read_the_drift_letter_and_old_logs_still_parse(tmp_path):
    new = _sentence(OLD_PLPS + ",F")
    old = _sentence(OLD_PLPS)
    assert check_plps(new)[15] == "F" and len(check_plps(old)) == 15
    tracker = log.EpochTracker()
    tracker.add(new.encode().rstrip(), 0.0)
    assert "drift FLAGGED" in tracker.line() and "fix validated" in tracker.line()
    tracker.add(old.encode().rstrip(), 0.1)
    assert "drift" not in tracker.line()
    path = tmp_path / "plain.nmea"
    path.write_text(old + _sentence(OLD_PLPS.replace("115305.12", "115305.22") + ",O"))
    rows, skipped = export.epochs(read_log_file(str(path)))
    assert skipped == 0 and len(rows) == 2
    assert "drift" not in rows[0] and rows[0]["state"] == "V" and rows[0]["protection_m"] == 0.12
    assert rows[1]["drift"] == "O"


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
