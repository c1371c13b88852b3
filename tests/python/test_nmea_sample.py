"""lpsd's NMEA epochs (build/bin/lps-nmea-sample) parse in pynmea2 and obey AgOpenGPS AgIO's rules
(tests/python/nmea_rules.py lists them, from issue 5).
"""

import re
import subprocess

import pynmea2
import pytest
from nmea_rules import agio_check, split

PROFILES = ["gpsd", "agopengps", "all"]
STATES = ["validated", "degraded", "coasting", "none"]


def epoch(lps_bin, *args: str) -> str:
    out = subprocess.run(
        [str(lps_bin("lps-nmea-sample")), *args], capture_output=True, check=True, timeout=10
    )
    return out.stdout.decode("ascii")  # bytes: text mode would turn CRLF into LF


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("state", STATES)
def test_every_sentence_parses_in_pynmea2(lps_bin, profile, state):
    text = epoch(
        lps_bin,
        "--profile",
        profile,
        "--state",
        state,
        "--velocity",
        "1.5,2,0",
        "--enu",
        "-250.5,1234.25,1.0",
        "--rpy-deg",
        "2,-1,75",
    )
    for s in split(text):
        msg = pynmea2.parse(s.strip(), check=True)
        assert msg.render(checksum=True, dollar=True) == s.strip()
        if isinstance(msg, pynmea2.GGA):
            if state == "none":
                assert msg.gps_qual == 0 and msg.lat == "" and msg.lon == ""
            else:
                assert msg.gps_qual in (4, 5, 6) and msg.lat and msg.lon


@pytest.mark.parametrize("state", ["validated", "degraded", "coasting"])
def test_agopengps_profile_obeys_agio(lps_bin, state):
    text = epoch(
        lps_bin,
        "--profile",
        "agopengps",
        "--state",
        state,
        "--velocity",
        "-3,-2,0",
        "--origin",
        "-33.8688,-151.2093,58",
        "--enu",
        "-9999.5,-9999.5,-5",
    )
    agio_check(text)
    gga = [s for s in split(text) if s.startswith("$GNGGA")][0].split(",")
    assert gga[6] == {"validated": "4", "degraded": "5", "coasting": "6"}[state]


def test_gpsd_profile_order_and_agio_talkers(lps_bin):
    text = epoch(lps_bin, "--profile", "gpsd", "--velocity", "1,0,0")
    addresses = [s[1:6] for s in split(text)]
    assert addresses[:4] == ["GNRMC", "GNVTG", "GNHDT", "GNGGA"]
    for s in split(text):
        if s.startswith("$P"):
            assert len(s) <= 100, "gpsd keeps proprietary sentences up to 100 characters"
        else:
            assert len(s) <= 82


def test_agio_checker_rejects_what_agio_rejects(lps_bin):
    good = epoch(lps_bin, "--profile", "agopengps", "--velocity", "1,0,0")
    agio_check(good)
    with pytest.raises(AssertionError):
        agio_check(good.replace("$GNVTG", "$GLVTG"))  # talker, and the checksum now fails too
    with pytest.raises(AssertionError):
        agio_check(good + good)  # two epochs in one chunk: over 301
    with pytest.raises(AssertionError):
        agio_check("".join(s for s in split(good) if "VTG" not in s))
    lower = re.sub(r"\*([0-9A-F]{2})", lambda m: "*" + m.group(1).lower(), good)
    if lower != good:
        with pytest.raises(AssertionError):
            agio_check(lower)


def test_latitude_keeps_a_centimetre(lps_bin):
    a = epoch(lps_bin, "--profile", "gpsd", "--enu", "0,0,0")
    b = epoch(lps_bin, "--profile", "gpsd", "--enu", "0,0.01,0")
    lat_a = pynmea2.parse([s for s in split(a) if "GGA" in s][0].strip()).latitude
    lat_b = pynmea2.parse([s for s in split(b) if "GGA" in s][0].strip()).latitude
    metres = (lat_b - lat_a) * 111_132.0
    assert metres == pytest.approx(0.01, abs=0.002)


def test_bad_option_is_an_error(lps_bin):
    out = subprocess.run(
        [str(lps_bin("lps-nmea-sample")), "--state", "great"],
        capture_output=True,
        text=True,
        timeout=10,
    )
    assert out.returncode == 2 and "--state" in out.stderr
