"""Writes tests/vectors/protocol_frames.json: lpsd's maintenance protocol as exchanged frames.

The host side of the protocol in a few lines (checksum, base64 chunks, CRC-32, SHA-256, COBS
binary chunk frames), and scripted sessions with the replies lpsd must give.
tests/cpp/protocol/maintenance_test.cpp and binary_frame_test.cpp replay them against
lps::protocol::MaintenanceServer; tests/python/test_protocol_vectors.py checks the file
is what this script writes. Rebuild with `.venv/bin/python tests/vectors/make_protocol_frames.py`
after a deliberate protocol change (and say why in the commit).
"""

import base64
import hashlib
import json
import random
import struct
import zlib
from pathlib import Path

PATH = Path(__file__).with_name("protocol_frames.json")
CHUNK_BYTES = 128
BINARY_CHUNK_BYTES = 1024
PROTOCOL_VERSION = "2"
UNLOCK_CODE = "lps"
VERSION = "lpsd 0.1.0"
STATUS = "state=validated,used=7,excluded=0,latency_p99_ms=4.2,uptime_s=12"
PARAMETERS = {
    "output.rate_hz": {"value": "10", "accept": ["1", "5", "10", "20"]},
    "output.talker": {"value": "GN", "accept": ["GN", "GP"]},
}
BEACON_LINE = "  - {{id: {i}, name: B{i}, enu_m: [{e}.0, {n}.0, 2.5]}}\n"
MAP_FILE = (
    b"# beacon map uploaded by the protocol vectors\n"
    b"origin: {lat_deg: 45.0, lon_deg: 7.5, h_m: 250.0}\n"
    b"beacons:\n"
    + "".join(BEACON_LINE.format(i=i, e=100 * (i % 4), n=100 * (i // 4)) for i in range(8)).encode()
)


def checksum(body: str) -> str:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"{x:02X}"


def frame(body: str) -> str:
    return f"${body}*{checksum(body)}\r\n"


def request(*fields: str) -> str:
    return frame(",".join(("PLPSC", *fields)))


def ack(command: str, *fields: str) -> str:
    return frame(",".join(("PLPSA", command, "ACK", *fields)))


def nak(command: str, code: int, name: str, *detail: str) -> str:
    return frame(",".join(("PLPSA", command, "NAK", str(code), name, *detail)))


def chunks(data: bytes) -> list[bytes]:
    return [data[i : i + CHUNK_BYTES] for i in range(0, len(data), CHUNK_BYTES)]


def chunk_request(seq: int, payload: bytes, crc: int | None = None) -> str:
    crc = zlib.crc32(payload) if crc is None else crc
    return request("CHUNK", str(seq), base64.b64encode(payload).decode(), f"{crc:08X}")


def cobs(block: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: no 0x00 left in the output."""
    out = bytearray()
    group = bytearray()
    for b in block:
        if b == 0:
            out += bytes([len(group) + 1]) + group
            group.clear()
            continue
        group.append(b)
        if len(group) == 254:
            out += b"\xff" + group
            group.clear()
    out += bytes([len(group) + 1]) + group
    return bytes(out)


def binary_frame(seq: int, payload: bytes, damage: bool = False, kind: bytes = b"C") -> bytes:
    block = kind + struct.pack("<I", seq) + payload
    block += struct.pack("<I", zlib.crc32(block))
    if damage:  # one bit flipped on the line, after the CRC was computed
        block = block[:9] + bytes([block[9] ^ 0x10]) + block[10:]
    return b"\0\xa5" + cobs(block) + b"\0"


def build_binary() -> dict:
    """An upload in binary chunk frames, with the ways a frame goes wrong on a line."""
    rng = random.Random(7)
    content = bytes(rng.randrange(256) for _ in range(2 * BINARY_CHUNK_BYTES + 452))
    content = content[:100] + bytes(300) + content[400:]  # a run of zeros: COBS at work
    parts = [content[i : i + BINARY_CHUNK_BYTES] for i in range(0, len(content), 1024)]
    sha = hashlib.sha256(content).hexdigest()
    size = str(len(content))
    ex = []

    def step(name, send: bytes, expect):
        ex.append({"name": name, "send_hex": send.hex(), "expect": expect})

    b = BINARY_CHUNK_BYTES
    step("frame while locked", binary_frame(0, parts[0]), [nak("CHUNK", 5, "LOCKED")])
    step("unlock", request("UNLOCK", UNLOCK_CODE).encode(), [ack("UNLOCK", "300")])
    step("frame without an upload", binary_frame(0, parts[0]), [nak("CHUNK", 9, "NO_UPLOAD")])
    begin = request("BEGIN", "calibration", size, sha).encode()
    step("begin offers binary chunks", begin, [ack("BEGIN", "0", str(CHUNK_BYTES), str(b))])
    step(
        "short chunk that is not the last",
        binary_frame(0, parts[0][:100]),
        [nak("CHUNK", 13, "SIZE", "0")],
    )
    step("frame 0", binary_frame(0, parts[0]), [ack("CHUNK", "0")])
    step("frame ahead", binary_frame(2, parts[2]), [nak("CHUNK", 11, "SEQUENCE", "1")])
    step("damaged frame", binary_frame(1, parts[1], damage=True), [nak("ERR", 1, "CHECKSUM")])
    cut = binary_frame(1, parts[1])[:-400]
    step(
        "frame cut short: the next frame's opening 0x00 ends it, and the next frame counts",
        cut + binary_frame(1, parts[1]),
        # the cut frame's last COBS group runs past its end
        [nak("ERR", 2, "MALFORMED"), ack("CHUNK", "1")],
    )
    step("frame 1 again: acknowledged, not written", binary_frame(1, parts[1]), [ack("CHUNK", "1")])
    step(
        "a text chunk in a binary upload",
        chunk_request(2, parts[2][:CHUNK_BYTES]).encode(),
        [nak("CHUNK", 2, "MALFORMED", "binary")],
    )
    step(
        "unknown frame type",
        binary_frame(2, parts[2], kind=b"X"),
        [nak("ERR", 4, "UNKNOWN_COMMAND")],
    )
    step("not COBS", b"\0\xa5\x09abc\0", [nak("ERR", 2, "MALFORMED")])
    step(
        "a stray 0x00 (a line break) does not open a frame",
        b"\0" + request("VERSION").encode(),
        [ack("VERSION", VERSION, PROTOCOL_VERSION)],
    )
    step(
        "a frame longer than any: refused at its 1039th byte, then sentences again",
        b"\0\xa5" + b"\x01" * 2000 + request("VERSION").encode(),
        [nak("ERR", 3, "TOO_LONG"), ack("VERSION", VERSION, PROTOCOL_VERSION)],
    )
    step(
        "frame 2 and a request right behind it",
        binary_frame(2, parts[2]) + request("VERSION").encode(),
        [ack("CHUNK", "2"), ack("VERSION", VERSION, PROTOCOL_VERSION)],
    )
    step("repeated frame", binary_frame(1, parts[1]), [ack("CHUNK", "1")])
    step("resume", begin, [ack("BEGIN", "3", str(CHUNK_BYTES), str(b))])
    step("commit", request("COMMIT").encode(), [ack("COMMIT", "calibration", size)])
    return {
        "kind": "calibration",
        "size": len(content),
        "sha256": sha,
        "content_base64": base64.b64encode(content).decode(),
        "chunk_bytes": b,
        "exchanges": ex,
    }


def build() -> dict:
    sha = hashlib.sha256(MAP_FILE).hexdigest()
    parts = chunks(MAP_FILE)
    assert len(parts) == 4
    size = str(len(MAP_FILE))
    ex = []

    def step(name, send, expect, t_s=None):
        # t_s: the receive time in seconds; a step without one happens when the last one did.
        t_s = ex[-1]["t_s"] if t_s is None and ex else (t_s or 0.0)
        ex.append({"name": name, "t_s": t_s, "send": send, "expect": expect})

    step("version", request("VERSION"), ack("VERSION", VERSION, PROTOCOL_VERSION))
    step("status", request("STATUS"), ack("STATUS", STATUS))
    step("get", request("GET", "output.rate_hz"), ack("GET", "output.rate_hz", "10"))
    step("get unknown", request("GET", "no.such"), nak("GET", 7, "UNKNOWN_PARAM", "no.such"))
    step("set needs unlock", request("SET", "output.rate_hz", "20"), nak("SET", 5, "LOCKED"))
    step("begin needs unlock", request("BEGIN", "map", size, sha), nak("BEGIN", 5, "LOCKED"))
    step("wrong unlock code", request("UNLOCK", "guess"), nak("UNLOCK", 6, "BAD_CODE"))
    step("unlock", request("UNLOCK", UNLOCK_CODE), ack("UNLOCK", "300"), 1.0)
    step("set", request("SET", "output.rate_hz", "20"), ack("SET", "output.rate_hz", "20"))
    step("get after set", request("GET", "output.rate_hz"), ack("GET", "output.rate_hz", "20"))
    step(
        "set refused",
        request("SET", "output.rate_hz", "fast"),
        nak("SET", 8, "BAD_VALUE", "output.rate_hz"),
    )
    step("begin bad kind", request("BEGIN", "kernel", size, sha), nak("BEGIN", 16, "BAD_KIND"))
    step("begin bad sha", request("BEGIN", "map", size, "12ab"), nak("BEGIN", 2, "MALFORMED"))
    step("chunk before begin", chunk_request(0, parts[0]), nak("CHUNK", 9, "NO_UPLOAD"))
    step(
        "begin",
        request("BEGIN", "map", size, sha),
        ack("BEGIN", "0", str(CHUNK_BYTES), str(BINARY_CHUNK_BYTES)),
        2.0,
    )
    step("chunk 0", chunk_request(0, parts[0]), ack("CHUNK", "0"))
    step("chunk out of order", chunk_request(2, parts[2]), nak("CHUNK", 11, "SEQUENCE", "1"))
    step(
        "chunk wrong crc",
        chunk_request(1, parts[1], zlib.crc32(parts[1]) ^ 1),
        nak("CHUNK", 12, "CHUNK_CRC", "1"),
    )
    step("chunk 1", chunk_request(1, parts[1]), ack("CHUNK", "1"))
    step(
        "begin other file while busy",
        request("BEGIN", "config", "10", sha),
        nak("BEGIN", 10, "BUSY", "map"),
    )
    step(
        "resume: same begin",
        request("BEGIN", "map", size, sha),
        ack("BEGIN", "2", "128", "1024"),
        60.0,
    )
    step(
        "repeated chunk is acknowledged, not written", chunk_request(1, parts[1]), ack("CHUNK", "1")
    )
    step("commit too early", request("COMMIT"), nak("COMMIT", 13, "SIZE", "256"))
    step("chunk 2", chunk_request(2, parts[2]), ack("CHUNK", "2"))
    step("chunk 3", chunk_request(3, parts[3]), ack("CHUNK", "3"))
    step("commit", request("COMMIT"), ack("COMMIT", "map", size))
    step("commit again", request("COMMIT"), nak("COMMIT", 9, "NO_UPLOAD"))
    wrong = hashlib.sha256(b"something else").hexdigest()
    step(
        "begin with a wrong sha",
        request("BEGIN", "map", size, wrong),
        ack("BEGIN", "0", "128", "1024"),
    )
    for i, p in enumerate(parts):
        step(f"wrong-sha chunk {i}", chunk_request(i, p), ack("CHUNK", str(i)))
    step("commit refuses the wrong sha", request("COMMIT"), nak("COMMIT", 14, "SHA256"))
    step(
        "begin to abort",
        request("BEGIN", "calibration", "5", sha),
        ack("BEGIN", "0", "128", "1024"),
    )
    step("abort", request("ABORT"), ack("ABORT", "ABORTED"))
    step("abort when idle", request("ABORT"), ack("ABORT", "IDLE"))
    step(
        "rollback without previous",
        request("ROLLBACK", "config"),
        nak("ROLLBACK", 17, "NO_PREVIOUS", "config"),
    )
    step("lock", request("LOCK"), ack("LOCK"))
    step("locked again", request("ROLLBACK", "map"), nak("ROLLBACK", 5, "LOCKED"))
    step("unlock expires", request("UNLOCK", UNLOCK_CODE), ack("UNLOCK", "300"), 100.0)
    step("expired", request("SET", "output.talker", "GP"), nak("SET", 5, "LOCKED"), 401.0)
    step("unknown command", request("REBOOT"), nak("REBOOT", 4, "UNKNOWN_COMMAND"))
    step("extra field", request("VERSION", "x"), nak("VERSION", 2, "MALFORMED"))

    good = request("VERSION")
    bad_input = [
        {
            "name": "wrong checksum",
            "send": "$PLPSC,VERSION*00\r\n",
            "expect": [nak("ERR", 1, "CHECKSUM")],
        },
        {
            "name": "lowercase checksum is accepted",
            "send": good.lower().replace("plpsc", "PLPSC").replace("version", "VERSION"),
            "expect": [ack("VERSION", VERSION, PROTOCOL_VERSION)],
        },
        {
            "name": "no checksum",
            "send": "$PLPSC,VERSION\r\n",
            "expect": [nak("ERR", 2, "MALFORMED")],
        },
        {
            "name": "oversize line",
            "send": "$PLPSC,SET,x," + "A" * 300 + "*00\r\n",
            "expect": [nak("ERR", 3, "TOO_LONG")],
        },
        {
            "name": "binary garbage, then a request",
            "send_hex": (bytes(range(256)) + b"\xff\x00$$\x01" + good.encode()).hex(),
            "expect": [ack("VERSION", VERSION, PROTOCOL_VERSION)],
        },
        {
            "name": "a cut-short request, then a request",
            "send": "$PLPSC,STAT" + good,
            "expect": [ack("VERSION", VERSION, PROTOCOL_VERSION)],
        },
        {
            "name": "NMEA traffic is ignored",
            "send": frame("GNGGA,115305.12,,,,,0,00,,,M,,M,,"),
            "expect": [],
        },
        {
            "name": "CR without LF",
            "send": "$PLPSC,VERSION*" + checksum("PLPSC,VERSION") + "\rX\n",
            "expect": [nak("ERR", 2, "MALFORMED")],
        },
        {
            "name": "LF alone ends a line",
            "send": good.replace("\r\n", "\n"),
            "expect": [ack("VERSION", VERSION, PROTOCOL_VERSION)],
        },
        {
            "name": "too many fields",
            "send": request("GET", "a", "b", "c", "d", "e", "f", "g"),
            "expect": [nak("ERR", 2, "MALFORMED")],
        },
    ]
    return {
        "comment": "written by tests/vectors/make_protocol_frames.py; docs/protocol.md explains it",
        "unlock_code": UNLOCK_CODE,
        "unlock_timeout_s": 300,
        "chunk_bytes": CHUNK_BYTES,
        "backend": {"version": VERSION, "status": STATUS, "parameters": PARAMETERS},
        "file": {
            "kind": "map",
            "size": len(MAP_FILE),
            "sha256": sha,
            "content_base64": base64.b64encode(MAP_FILE).decode(),
        },
        "exchanges": ex,
        "bad_input": bad_input,
        "binary": build_binary(),
    }


if __name__ == "__main__":
    PATH.write_text(json.dumps(build(), indent=1) + "\n")
