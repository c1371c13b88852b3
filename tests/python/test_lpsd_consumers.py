"""lpsd's NMEA through real processes and ptys to the programs that consume it: gpsd 3.22 against
the simulated truth, pynmea2 on every sentence, AgOpenGPS AgIO's rules on the agopengps profile,
garbage written into the port while it streams, and configurations it must refuse at start.
Needs the built lpsd (the lps_bin fixture) and gpsd (`make deps`).

The issue asks for gpsd's TPV within 1 cm of the truth, and the gpsd test asserts it of every
RTK-fixed TPV after the first SETTLE_S s, on two draws of the default scenario: its own (seed 1)
and seed 5, the worst of seeds 2-8 at the old 200 us exposure (1.23 cm). 2026-12-25, eighth
session, four runs each at 800 us: seed 1 RMS 0.13-0.16 cm, the largest 0.36-0.40 cm; seed 5 RMS
0.17 cm, the largest 0.40-0.55 cm; at 4.0-6.5 s of the pass, where no camera sees a beacon abeam
and the geometry is weakest along track (docs/lpsd.md "Where it stands"). At 200 us, ten runs of
seed 1 gave RMS 0.21-0.26 cm and maxima 0.50-0.80 cm. Before the filter's quiet model
(docs/resection.md "Pose filter", IMM) six runs gave RMS 0.38-0.43 cm and maxima 0.88-1.24 cm,
and the test asserted only RMS <= 2 cm and 5 cm (5.5 cm once in CI before the motion's error went
into the bearings' covariance: docs/lpsd.md "Pipeline").
(The start-up epochs once reported quality 4 while 13-19 cm behind the truth; since 91183d9 a fix
is validated only after the filter knows its velocity, and test_a_validated_epoch_is_within_5_cm
guards that.)
"""

from __future__ import annotations

import calendar
import csv
import json
import math
import re
import socket
import subprocess
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np
import pynmea2
import pytest
import serial
import yaml
from host_tool_support import rng_for
from lps.geodesy import GeodeticPoint, LocalFrame
from nmea_rules import agio_check, angle_diff_deg, check_sentence, true_heading_deg

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "firmware" / "config" / "default.yaml"
MAP = ROOT / "firmware" / "config" / "default_map.yaml"
VECTORS = ROOT / "tests" / "vectors"
GPSD = Path("/usr/sbin/gpsd")
SETTLE_S = 3.0  # the first fixes are quality 5/6 while the filter converges
ORIGIN = GeodeticPoint(**yaml.safe_load(MAP.read_text())["origin"])
FRAME = LocalFrame(ORIGIN)
AGOPENGPS = {"profile": "agopengps", "rate_hz": 20, "sentences": ["VTG", "HDT", "GGA", "PAOGI"]}


# --- running lpsd --------------------------------------------------------------------------------


def write_config(tmp: Path, output: dict | None = None, edit=None) -> Path:
    """firmware/config/default.yaml with absolute paths, `output` replaced, `edit(cfg)` applied."""
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg["map"]["file"] = str((CONFIG.parent / cfg["map"]["file"]).resolve())
    cfg["source"]["scenario"] = str((CONFIG.parent / cfg["source"]["scenario"]).resolve())
    if output is not None:
        cfg["output"] = output
    if edit is not None:
        edit(cfg)
    path = tmp / f"lpsd-{time.monotonic_ns()}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


class Lpsd:
    """One lpsd process streaming on its own pty, writing the truth CSV."""

    def __init__(self, binary: Path, tmp: Path, config: Path, duration_s: float):
        self.link = tmp / f"lpsd-{time.monotonic_ns()}.pty"
        self.truth = tmp / f"truth-{time.monotonic_ns()}.csv"
        self.proc = subprocess.Popen(
            [str(binary), "--config", str(config), "--pty", str(self.link)]
            + ["--truth", str(self.truth), "--duration", str(duration_s)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 20
        while not self.link.exists():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"lpsd did not create {self.link}: {self.stop()}")
            time.sleep(0.02)

    def open(self) -> serial.Serial:
        return serial.Serial(str(self.link), 115200, timeout=0.05)

    def stop(self) -> str:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        return self.proc.stderr.read() if self.proc.stderr else ""


def read_until_exit(lpsd: Lpsd, port: serial.Serial) -> bytes:
    """Everything lpsd writes until it ends its run (--duration) and closes the pty."""
    data = bytearray()
    while True:
        try:
            chunk = port.read(4096)
        except serial.SerialException:  # the master side closed: lpsd's run has ended
            break
        data += chunk
        if not chunk and lpsd.proc.poll() is not None:
            break
    return bytes(data)


def read_truth(path: Path) -> dict[int, dict[str, float]]:
    """The truth CSV keyed by UTC in milliseconds (epochs are on whole centiseconds)."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert rows, f"{path} has no rows"
    return {round(int(r["t_utc_ns"]) / 1e6): {k: float(v) for k, v in r.items()} for r in rows}


# --- the stream as epochs ------------------------------------------------------------------------


@dataclass
class Epoch:
    sentences: list[str] = field(default_factory=list)  # each with its CR LF

    @property
    def text(self) -> str:
        return "".join(self.sentences)

    def get(self, kind: str) -> str | None:
        """The sentence of a kind (GGA, VTG, ... without the talker; PAOGI, PLPS whole)."""
        for s in self.sentences:
            address = s[1 : s.index(",")]
            if address == kind or (not address.startswith("P") and address[2:] == kind):
                return s
        return None

    def words(self, kind: str) -> list[str]:
        s = self.get(kind)
        assert s is not None, f"no {kind} in {self.text!r}"
        return s[: s.index("*")].split(",")


def lines(data: bytes) -> list[str]:
    """Complete CR LF lines of the stream (a cut-off last line is dropped); all ASCII."""
    text = data.decode("ascii")  # raises on any non-ASCII byte
    parts = text.split("\r\n")
    assert "\n" not in "".join(parts[:-1]) and "\r" not in "".join(parts[:-1]), (
        "a line ended without CR LF"
    )
    return [p + "\r\n" for p in parts[:-1] if p]


def epochs(data: bytes, first: str) -> tuple[list[Epoch], list[str]]:
    """The stream cut into epochs, each starting at its first sentence `first` (the documented
    order); maintenance replies ($PLPSA) apart. The last epoch may be cut off: dropped."""
    out: list[Epoch] = []
    replies: list[str] = []
    for s in lines(data):
        if s.startswith("$PLPSA,"):
            replies.append(s)
            continue
        address = s[1 : s.index(",")] if "," in s else s
        if address[2:] == first or address == first:
            out.append(Epoch())
        if out:  # a partial epoch before the first start is dropped
            out[-1].sentences.append(s)
    return out[:-1], replies


def nmea_time_cs(hhmmss: str) -> int:
    h, m, s = int(hhmmss[:2]), int(hhmmss[2:4]), round(float(hhmmss[4:]) * 100)
    return (h * 3600 + m * 60) * 100 + s


def truth_by_tod_cs(truth: dict[int, dict[str, float]]) -> dict[int, dict[str, float]]:
    return {round(ms / 10) % 8_640_000: row for ms, row in truth.items()}


def horizontal_error_m(lat: float, lon: float, h: float, row: dict[str, float]) -> float:
    enu = FRAME.geodetic_to_enu(lat, lon, h)
    return math.hypot(float(enu[0]) - row["x_m"], float(enu[1]) - row["y_m"])


def truth_heading_deg(row: dict[str, float]) -> float:
    return true_heading_deg(
        FRAME,
        [row["x_m"], row["y_m"], row["z_m"]],
        [row["roll_deg"], row["pitch_deg"], row["yaw_deg"]],
    )


# --- gpsd ----------------------------------------------------------------------------------------


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def iso_to_ms(t: str) -> int:
    d = datetime.strptime(t, "%Y-%m-%dT%H:%M:%S.%fZ")
    return calendar.timegm(d.timetuple()) * 1000 + round(d.microsecond / 1000)


@dataclass
class GpsdRun:
    reports: list[dict]  # gpsd's JSON
    nmea: list[str]  # the sentences gpsd read, as it relays them ("nmea": true)
    truth: dict[int, dict[str, float]]


def watch_gpsd(link: Path, tmp: Path, lpsd: Lpsd) -> tuple[list[dict], list[str]]:
    """gpsd 3.22 on lpsd's pty (-b read-only: it never writes to our port; -n: polls without
    waiting for a client), watched in JSON with the raw NMEA until lpsd ends; ended by its PID."""
    port = free_port()
    gpsd = subprocess.Popen(
        [str(GPSD), "-N", "-n", "-b", "-S", str(port), "-F", str(tmp / "gpsd.sock"), str(link)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 10
        while True:
            try:
                client = socket.create_connection(("127.0.0.1", port), timeout=1)
                break
            except OSError:
                if gpsd.poll() is not None or time.monotonic() > deadline:
                    pytest.fail(f"gpsd did not listen on {port}: {gpsd.stderr.read()!r}")
                time.sleep(0.05)
        with client:
            client.sendall(b'?WATCH={"enable":true,"json":true,"nmea":true}\n')
            buf = b""
            client.settimeout(0.2)
            while lpsd.proc.poll() is None:
                try:
                    chunk = client.recv(65536)
                except TimeoutError:
                    continue
                if not chunk:
                    break
                buf += chunk
    finally:
        gpsd.terminate()
        try:
            gpsd.wait(timeout=5)
        except subprocess.TimeoutExpired:
            gpsd.kill()
            gpsd.wait(timeout=5)
    text = buf.decode("ascii").splitlines()
    return [json.loads(x) for x in text if x.startswith("{")], [
        x for x in text if x.startswith("$")
    ]


def with_seed(tmp: Path, seed: int):
    """A config edit running the default scenario drawn with `seed` (its beacons' clocks, noise,
    scintillation, glints) from a copy of the scenario file in tmp."""

    def edit(cfg):
        scenario = Path(cfg["source"]["scenario"])
        text, n = re.subn(r"^seed: \d+$", f"seed: {seed}", scenario.read_text(), flags=re.M)
        assert n == 1, f"{scenario} has no top-level seed line"
        copy = tmp / f"scenario-seed{seed}.yaml"
        copy.write_text(text)
        cfg["source"]["scenario"] = str(copy)

    return edit


# The scenario's own draw and another: seed 5 of the default scenario was the worst of seeds 2-8
# at the 200 us exposure (1.23 cm at 3-12 s of the pass; 0.43 cm at 800 us).
@pytest.fixture(scope="module", params=[1, 5], ids=lambda seed: f"seed{seed}")
def gpsd_run(request, lps_bin, tmp_path_factory):
    if not GPSD.exists():
        pytest.fail(f"{GPSD} is missing: run `make deps`")
    tmp = tmp_path_factory.mktemp("gpsd-run")
    config = write_config(tmp, edit=with_seed(tmp, request.param))
    lpsd = Lpsd(lps_bin("lpsd"), tmp, config, duration_s=10)
    try:
        reports, nmea = watch_gpsd(lpsd.link, tmp, lpsd)
    finally:
        stderr = lpsd.stop()
    assert lpsd.proc.returncode == 0, stderr
    return GpsdRun(reports, nmea, read_truth(lpsd.truth))


def rtk_fixed_tpvs(run: GpsdRun) -> list[dict]:
    """TPVs after the first SETTLE_S s with status 3 (RTK fixed: GGA quality 4)."""
    settled_ms = min(run.truth) + SETTLE_S * 1000
    return [
        r
        for r in run.reports
        if r["class"] == "TPV"
        and "time" in r
        and iso_to_ms(r["time"]) >= settled_ms
        and r.get("status") == 3
    ]


def att_headings(run: GpsdRun) -> dict[int, float]:
    """gpsd 3.22 turns HDT into an ATT report with "heading" and no time, before the epoch's TPV
    (TPV "track" is the course over ground): an ATT belongs to the next TPV."""
    out, pending = {}, None
    for r in run.reports:
        if r["class"] == "ATT" and "heading" in r:
            pending = r["heading"]
        elif r["class"] == "TPV" and "time" in r and pending is not None:
            out[iso_to_ms(r["time"])] = pending
            pending = None
    return out


def test_gpsd_reports_lpsds_fix(gpsd_run):
    # gpsd (-n) may identify the driver before our client connects: then it is in the DEVICES
    # list answering ?WATCH, not in a DEVICE notification.
    drivers = [r.get("driver") for r in gpsd_run.reports if r["class"] == "DEVICE"] + [
        d.get("driver") for r in gpsd_run.reports if r["class"] == "DEVICES" for d in r["devices"]
    ]
    assert "NMEA0183" in drivers, gpsd_run.reports[:5]
    ggas = {}
    for s in gpsd_run.nmea:
        if s.startswith("$GNGGA"):
            ggas[nmea_time_cs(s.split(",")[1])] = pynmea2.parse(s, check=True)
    fixes = rtk_fixed_tpvs(gpsd_run)
    assert len(fixes) >= 30, f"only {len(fixes)} RTK-fixed TPVs: {gpsd_run.reports[:8]}"
    for r in fixes:
        ms = iso_to_ms(r["time"])
        assert ms in gpsd_run.truth, f"TPV time {r['time']} is no epoch's time"
        assert r["mode"] == 3, r
        g = ggas[round(ms / 10) % 8_640_000]
        assert g.gps_qual == 4
        assert r["lat"] == pytest.approx(g.latitude, abs=2e-9)  # gpsd prints 9 decimals
        assert r["lon"] == pytest.approx(g.longitude, abs=2e-9)
        assert r["altHAE"] == pytest.approx(float(g.altitude), abs=1e-3)


def test_gpsd_heading_is_the_true_heading(gpsd_run):
    headings = att_headings(gpsd_run)
    fixes = rtk_fixed_tpvs(gpsd_run)
    errors = []
    for r in fixes:
        ms = iso_to_ms(r["time"])
        if ms in headings:
            errors.append(abs(angle_diff_deg(headings[ms], truth_heading_deg(gpsd_run.truth[ms]))))
    assert len(errors) >= 0.9 * len(fixes), "gpsd reported no ATT heading from HDT"
    print(f"gpsd ATT heading vs truth: max {max(errors):.4f} deg over {len(errors)} epochs")
    assert max(errors) < 0.1


def test_gpsd_position_against_truth(gpsd_run):
    errors, times_s = [], []
    start_ms = min(gpsd_run.truth)
    for r in rtk_fixed_tpvs(gpsd_run):
        ms = iso_to_ms(r["time"])
        errors.append(horizontal_error_m(r["lat"], r["lon"], r["altHAE"], gpsd_run.truth[ms]))
        times_s.append((ms - start_ms) / 1000)
    errors_cm = 100 * np.array(errors)
    worst = int(np.argmax(errors_cm))
    # Where the worst is tells why (docs/lpsd.md "Where it stands": 3-6.6 s into the pass no
    # camera sees a beacon abeam, and the along-track position rests on beacons 88-300 m ahead;
    # with one filter model the TPVs there were 0.9-1.2 cm off).
    print(
        f"gpsd TPV vs truth: {len(errors_cm)} RTK-fixed TPVs, horizontal error max"
        f" {errors_cm.max():.2f} cm at {times_s[worst]:.1f} s of the pass,"
        f" RMS {math.sqrt(np.mean(errors_cm**2)):.2f} cm"
    )
    assert math.sqrt(np.mean(errors_cm**2)) <= 2.0
    assert errors_cm.max() < 1.0, f"a TPV {errors_cm.max():.2f} cm off at {times_s[worst]:.1f} s"


# --- the streams ---------------------------------------------------------------------------------


@dataclass
class Stream:
    epochs: list[Epoch]
    replies: list[str]
    truth: dict[int, dict[str, float]]
    raw: bytes
    summary: str = ""  # lpsd's run summary (stderr)


def run_stream(binary: Path, tmp: Path, output: dict | None, first: str, duration_s: float):
    lpsd = Lpsd(binary, tmp, write_config(tmp, output), duration_s)
    try:
        with lpsd.open() as port:
            data = read_until_exit(lpsd, port)
    finally:
        stderr = lpsd.stop()
    assert lpsd.proc.returncode == 0, stderr
    found, replies = epochs(data, first)
    summary = next((ln for ln in stderr.splitlines() if "summary " in ln), "")
    return Stream(found, replies, read_truth(lpsd.truth), data, summary)


@pytest.fixture(scope="module")
def gpsd_stream(lps_bin, tmp_path_factory):
    return run_stream(lps_bin("lpsd"), tmp_path_factory.mktemp("gpsd"), None, "RMC", 6)


@pytest.fixture(scope="module")
def agopengps_stream(lps_bin, tmp_path_factory):
    return run_stream(lps_bin("lpsd"), tmp_path_factory.mktemp("agio"), AGOPENGPS, "VTG", 6)


def settled(stream: Stream) -> list[Epoch]:
    start = nmea_time_cs(stream.epochs[0].words("GGA")[1])
    return [e for e in stream.epochs if nmea_time_cs(e.words("GGA")[1]) - start >= SETTLE_S * 100]


@pytest.mark.parametrize("profile", ["gpsd", "agopengps"])
def test_pynmea2_parses_every_sentence(request, profile):
    stream = request.getfixturevalue(f"{profile}_stream")
    assert len(stream.epochs) >= 30, stream.raw[:400]
    for e in stream.epochs:
        for s in e.sentences:
            check_sentence(s)
            msg = pynmea2.parse(s.strip(), check=True)
            assert msg.render(checksum=True, dollar=True) == s.strip()
            if s.startswith("$P"):
                assert isinstance(msg, pynmea2.ProprietarySentence), s
                assert msg.manufacturer in ("LPS", "AOG"), s


def test_gpsd_profile_epochs(gpsd_stream):
    expected = ["RMC", "VTG", "HDT", "GGA", "GST", "ZDA"]
    times = []
    for e in gpsd_stream.epochs:
        addresses = [s[1 : s.index(",")] for s in e.sentences]
        assert addresses == [f"GN{a}" for a in expected] + ["PLPS"], addresses
        t = {e.words(k)[1] for k in ("RMC", "GGA", "GST", "ZDA", "PLPS")}
        assert len(t) == 1, f"one epoch, one time: {e.text!r}"
        times.append(nmea_time_cs(t.pop()))
    assert all(np.diff(times) == 10), "10 Hz, no epoch lost"


def quality_matches_integrity(e: Epoch) -> None:
    """GGA quality is what the PLPS integrity state (and σ) says, docs/protocol.md."""
    gga, plps = e.words("GGA"), e.words("PLPS")
    state, sigma = plps[13], plps[8]
    expected = {"D": 5, "C": 6, "N": 0}.get(state)
    if state == "V":
        expected = 4 if float(sigma) <= 0.05 else 5
    assert int(gga[6]) == expected, e.text


def test_gpsd_profile_quality_is_the_integrity(gpsd_stream):
    for e in gpsd_stream.epochs:
        quality_matches_integrity(e)
    qualities = [e.words("GGA")[6] for e in settled(gpsd_stream)]
    print(f"gpsd profile: {qualities.count('4')} of {len(qualities)} settled epochs quality 4")
    assert "4" in qualities, qualities


def test_a_validated_epoch_is_within_5_cm_of_truth(gpsd_stream):
    """GGA quality 4 is RTK fixed to AgIO and gpsd: never 5 cm (validated_max_sigma_m) off."""
    truth = truth_by_tod_cs(gpsd_stream.truth)
    errors = []
    for e in gpsd_stream.epochs:
        gga = pynmea2.parse(e.get("GGA").strip())
        if gga.gps_qual != 4:
            continue
        row = truth[nmea_time_cs(e.words("GGA")[1])]
        errors.append(horizontal_error_m(gga.latitude, gga.longitude, float(gga.altitude), row))
    print(f"validated GGA vs truth: max {100 * max(errors):.2f} cm over {len(errors)} epochs")
    assert max(errors) < 0.05


def test_agopengps_profile_obeys_agio(agopengps_stream):
    stream = agopengps_stream
    assert len(stream.epochs) >= 60
    sizes = [len(e.text) for e in stream.epochs]
    print(f"agopengps epochs: {len(sizes)}, bytes min {min(sizes)} max {max(sizes)}")
    times = []
    for e in stream.epochs:
        agio_check(e.text)  # one write per epoch: AgIO's read chunk
        assert [s[1 : s.index(",")] for s in e.sentences] == ["GNVTG", "GNHDT", "GNGGA", "PAOGI"]
        gga, paogi = e.words("GGA"), e.words("PAOGI")
        assert len(gga) == 15, "GGA with all its 14 fields"
        assert paogi[1] == gga[1] and paogi[6] == gga[6], "PAOGI repeats GGA's time and quality"
        times.append(nmea_time_cs(gga[1]))
    gaps = np.diff(times)
    assert min(gaps) >= 5, "AgIO drops fixes closer than 50 ms apart"
    assert all(g == 5 for g in gaps), (
        f"20 Hz, no epoch lost: gaps (cs) {[(i, int(g)) for i, g in enumerate(gaps) if g != 5]}"
        f" of {len(gaps)}; lpsd: {stream.summary}"
    )
    for e in stream.epochs:  # no PLPS here: quality 4 needs 4 beacons (3 is degraded: 5)
        gga = e.words("GGA")
        assert gga[6] in ("0", "4", "5", "6"), e.text
        if gga[6] == "4":
            assert int(gga[7]) >= 4, e.text
        if gga[6] != "0" and int(gga[7]) == 3:
            assert gga[6] in ("5", "6"), e.text
    qualities = [e.words("GGA")[6] for e in settled(stream)]
    print(f"agopengps: {qualities.count('4')} of {len(qualities)} settled epochs quality 4")
    assert "4" in qualities, "AgIO's RTK alarm all the time"


def no_fix_epoch_is_empty(e: Epoch) -> None:
    gga = e.words("GGA")
    assert gga[6] == "0" and gga[2:6] == ["", "", "", ""] and gga[8:10] == ["", ""], e.text
    if e.get("RMC"):
        rmc = e.words("RMC")
        assert rmc[2] == "V" and rmc[3:9] == [""] * 6, e.text
    assert e.words("HDT")[1] == "", e.text
    assert e.words("VTG")[1] == e.words("VTG")[5] == "", e.text
    if e.get("PAOGI"):
        assert all(w == "" for w in e.words("PAOGI")[2:6] + e.words("PAOGI")[9:15]), e.text
    if e.get("PLPS"):
        assert e.words("PLPS")[13] == "N" and e.words("PLPS")[2:11] == [""] * 9, e.text


def test_no_position_without_a_fix(lps_bin, tmp_path):
    """A map whose beacons the camera never sees (IDs the scenario does not use): lpsd streams
    epochs without a fix, every one with empty position fields, never a stale position."""

    def renumber(cfg):
        m = yaml.safe_load(MAP.read_text())
        for b in m["beacons"]:
            b["id"] += 100
            b["name"] = f"X{b['id']}"
        path = tmp_path / "unseen_map.yaml"
        path.write_text(yaml.safe_dump(m, sort_keys=False))
        cfg["map"]["file"] = str(path)

    for output, first in ((None, "RMC"), (AGOPENGPS, "VTG")):
        lpsd = Lpsd(lps_bin("lpsd"), tmp_path, write_config(tmp_path, output, renumber), 3)
        try:
            with lpsd.open() as port:
                data = read_until_exit(lpsd, port)
        finally:
            stderr = lpsd.stop()
        assert lpsd.proc.returncode == 0, stderr
        found, _ = epochs(data, first)
        assert len(found) >= 10, (stderr, data[:300])
        for e in found:
            for s in e.sentences:
                pynmea2.parse(s.strip(), check=True)
            no_fix_epoch_is_empty(e)
            if output:
                agio_check(e.text)


# --- garbage into the port -----------------------------------------------------------------------


def test_garbage_on_the_port_does_not_stop_the_stream(lps_bin, tmp_path):
    rng = rng_for(20261212)
    bad = json.loads((VECTORS / "protocol_frames.json").read_text())["bad_input"]
    noise = [
        bytes(rng.integers(0, 256, 4096, dtype=np.uint8)).replace(b"$", b"#") + b"\r\n",
        b"$GNGGA,115305.12,,,,,0,00,,,M,,M,,*00\r\n",  # wrong checksum, not ours: no reply
        b"$GPRMC,garbage,,,\r\n",  # malformed, no checksum
        b"X" * 3000 + b"\r\n",  # oversize, no $
        b"$PLPSC," + b"Z" * 2000 + b"\r\n",  # oversize request
        b"\r\r\n\n\x00\xff$$$***\r\n",
    ]
    expected_noise_replies = ["$PLPSA,ERR,NAK,3,TOO_LONG*6D\r\n"]
    send = b"".join(noise)
    expected = list(expected_noise_replies)
    for case in bad:
        send += bytes.fromhex(case["send_hex"]) if "send_hex" in case else case["send"].encode()
        expected += case["expect"]
    send += b"$PLPSC,FROB*00\r\n".replace(b"00", f"{_xor(b'PLPSC,FROB'):02X}".encode())
    expected.append("$PLPSA,FROB,NAK,4,UNKNOWN_COMMAND")  # checksum checked by check_sentence
    send += b"$PLPSC,VERSION*2A\r\n"
    expected.append("$PLPSA,VERSION,ACK,lpsd 0.1.0,2*65\r\n")

    lpsd = Lpsd(lps_bin("lpsd"), tmp_path, write_config(tmp_path), duration_s=7)
    try:
        with lpsd.open() as port:
            before = bytearray()
            t_end = time.monotonic() + 1.5
            while time.monotonic() < t_end:
                before += port.read(4096)
            for i in range(0, len(send), 256):  # a UART's pace, more or less
                port.write(send[i : i + 256])
                before += port.read(4096)
            after = read_until_exit(lpsd, port)
    finally:
        stderr = lpsd.stop()
    assert lpsd.proc.returncode == 0, f"lpsd did not survive the garbage: {stderr}"
    found, replies = epochs(bytes(before) + after, "RMC")
    for r in replies:
        check_sentence(r)
    assert len(replies) == len(expected), replies
    for got, want in zip(replies, expected, strict=True):
        if want.startswith("$PLPSA,VERSION,ACK,"):  # the vectors' server is not lpsd's version
            assert re.match(r"^\$PLPSA,VERSION,ACK,lpsd [0-9.]+,2\*", got), got
        elif "*" not in want:
            assert got.startswith(want), got
        else:
            assert got == want
    # NMEA kept coming: every epoch complete and parseable, 10 Hz without a gap to the end.
    after_epochs, _ = epochs(after, "RMC")
    assert len(after_epochs) >= 20, f"the stream stopped after the garbage: {after[:300]!r}"
    times = []
    for e in found:
        for s in e.sentences:
            pynmea2.parse(s.strip(), check=True)
        times.append(nmea_time_cs(e.words("GGA")[1]))
    assert all(np.diff(times) == 10), "an epoch was lost or repeated"
    assert any(e.words("GGA")[6] == "4" for e in after_epochs), "no validated fix any more"


def _xor(body: bytes) -> int:
    x = 0
    for b in body:
        x ^= b
    return x


# --- configurations lpsd refuses -----------------------------------------------------------------


def duplicate_map(tmp: Path) -> Path:
    text = MAP.read_text()
    path = tmp / "dup_map.yaml"
    path.write_text(text + text[text.index("  - id: 0") : text.index("  - id: 1")])
    return path


REFUSED = {
    "unknown top-level key": (lambda cfg, tmp: cfg.update(colour="green"), ["colour"]),
    "unknown output key": (
        lambda cfg, tmp: cfg["output"].update(sentence=["GGA"]),
        ["output.sentence"],
    ),
    "duplicate beacon IDs": (
        lambda cfg, tmp: cfg["map"].update(file=str(duplicate_map(tmp))),
        ["dup_map.yaml", "beacons[12].id", "appears twice"],
    ),
    "calibration size": (
        lambda cfg, tmp: cfg["rig"]["cameras"][0]["intrinsics"].update(width=1280, height=960),
        ["1280x960", "1456x1088"],
    ),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_bad_configuration_exits_1_naming_it(lps_bin, tmp_path, case):
    edit, words = REFUSED[case]
    config = write_config(tmp_path, edit=lambda cfg: edit(cfg, tmp_path))
    truth = tmp_path / "truth.csv"
    out = subprocess.run(
        [str(lps_bin("lpsd")), "--config", str(config), "--serial", "-", "--duration", "2"]
        + ["--truth", str(truth)],
        capture_output=True,
        timeout=30,
    )
    stderr = out.stderr.decode()
    assert out.returncode == 1, stderr
    assert out.stdout == b"", "nothing written"
    assert stderr.startswith("lpsd: error: "), stderr
    for w in words:
        assert w in stderr, f"{w!r} not in {stderr!r}"
    if case.startswith("unknown"):
        assert config.name in stderr, "the message names the file"
    assert not truth.exists() or truth.read_text().count("\n") <= 1, "no epoch written"
