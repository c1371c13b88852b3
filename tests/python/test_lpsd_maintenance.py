"""The host tools against the real lpsd over a real pty (build/bin/lpsd --pty LINK --store DIR):
status and parameters, flashing into the store, interrupted and resumed uploads, a killed lpsd,
garbage on the line, and logging its NMEA. Needs the built lpsd (the lps_bin fixture)."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest
from host_tool_support import rng_for, run_lps
from lps import device, flash
from lps.errors import LpsError
from lps.logfile import read_log_file

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "firmware" / "config" / "default.yaml"
MAP = ROOT / "firmware" / "config" / "default_map.yaml"


class Lpsd:
    """One lpsd process on a pty link, its store in a directory."""

    def __init__(self, binary: Path, tmp: Path, store: Path | None = None, config: Path = CONFIG):
        self.link = tmp / f"lpsd-{time.monotonic_ns()}.pty"
        self.store = store or tmp / "store"
        self.store.mkdir(exist_ok=True)
        self.proc = subprocess.Popen(
            [str(binary), "--config", str(config), "--pty", str(self.link)]
            + ["--store", str(self.store), "--duration", "120"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 20
        while not self.link.exists():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"lpsd did not create {self.link}: {self.stop()}")
            time.sleep(0.05)
        self.port = str(self.link)

    def open(self):
        return device.open_port(self.port, 921600)

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.proc.stderr.read() if self.proc.stderr else ""


@pytest.fixture
def lpsd(lps_bin, tmp_path):
    unit = Lpsd(lps_bin("lpsd"), tmp_path)
    yield unit
    unit.stop()


def test_status_and_parameters(lpsd):
    with lpsd.open() as dev:
        assert device.version(dev)["protocol"] == 2
        fields = device.status(dev)
        for key in ("state", "beacons", "latency_p50_ms", "latency_p99_ms", "epochs", "uptime_s"):
            assert key in fields, fields
        assert device.sensor_size(fields) == (1456, 1088)
        assert float(device.get(dev, "output.rate_hz")) == 10.0
        with pytest.raises(device.DeviceNak) as info:
            device.set(dev, "output.rate_hz", 20)
        assert info.value.reason == "LOCKED"
        assert float(device.set(dev, "output.rate_hz", 20, unlock_code="lps")) == 20.0
        assert float(device.get(dev, "output.rate_hz")) == 20.0
        with pytest.raises(device.DeviceNak) as info:
            device.get(dev, "no.such")
        assert (info.value.code, info.value.reason) == (7, "UNKNOWN_PARAM")
        with pytest.raises(device.DeviceNak) as info:
            device.unlock(dev, "guess")
        assert info.value.reason == "BAD_CODE"
    proc = run_lps("status", "--port", lpsd.port, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"]["sensor"] == "1456x1088"
    proc = run_lps("config", "set", "output.talker", "GP", "--port", lpsd.port)
    assert proc.returncode == 0, proc.stderr
    proc = run_lps("config", "get", "output.talker", "--port", lpsd.port)
    assert proc.stdout.strip() == "GP"


def edited_map(tag: str) -> bytes:
    return MAP.read_bytes() + f"# {tag}\n".encode()


def test_flash_a_map_end_to_end(lpsd, tmp_path):
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_bytes(edited_map("first"))
    second.write_bytes(edited_map("second"))
    for path in (first, second):
        proc = run_lps("flash", str(path), "--kind", "map", "--port", lpsd.port)
        assert proc.returncode == 0, proc.stderr
        assert "verified and committed" in proc.stdout
    assert (lpsd.store / "beacon_map.yaml").read_bytes() == second.read_bytes()
    assert (lpsd.store / "beacon_map.yaml.prev").read_bytes() == first.read_bytes()
    proc = run_lps("flash", "--rollback", "--kind", "map", "--port", lpsd.port)
    assert proc.returncode == 0, proc.stderr
    assert (lpsd.store / "beacon_map.yaml").read_bytes() == first.read_bytes()


def test_a_map_lpsd_refuses_or_we_refuse(lpsd, tmp_path):
    bad = tmp_path / "dup.yaml"
    text = MAP.read_text()
    bad.write_text(text + text[text.index("  - ") :])  # every beacon twice
    proc = run_lps("flash", str(bad), "--kind", "map", "--port", lpsd.port)
    assert proc.returncode == 1 and "duplicate" in proc.stderr
    assert not (lpsd.store / "beacon_map.yaml").exists()


def test_calibration_checked_against_the_sensor_from_status(lpsd, tmp_path):
    rig = (
        "cameras:\n  - name: up\n    model: pinhole\n"
        "    intrinsics: {width: W, height: 1088, fx: 800, fy: 800, cx: 727.5, cy: 543.5}\n"
        "    R_body_camera: [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]\n"
    )
    cal = tmp_path / "cal.yaml"
    cal.write_text(rig.replace("W", "1920"))
    proc = run_lps("flash", str(cal), "--kind", "calibration", "--port", lpsd.port)
    assert proc.returncode == 1 and "the unit's sensor is 1456x1088" in proc.stderr
    cal.write_text(rig.replace("W", "1456"))
    proc = run_lps("flash", str(cal), "--kind", "calibration", "--port", lpsd.port)
    assert proc.returncode == 0, proc.stderr
    assert (lpsd.store / "calibration.yaml").read_text() == cal.read_text()


def padded_map(rng, size: int) -> bytes:
    """A valid map lpsd accepts, padded with comment lines to `size` bytes."""
    base = MAP.read_bytes()
    lines = []
    total = len(base)
    while total < size:
        line = b"# " + rng.bytes(30).hex().encode() + b"\n"
        lines.append(line)
        total += len(line)
    return base + b"".join(lines)


def test_interrupted_uploads_leave_the_old_file_and_resume(lpsd):
    rng = rng_for(4242)
    old = edited_map("old")
    with lpsd.open() as dev:
        device.unlock(dev)
        device.upload(dev, "map", old)
    data = padded_map(rng, 60_000)
    for cut in rng.integers(5, 300, size=3):
        dev = lpsd.open()
        device.forget_pending(dev)
        device.unlock(dev)
        written = []

        def hang_up(done, total, cut=int(cut), written=written):
            written.append(done)
            if done >= cut * 128:
                raise ConnectionAbortedError

        with pytest.raises(ConnectionAbortedError):
            device.upload(dev, "map", data, progress=hang_up)
        dev.close()  # the port closes mid-upload
        assert (lpsd.store / "beacon_map.yaml").read_bytes() == old
        with lpsd.open() as dev:
            device.forget_pending(dev)
            device.unlock(dev)
            result = device.upload(dev, "map", data)
        assert result.resumed_from > 0, "the same BEGIN resumes"
        assert (lpsd.store / "beacon_map.yaml").read_bytes() == data
        assert (lpsd.store / "beacon_map.yaml.prev").read_bytes() in (old, data)
        with lpsd.open() as dev:
            device.unlock(dev)
            device.upload(dev, "map", old)


def test_killing_lpsd_mid_upload_leaves_the_old_file(lps_bin, tmp_path):
    rng = rng_for(77)
    unit = Lpsd(lps_bin("lpsd"), tmp_path)
    old = edited_map("before the kill")
    try:
        with unit.open() as dev:
            device.unlock(dev)
            device.upload(dev, "map", old)
        data = padded_map(rng, 80_000)
        cut = int(rng.integers(10, 400))
        dev = unit.open()
        device.unlock(dev)
        with pytest.raises(LpsError):

            def kill_at(done, total):
                if done >= cut * 128 and unit.proc.poll() is None:
                    unit.kill()

            device.upload(dev, "map", data, progress=kill_at, timeout=0.5, retries=1)
        dev.close()
    finally:
        unit.stop()
    assert (unit.store / "beacon_map.yaml").read_bytes() == old
    unit = Lpsd(lps_bin("lpsd"), tmp_path, store=unit.store)  # the next start
    try:
        with unit.open() as dev:
            device.unlock(dev)
            result = device.upload(dev, "map", data)
        assert result.resumed_from == 0, "a restart starts the upload over"
        assert (unit.store / "beacon_map.yaml").read_bytes() == data
        assert not list(unit.store.glob("*.staging"))
    finally:
        unit.stop()


def test_flash_resumes_when_the_port_drops(lpsd):
    rng = rng_for(5)
    data = padded_map(rng, 300_000)  # 293 binary chunk frames
    opened = []

    class DropsAfter:
        def __init__(self, dev, n):
            object.__setattr__(self, "dev", dev)
            object.__setattr__(self, "n", n)

        def write(self, data):
            object.__setattr__(self, "n", self.n - 1)
            if self.n < 0:
                self.dev.close()
                raise OSError(5, "Input/output error")
            return self.dev.write(data)

        def __getattr__(self, name):
            return getattr(self.dev, name)

        def __setattr__(self, name, value):
            setattr(self.dev, name, value)

    def open_dev():
        dev = lpsd.open()
        opened.append(dev)
        return DropsAfter(dev, int(rng.integers(20, 200))) if len(opened) == 1 else dev

    result = flash.flash(open_dev, "map", data)
    assert len(opened) == 2 and result.resumed_from > 0
    assert (lpsd.store / "beacon_map.yaml").read_bytes() == data


def test_garbage_on_the_line_does_not_stop_requests(lpsd):
    rng = rng_for(31)
    with lpsd.open() as dev:
        for _ in range(5):
            dev.write(rng.bytes(300) + b"$PLPSC,STAT" + rng.bytes(50))
            assert device.version(dev)["protocol"] == 2
        dev.write(b"$PLPSC,VERSION*00\r\n")  # a bad checksum: lpsd answers ERR, we skip it
        assert device.status(dev)["state"]
        device.unlock(dev)
        device.upload(dev, "map", edited_map("after garbage"))
    assert (lpsd.store / "beacon_map.yaml").read_bytes() == edited_map("after garbage")


def test_log_lpsd_nmea(lpsd, tmp_path):
    out = tmp_path / "lpsd.log"
    proc = run_lps("log", "--port", lpsd.port, "--out", str(out), "--duration", "2")
    assert proc.returncode == 0, proc.stderr
    assert "0 with a bad checksum" in proc.stderr
    log = read_log_file(str(out))
    assert not log.bad_lines and len(log.records) > 20
    assert all(device.parse_sentence(r.sentence.encode("latin-1")) for r in log.records)
    assert any(r.sentence[3:6] == "GGA" for r in log.records)
    dest = tmp_path / "lpsd.csv"
    assert run_lps("export", str(out), "--out", str(dest)).returncode == 0
    assert len(dest.read_text().splitlines()) > 5


def test_the_unlock_code_from_the_config(lps_bin, tmp_path):
    config = tmp_path / "lpsd.yaml"
    text = CONFIG.read_text()
    assert "unlock_code: lps" in text
    text = text.replace("unlock_code: lps", "unlock_code: s3cret")
    text = text.replace("file: default_map.yaml", f"file: {MAP}")
    text = text.replace("../../tests/scenarios/", f"{ROOT}/tests/scenarios/")
    config.write_text(text)
    unit = Lpsd(lps_bin("lpsd"), tmp_path, config=config)
    try:
        with unit.open() as dev:
            with pytest.raises(device.DeviceNak, match="BAD_CODE"):
                device.unlock(dev, "lps")
            assert device.unlock(dev, "s3cret") > 0
    finally:
        unit.stop()


def test_a_firmware_that_fails_its_self_test_is_rolled_back(lpsd):
    """lpsd starts an uploaded binary with --self-test; one that fails is rolled back to the
    previous binary, or removed when there was none, and STATUS says so."""
    good = b"#!/bin/sh\n# stands in for a new lpsd that starts\nexit 0\n"
    bad = b"#!/bin/sh\n# a new lpsd that does not start\nexit 1\n"
    current = lpsd.store / "lpsd"
    with lpsd.open() as dev:
        device.unlock(dev)
        device.upload(dev, "firmware", bad, timeout=15)
        assert device.status(dev)["firmware"] == "rolled_back"
        assert not current.exists(), "a first firmware that failed its self-test was kept"
        device.upload(dev, "firmware", good, timeout=15)
        assert device.status(dev)["firmware"] == "staged"
        assert current.read_bytes() == good
        assert current.stat().st_mode & 0o111, "the new binary is not executable"
        device.upload(dev, "firmware", bad, timeout=15)
        assert device.status(dev)["firmware"] == "rolled_back"
        assert current.read_bytes() == good, "the failing binary replaced the good one"


def test_without_a_store_lpsd_leaves_no_temporary_directory(lps_bin, tmp_path):
    """With no maintenance.store_dir lpsd keeps a temporary store (in $TMPDIR) that refuses
    uploads; it is gone when lpsd ends, by --duration or by SIGTERM, and when the config fails."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {"PATH": "/usr/bin:/bin", "TMPDIR": str(scratch)}
    cmd = [str(lps_bin("lpsd")), "--config", str(CONFIG), "--serial", "file:/dev/null"]
    done = subprocess.run(cmd + ["--duration", "0.5", "--quiet"], env=env, capture_output=True)
    assert done.returncode == 0, done.stderr
    assert list(scratch.iterdir()) == []

    proc = subprocess.Popen(cmd + ["--quiet"], env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 20
    while not any(scratch.iterdir()):  # the store exists while lpsd runs
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0
    assert list(scratch.iterdir()) == []

    # A map that is not there fails the start after the temporary store was made.
    bad = tmp_path / "bad.yaml"
    text = CONFIG.read_text().replace("file: default_map.yaml", f"file: {tmp_path}/no_map.yaml")
    bad.write_text(text.replace("../../tests/scenarios/", f"{ROOT}/tests/scenarios/"))
    failed = subprocess.run(
        cmd[:2] + [str(bad)] + cmd[3:] + ["--duration", "0.5"],
        env=env,
        capture_output=True,
        text=True,
    )
    assert failed.returncode != 0
    assert "no_map.yaml" in failed.stderr
    assert list(scratch.iterdir()) == []
