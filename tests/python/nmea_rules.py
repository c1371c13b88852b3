"""NMEA rules shared by the tests of lpsd's output: framing, checksums and AgOpenGPS AgIO's rules.

AgIO's rules, as issue 5 lists them from its source: GP/GN talkers only; CR-terminated sentences;
uppercase hex checksums; GGA keeps all its fields (AgIO wants more than 13 words); a read chunk
over 301 characters is dropped whole; VTG is its only speed source; HDT or $PAOGI carry true
heading ($PAOGI needs more than 14 words); its RTK alarm fires whenever GGA quality is not 4.
"""

from __future__ import annotations

import math
import re

import numpy as np

SENTENCE = re.compile(r"^\$([A-Z0-9]+)(,[^*\r\n]*)?\*([0-9A-F]{2})\r\n$")
AGIO_MAX_CHUNK = 301


def split(text: str) -> list[str]:
    parts = text.split("\r\n")
    assert parts[-1] == "", "the epoch must end with CRLF"
    return [p + "\r\n" for p in parts[:-1]]


def checksum(body: str) -> int:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return x


def check_sentence(s: str) -> str:
    """Asserts $address,...*HH<CR><LF> with the right uppercase checksum; returns the address."""
    m = SENTENCE.match(s)
    assert m, f"not $...*HH<CR><LF> with uppercase hex: {s!r}"
    body = s[1 : s.index("*")]
    assert int(m.group(3), 16) == checksum(body), s
    return m.group(1)


PLPS_MAX_BYTES = 100  # with CR LF: gpsd 3.22 passes a proprietary sentence this long harmlessly
PLPS_STATES = "VDCN"
PLPS_DRIFT = "OFU"  # field 15: drift monitor ok, flagged, not observable


def check_plps(s: str) -> list[str]:
    """Asserts docs/protocol.md's $PLPS: framing, <= 100 bytes, 14 fields (before the drift
    monitor, and still when an epoch has no drift state) or 15 (field 15: O, F or U); returns
    the words (address first)."""
    assert check_sentence(s) == "PLPS", s
    assert len(s) <= PLPS_MAX_BYTES, f"{len(s)} > {PLPS_MAX_BYTES} bytes: {s!r}"
    words = s[1 : s.index("*")].split(",")
    assert len(words) in (15, 16), f"{len(words) - 1} fields: {s!r}"
    assert words[13] in PLPS_STATES, s
    if len(words) == 16:
        assert words[15] in PLPS_DRIFT, s
    return words


def agio_check(text: str) -> None:
    """Raises AssertionError where AgIO would drop or misread the epoch."""
    assert len(text) <= AGIO_MAX_CHUNK, f"AgIO drops a chunk of {len(text)} > 301 characters"
    sentences = split(text)
    words = {}
    for s in sentences:
        address = check_sentence(s)
        body = s[1 : s.index("*")]
        if not address.startswith("P"):
            assert address[:2] in ("GP", "GN"), f"AgIO ignores talker {address[:2]}"
        words[address if address.startswith("P") else address[2:]] = ("$" + body).split(",")
    assert "VTG" in words, "VTG is AgIO's only speed source"
    assert "GGA" in words and len(words["GGA"]) > 13, "AgIO wants GGA with all its fields"
    heading_from = [w for w in ("HDT", "PAOGI") if w in words]
    assert heading_from, "no true heading for AgIO (HDT or PAOGI)"
    if "PAOGI" in words:
        assert len(words["PAOGI"]) > 14, "AgIO wants PAOGI with more than 14 words"


def rotation(rpy_deg) -> np.ndarray:
    """R_world_body from Z-Y-X roll, pitch, yaw in degrees (docs/conventions.md)."""
    r, p, y = (math.radians(a) for a in rpy_deg)
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    return rz @ ry @ rx


def true_heading_deg(frame, enu_m, rpy_deg) -> float:
    """The body x axis in the ENU frame at the vehicle's own latitude/longitude, degrees from
    true north clockwise, [0, 360)."""
    x_local = frame.local_rotation(np.asarray(enu_m, dtype=float)) @ rotation(rpy_deg)[:, 0]
    return math.degrees(math.atan2(x_local[0], x_local[1])) % 360.0


def angle_diff_deg(a: float, b: float) -> float:
    return (a - b + 180.0) % 360.0 - 180.0
