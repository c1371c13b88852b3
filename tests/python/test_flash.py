"""`lps flash`: validation before anything is sent, end-to-end uploads into a store over a pty
(the test twin of lpsd, tests/python/fake_lpsd.py), resume after a dropped port, rollback."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import pytest
from fake_lpsd import FakeServer, PtyPeer
from host_tool_support import rng_for, run_lps
from lps import device, flash
from lps.errors import LpsError

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures" / "camera"
VECTOR_MAP = base64.b64decode(
    json.loads((ROOT / "tests/vectors/protocol_frames.json").read_text())["file"]["content_base64"]
)
STATUS = "state=validated,beacons=7,sensor=1456x1088,latency_p50_ms=2.1,epochs=10,uptime_s=3"
INLINE_RIG = b"""cameras:
  - name: up
    model: pinhole
    intrinsics: {width: 1456, height: 1088, fx: 800, fy: 800, cx: 727.5, cy: 543.5}
    R_body_camera: [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]
"""


def test_a_valid_map_passes_and_a_duplicate_id_does_not():
    assert "8 beacons" in flash.validate("map", VECTOR_MAP, "m.yaml")[0]
    duplicate = VECTOR_MAP.replace(b"id: 1,", b"id: 0,")
    with pytest.raises(LpsError, match="duplicate id 0") as info:
        flash.validate("map", duplicate, "m.yaml")
    assert info.value.hint


def test_calibrations_are_checked_against_the_sensor():
    opencv = (FIXTURES / "pinhole_opencv.yml").read_bytes()
    assert flash.validate("calibration", opencv, "c.yml", (1456, 1088))
    assert flash.validate("calibration", INLINE_RIG, "rig.yaml", (1456, 1088))
    with pytest.raises(LpsError, match="1456x1088, but the unit's sensor is 640x480"):
        flash.validate("calibration", opencv, "c.yml", (640, 480))
    with pytest.raises(LpsError, match="sensor size is unknown") as info:
        flash.validate("calibration", opencv, "c.yml", None)
    assert "--sensor" in info.value.hint
    with pytest.raises(LpsError, match="no inline intrinsics"):
        flash.validate("calibration", (FIXTURES / "rig.yaml").read_bytes(), "rig.yaml", (1, 1))
    with pytest.raises(LpsError, match="no image size"):
        flash.validate("calibration", b"foo: 1\n", "c.yaml", (1456, 1088))


def test_configs_must_be_yaml_mappings_and_firmware_elf():
    assert flash.validate("config", b"output:\n  rate_hz: 10\n", "lpsd.yaml")
    with pytest.raises(LpsError, match="must be a YAML mapping"):
        flash.validate("config", b"- a\n- b\n", "lpsd.yaml")
    with pytest.raises(LpsError, match="lpsd.yaml:2"):
        flash.validate("config", b"a: 1\na: 2\n", "lpsd.yaml")
    with pytest.raises(LpsError, match="not an ELF"):
        flash.validate("firmware", b"#!/bin/sh\n", "lpsd")
    assert flash.validate("firmware", b"\x7fELF" + bytes(100), "lpsd")
    with pytest.raises(LpsError, match="empty"):
        flash.validate("map", b"", "m.yaml")


@pytest.fixture
def unit(tmp_path):
    store = tmp_path / "store"
    store.mkdir()
    with PtyPeer(FakeServer(store=store, status=STATUS)) as peer:
        peer.store = store
        yield peer


def test_flash_a_map_end_to_end(unit, tmp_path):
    (unit.store / "beacon_map.yaml").write_bytes(b"# the old map\n")
    path = tmp_path / "map.yaml"
    path.write_bytes(VECTOR_MAP)
    proc = run_lps("flash", str(path), "--kind", "map", "--port", unit.path)
    assert proc.returncode == 0, proc.stderr
    assert "verified and committed" in proc.stdout and "100.0%" in proc.stderr
    assert (unit.store / "beacon_map.yaml").read_bytes() == VECTOR_MAP
    assert (unit.store / "beacon_map.yaml.prev").read_bytes() == b"# the old map\n"
    proc = run_lps("flash", "--rollback", "--kind", "map", "--port", unit.path)
    assert proc.returncode == 0, proc.stderr
    assert (unit.store / "beacon_map.yaml").read_bytes() == b"# the old map\n"


def test_an_invalid_file_is_refused_before_sending(unit, tmp_path):
    path = tmp_path / "map.yaml"
    path.write_bytes(VECTOR_MAP.replace(b"id: 1,", b"id: 0,"))
    proc = run_lps("flash", str(path), "--kind", "map", "--port", unit.path)
    assert proc.returncode == 1 and "duplicate id" in proc.stderr and "hint:" in proc.stderr
    cal = tmp_path / "cal.yaml"
    cal.write_bytes(INLINE_RIG.replace(b"1456", b"1920"))
    proc = run_lps("flash", str(cal), "--kind", "calibration", "--port", unit.path)
    assert proc.returncode == 1 and "1920x1088, but the unit's sensor is 1456x1088" in proc.stderr
    assert b"BEGIN" not in unit.received and b"UNLOCK" not in unit.received
    assert not list(unit.store.iterdir())


def test_flash_calibration_with_the_sensor_from_status(unit, tmp_path):
    cal = tmp_path / "cal.yaml"
    cal.write_bytes(INLINE_RIG)
    proc = run_lps("flash", str(cal), "--kind", "calibration", "--port", unit.path)
    assert proc.returncode == 0, proc.stderr
    assert (unit.store / "calibration.yaml").read_bytes() == INLINE_RIG


def test_wrong_unlock_code_is_an_error_with_a_hint(unit, tmp_path):
    path = tmp_path / "map.yaml"
    path.write_bytes(VECTOR_MAP)
    proc = run_lps("flash", str(path), "--kind", "map", "--unlock-code", "x", "--port", unit.path)
    assert proc.returncode == 1 and "BAD_CODE" in proc.stderr and "unlock_code" in proc.stderr


class DropsAfter:
    """A port that fails after `n` writes, as an unplugged USB adapter does."""

    def __init__(self, dev, n: int):
        self.dev, self.n = dev, n

    def write(self, data):
        self.n -= 1
        if self.n < 0:
            raise OSError(5, "Input/output error")
        return self.dev.write(data)

    def __getattr__(self, name):
        return getattr(self.dev, name)

    def __setattr__(self, name, value):
        if name in ("dev", "n"):
            object.__setattr__(self, name, value)
        else:
            setattr(self.dev, name, value)


def test_flash_resumes_after_the_port_drops_at_random_points(unit):
    rng = rng_for(2024)
    data = rng.bytes(300_000)  # 293 binary chunk frames
    (unit.store / "lpsd.yaml").write_bytes(b"old: config\n")
    for cut in rng.integers(3, 200, size=4):
        opened = []

        def open_dev(cut=int(cut), opened=opened):
            dev = device.open_port(unit.path, 921600)
            opened.append(dev)
            return DropsAfter(dev, cut) if len(opened) == 1 else dev

        notes = []
        result = flash.flash(open_dev, "config", data, on_reconnect=notes.append)
        assert len(opened) == 2 and notes
        assert result.resumed_from > 0
        assert (unit.store / "lpsd.yaml").read_bytes() == data
        assert (unit.store / "lpsd.yaml.prev").read_bytes() in (b"old: config\n", data)
        (unit.store / "lpsd.yaml").write_bytes(b"old: config\n")


def test_an_upload_cut_off_for_good_changes_nothing(unit):
    (unit.store / "beacon_map.yaml").write_bytes(b"# the old map\n")
    data = rng_for(8).bytes(100_000)

    def open_dev():
        return DropsAfter(device.open_port(unit.path), 40)

    def gone():
        raise LpsError("no such port")

    calls = iter([open_dev])
    with pytest.raises(LpsError, match="did not come back"):
        flash.flash(lambda: next(calls, gone)(), "map", data, reconnect_s=0.5)
    assert (unit.store / "beacon_map.yaml").read_bytes() == b"# the old map\n"
    assert not (unit.store / "beacon_map.yaml.prev").exists()


def test_status_and_config_commands(unit):
    proc = run_lps("status", "--port", unit.path, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"]["sensor"] == "1456x1088"
    proc = run_lps("config", "set", "output.talker", "GP", "--port", unit.path)
    assert proc.returncode == 0 and proc.stdout == "output.talker = GP\n"
    proc = run_lps("config", "show", "--port", unit.path)
    assert "output.talker = GP" in proc.stdout and "output.rate_hz = 10" in proc.stdout
    proc = run_lps("config", "set", "output.rate_hz", "7", "--port", unit.path)
    assert proc.returncode == 1 and "BAD_VALUE" in proc.stderr and "hint:" in proc.stderr


def test_no_port_is_an_error_with_a_hint():
    proc = run_lps("status", "--port", "/dev/does-not-exist")
    assert proc.returncode == 1 and "cannot open" in proc.stderr and "lps ports" in proc.stderr
