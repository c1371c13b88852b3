"""`lps log` and `lps export`: every line recorded with receive times over a pty, the live
status line from GGA and $PLPS, and exports of whole, cut-off and plain logs."""

from __future__ import annotations

import io
import json
import time

from fake_lpsd import PtyPeer, nmea_epoch
from host_tool_support import run_lps
from lps import device, export, log, ports
from lps.logfile import LogWriter, read_log, read_log_file


def test_record_keeps_every_line_with_its_receive_time():
    with PtyPeer(epoch_s=0.002) as peer:
        dev = device.open_port(peer.path, 921600)
        stream = io.StringIO()
        writer = LogWriter(stream, source=peer.path, baud=921600)
        t0 = time.time_ns()
        stats = log.record(dev, writer, duration_s=1.0)
        t1 = time.time_ns()
        dev.close()
        sent = bytes(peer.sent)
    parsed = read_log(io.BytesIO(stream.getvalue().encode()))
    assert parsed.header["baud"] == 921600 and not parsed.bad_lines
    lines = [r.sentence for r in parsed.records]
    assert len(lines) == stats.lines > 100
    # What the peer sent from the first line the logger saw whole (lines sent before the port
    # was open are not the logger's) to the last, is exactly what was logged: nothing lost.
    expected = sent.decode("latin-1").split("\r\n")
    starts = [k for k in range(len(expected)) if expected[k : k + len(lines)] == lines]
    assert starts, "the log is not one unbroken run of what the peer sent"
    assert starts[0] < 50, "the logger missed more than its start-up"
    assert all(device.parse_sentence(s.encode()) for s in lines)
    times = [r.rx_utc_ns for r in parsed.records]
    assert times == sorted(times) and t0 <= times[0] and times[-1] <= t1


def test_epoch_tracker_status_line():
    tracker = log.EpochTracker()
    for i in range(11):
        for line in nmea_epoch(1000.0 + i / 10).split(b"\r\n"):
            if line:
                tracker.add(line, i / 10)
    tracker.add(b"$GNGGA,broken*00", 1.0)
    text = tracker.line()
    assert "fix validated" in text and "7 beacons" in text and "sigma 0.011 m" in text
    assert "10.0 Hz" in text and "1 bad" in text


def test_lps_log_command_then_export(tmp_path):
    out = tmp_path / "run.log"
    with PtyPeer(epoch_s=0.05) as peer:
        proc = run_lps("log", "--port", peer.path, "--out", str(out), "--duration", "1")
    assert proc.returncode == 0, proc.stderr
    assert "fix validated" in proc.stderr and "0 with a bad checksum" in proc.stderr
    parsed = read_log_file(str(out))
    assert parsed.header["source"] == peer.path and len(parsed.records) >= 10
    proc = run_lps("log", "--port", "x", "--out", str(out))
    assert proc.returncode == 1 and "--force" in proc.stderr
    for fmt in export.FORMATS:
        dest = tmp_path / f"run.{fmt}"
        proc = run_lps("export", str(out), "--out", str(dest))
        assert proc.returncode == 0, proc.stderr
    csv_lines = (tmp_path / "run.csv").read_text().splitlines()
    assert csv_lines[0].startswith("rx_utc_ns,time,lat_deg") and len(csv_lines) >= 11
    rows = [json.loads(x) for x in (tmp_path / "run.jsonl").read_text().splitlines()]
    assert rows[0]["state"] == "V" and rows[0]["quality"] == 4 and rows[0]["x_m"] == 125.4
    geo = json.loads((tmp_path / "run.geojson").read_text())
    lon, lat, h = geo["features"][0]["geometry"]["coordinates"]
    assert abs(lat - (44 + 59.973977 / 60)) < 1e-9 and abs(lon - (7 + 30.095421 / 60)) < 1e-9
    assert h == 251.2


def test_a_log_cut_off_mid_sentence_still_exports(tmp_path):
    stream = io.StringIO()
    writer = LogWriter(stream, source="x")
    for i, line in enumerate(nmea_epoch(5.0).split(b"\r\n")[:2]):
        writer.write(1_000 + i, line)
    text = stream.getvalue()
    path = tmp_path / "cut.log"
    path.write_text(text + text.splitlines()[1][:40])
    dest = tmp_path / "cut.csv"
    proc = run_lps("export", str(path), "--out", str(dest))
    assert proc.returncode == 0 and "cut off" in proc.stderr
    assert len(dest.read_text().splitlines()) == 2


def test_a_plain_nmea_capture_exports_without_receive_times(tmp_path):
    path = tmp_path / "capture.nmea"
    path.write_bytes(nmea_epoch(1.0) + nmea_epoch(1.1) + b"$GNGGA,cut")
    rows, skipped = export.epochs(read_log_file(str(path)))
    assert len(rows) == 2 and skipped == 1 and "rx_utc_ns" not in rows[0]


def test_ports_marks_usb_serial_adapters_and_patterns():
    class Port:
        def __init__(self, device, vid=None, description="n/a", hwid="n/a"):
            self.device, self.vid, self.description, self.hwid = device, vid, description, hwid
            self.serial_number = None

    assert ports.classify(Port("/dev/ttyUSB0", 0x0403)).why == "USB-serial (FTDI)"
    assert ports.classify(Port("/dev/ttyUSB1", 0x1A86)).likely
    assert not ports.classify(Port("/dev/ttyS0")).likely
    assert ports.classify(Port("/dev/ttyACM0", description="lps unit 7"), "LPS UNIT").likely
    proc = run_lps("ports")
    assert proc.returncode in (0, 1)
