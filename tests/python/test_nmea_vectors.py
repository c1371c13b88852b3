"""tests/vectors/nmea_epochs.json against host/lps/geodesy.py and pynmea2, and lps-nmea-sample.

The C++ side (tests/cpp/nmea/vectors_test.cpp) requires EpochWriter to reproduce each epoch; here
the content is checked independently: latitude/longitude/height from the Python geodesy, true
heading from its local rotation, the quality mapping, empty fields without a fix.
"""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pynmea2
import pytest
from lps.geodesy import GeodeticPoint, LocalFrame
from nmea_rules import angle_diff_deg, true_heading_deg

VECTORS = Path(__file__).resolve().parents[1] / "vectors"
CASES = json.loads((VECTORS / "nmea_epochs.json").read_text())["cases"]
QUALITY = {"validated": 4, "degraded": 5, "coasting": 6, "none": 0}


def sentences(case):
    text = case["epoch"]
    assert text.endswith("\r\n")
    return {s.split(",")[0][1:]: s for s in text[:-2].split("\r\n")}


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_epoch_content_agrees_with_python_geodesy(case):
    s = sentences(case)
    for text in s.values():
        pynmea2.parse(text, check=True)
    gga = pynmea2.parse(s["GNGGA"])
    assert gga.gps_qual == (
        5
        if case["state"] == "validated" and case["sigma_m"] * math.sqrt(2) > 0.05
        else QUALITY[case["state"]]
    )
    if case["state"] == "none":
        assert gga.lat == gga.lon == "" and gga.altitude is None
        assert pynmea2.parse(s["GNHDT"]).heading is None
        return
    frame = LocalFrame(GeodeticPoint(*case["origin"]))
    lat, lon, h = frame.enu_to_geodetic(np.array(case["enu_m"]))
    # 6 decimals of minutes: half a unit is 8.3e-9 degrees.
    assert gga.latitude == pytest.approx(float(lat), abs=1e-8)
    assert gga.longitude == pytest.approx(float(lon), abs=1e-8)
    assert float(gga.altitude) == pytest.approx(float(h), abs=0.006)
    assert int(gga.num_sats) == case["used"]
    # True heading: the body x axis in the ENU frame at the vehicle's own latitude/longitude.
    heading = true_heading_deg(frame, case["enu_m"], case["rpy_deg"])
    hdt = float(pynmea2.parse(s["GNHDT"]).heading)
    assert angle_diff_deg(hdt, heading) == pytest.approx(0.0, abs=6e-4)
    if "PAOGI" in s:
        words = s["PAOGI"].split("*")[0].split(",")
        assert len(words) > 14 and float(words[12]) == pytest.approx(hdt, abs=1e-3)


def test_true_heading_differs_from_grid_away_from_origin():
    case = next(c for c in CASES if c["name"].startswith("10 km east"))
    hdt = float(pynmea2.parse(sentences(case)["GNHDT"]).heading)
    assert case["rpy_deg"][2] == 90.0  # facing grid north
    assert 0.08 < hdt < 0.1  # meridian convergence 10 km east at 45 deg


def test_sample_tool_still_writes_the_vectors(lps_bin):
    spec = importlib.util.spec_from_file_location("mk", VECTORS / "make_nmea_epochs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for case in CASES:
        assert module.run_sample(case, lps_bin("lps-nmea-sample")) == case["epoch"], case["name"]
