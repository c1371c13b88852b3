"""A Python twin of lpsd's maintenance server for host-tool tests, and a pty peer that runs it.

`FakeServer` follows docs/protocol.md "Configuration and maintenance protocol" and must pass
tests/vectors/protocol_frames.json like the C++ MaintenanceServer (test_device_protocol.py checks
it), so the host client can be tested without lpsd. `PtyPeer` serves it on a real pseudo-terminal
between NMEA epochs, as lpsd does, and can misbehave on purpose: stay silent, answer slowly,
drop replies, damage bytes, or send garbage.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import os
import random
import re
import struct
import threading
import time
import tty
import zlib
from pathlib import Path

CHUNK_BYTES = 128
BINARY_CHUNK_BYTES = 1024
FRAME_GAP_S = 0.5  # an open binary frame without a byte for this long was cut short
MAX_FRAME_ENCODED = 5 + BINARY_CHUNK_BYTES + 4 + (5 + BINARY_CHUNK_BYTES + 4) // 254 + 1
STORE_FILES = {
    "map": "beacon_map.yaml",
    "calibration": "calibration.yaml",
    "config": "lpsd.yaml",
    "firmware": "lpsd",
}
REASONS = {
    "CHECKSUM": 1,
    "MALFORMED": 2,
    "TOO_LONG": 3,
    "UNKNOWN_COMMAND": 4,
    "LOCKED": 5,
    "BAD_CODE": 6,
    "UNKNOWN_PARAM": 7,
    "BAD_VALUE": 8,
    "NO_UPLOAD": 9,
    "BUSY": 10,
    "SEQUENCE": 11,
    "CHUNK_CRC": 12,
    "SIZE": 13,
    "SHA256": 14,
    "STORE": 15,
    "BAD_KIND": 16,
    "NO_PREVIOUS": 17,
}
SHA_HEX = re.compile(r"^[0-9a-fA-F]{64}$")


def frame(body: str) -> bytes:
    x = 0
    for ch in body:
        x ^= ord(ch)
    return f"${body}*{x:02X}\r\n".encode("ascii")


class FakeServer:
    """Byte-fed: `feed(data, now_s)` returns the replies (bytes) the data asks for."""

    def __init__(
        self,
        store: Path | None = None,
        unlock_code: str = "lps",
        version: str = "lpsd 0.1.0",
        status: str = "state=validated,used=7,excluded=0,latency_p99_ms=4.2,uptime_s=12",
        parameters: dict | None = None,
        max_bytes: int = 64 << 20,
        protocol: int = 2,
    ):
        self.store = store
        self.unlock_code = unlock_code
        self.version = version
        self.status = status
        self.parameters = parameters or {
            "output.rate_hz": {"value": "10", "accept": ["1", "5", "10", "20"]},
            "output.talker": {"value": "GN", "accept": ["GN", "GP"]},
        }
        self.max_bytes = max_bytes
        # 1: an lpsd from before binary chunk frames (BEGIN offers none, 0x00 is line noise).
        self.protocol = protocol
        self._frame: bytearray | None = None  # a binary chunk frame being received
        self._frame_last_s = 0.0
        self._after_zero = False  # the last byte was a 0x00 outside a frame
        self.unlocked_at: float | None = None
        self.upload: dict | None = None
        self.files: dict[str, bytes] = {}  # without a store directory
        self.previous: dict[str, bytes] = {}
        self._line: bytearray | None = None
        self._too_long = False

    # -- framing
    def feed(self, data: bytes, now_s: float = 0.0) -> list[bytes]:
        out = []
        if self._frame is not None and now_s - self._frame_last_s > FRAME_GAP_S:
            self._frame = None  # cut short: what comes now starts afresh
        self._frame_last_s = now_s
        for byte in data:
            if self._frame is not None:
                if byte != 0 and len(self._frame) < MAX_FRAME_ENCODED:
                    self._frame.append(byte)
                    continue
                if byte != 0:  # longer than any frame: back to sentences at once
                    reply = self._frame_done(bytes(self._frame) + b"\x01", now_s)
                    self._frame = None
                    if reply:
                        out.append(reply)
                    continue
                reply = self._frame_done(bytes(self._frame), now_s)
                self._frame = None
                self._after_zero = True  # this 0x00 may open the next frame too
                if reply:
                    out.append(reply)
                continue
            if self._after_zero:
                self._after_zero = False
                if byte == 0xA5:  # 0x00 0xA5 opens a binary frame
                    self._frame = bytearray()
                    continue
            if byte == 0 and self.protocol >= 2:
                self._after_zero, self._line = True, None
                continue
            if byte == 0x24:  # '$' always starts a new sentence
                self._line, self._too_long = bytearray(b"$"), False
                continue
            if self._line is None:
                continue
            if byte == 0x0A:
                reply = self._line_done(bytes(self._line), now_s)
                self._line = None
                if reply:
                    out.append(reply)
                continue
            if len(self._line) >= 255:
                self._too_long = True
                continue
            self._line.append(byte)
        return out

    def _line_done(self, line: bytes, now_s: float) -> bytes | None:
        ours = line.startswith(b"$PLPSC")
        if self._too_long:
            return self._nak("ERR", "TOO_LONG") if ours else None
        if line.endswith(b"\r"):
            line = line[:-1]
        text = line[1:]
        star = text.rfind(b"*")
        if any(b < 0x20 or b > 0x7E for b in text) or star < 0 or len(text) - star != 3:
            return self._nak("ERR", "MALFORMED") if ours else None
        body = text[:star]
        try:
            given = int(text[star + 1 :], 16)
        except ValueError:
            return self._nak("ERR", "MALFORMED") if ours else None
        x = 0
        for b in body:
            x ^= b
        if x != given:
            return self._nak("ERR", "CHECKSUM") if ours else None
        if not ours:
            return None
        return self.handle(body.decode("ascii"), now_s)

    def _frame_done(self, encoded: bytes, now_s: float) -> bytes | None:
        def refuse(reason: str) -> bytes | None:  # noise unless an upload is going on
            return self._nak("ERR", reason) if self.upload else None

        if len(encoded) > MAX_FRAME_ENCODED:
            return refuse("TOO_LONG")
        block = cobs_decode(encoded)
        if block is None:
            return refuse("MALFORMED")
        if len(block) < 10:
            return refuse("MALFORMED")
        if zlib.crc32(block[:-4]) != struct.unpack("<I", block[-4:])[0]:
            return refuse("CHECKSUM")
        if block[0:1] != b"C":
            return refuse("UNKNOWN_COMMAND")
        if not self._unlocked(now_s):
            return self._nak("CHUNK", "LOCKED")
        if not self.upload:
            return self._nak("CHUNK", "NO_UPLOAD")
        seq = struct.unpack("<I", block[1:5])[0]
        reply = self._accept(seq, block[5:-4], "binary")
        if b",ACK" in reply:
            self.unlocked_at = now_s
        return reply

    # -- replies
    def _ack(self, command: str, *fields: str) -> bytes:
        return frame(",".join(("PLPSA", command, "ACK", *fields)))

    def _nak(self, command: str, reason: str, detail: str = "") -> bytes:
        fields = ["PLPSA", command, "NAK", str(REASONS[reason]), reason]
        return frame(",".join(fields + ([detail] if detail else [])))

    def _unlocked(self, now_s: float) -> bool:
        return self.unlocked_at is not None and now_s - self.unlocked_at <= 300.0

    def handle(self, body: str, now_s: float) -> bytes:
        f = body.split(",")
        if f[0] != "PLPSC" or len(f) < 2:
            return self._nak("ERR", "MALFORMED")
        if len(f) > 8:
            return self._nak("ERR", "MALFORMED")
        cmd, args = f[1], f[2:]
        arity = {
            "VERSION": 0,
            "STATUS": 0,
            "GET": 1,
            "SET": 2,
            "UNLOCK": 1,
            "LOCK": 0,
            "BEGIN": 3,
            "CHUNK": 3,
            "COMMIT": 0,
            "ABORT": 0,
            "ROLLBACK": 1,
        }
        if cmd not in arity:
            return self._nak(cmd, "UNKNOWN_COMMAND")
        if len(args) != arity[cmd]:
            return self._nak(cmd, "MALFORMED")
        if cmd == "VERSION":
            return self._ack(cmd, self.version, str(self.protocol))
        if cmd == "STATUS":
            return self._ack(cmd, self.status)
        if cmd == "GET":
            p = self.parameters.get(args[0])
            return (
                self._ack(cmd, args[0], p["value"])
                if p
                else self._nak(cmd, "UNKNOWN_PARAM", args[0])
            )
        if cmd == "UNLOCK":
            if not self.unlock_code or args[0] != self.unlock_code:
                self.unlocked_at = None
                return self._nak(cmd, "BAD_CODE")
            self.unlocked_at = now_s
            return self._ack(cmd, "300")
        if cmd == "LOCK":
            self.unlocked_at = None
            return self._ack(cmd)
        if cmd == "ABORT":
            was = self.upload is not None
            self.upload = None
            return self._ack(cmd, "ABORTED" if was else "IDLE")
        if not self._unlocked(now_s):
            return self._nak(cmd, "LOCKED")
        reply = getattr(self, f"_{cmd.lower()}")(args, now_s)
        if b",ACK" in reply:
            self.unlocked_at = now_s
        return reply

    def _set(self, args, now_s):
        p = self.parameters.get(args[0])
        if not p:
            return self._nak("SET", "UNKNOWN_PARAM", args[0])
        if args[1] not in p["accept"]:
            return self._nak("SET", "BAD_VALUE", args[0])
        p["value"] = args[1]
        return self._ack("SET", args[0], args[1])

    def _begin(self, args, now_s):
        kind, size_text, sha = args
        if kind not in STORE_FILES:
            return self._nak("BEGIN", "BAD_KIND")
        if not size_text.isdigit() or not SHA_HEX.match(sha):
            return self._nak("BEGIN", "MALFORMED")
        size = int(size_text)
        if self.upload:
            u = self.upload
            if (u["kind"], u["size"], u["sha"]) == (kind, size, sha.lower()):
                return self._ack("BEGIN", str(u["next"]), *self._chunk_sizes())
            return self._nak("BEGIN", "BUSY", u["kind"])
        if size == 0 or size > self.max_bytes:
            return self._nak("BEGIN", "SIZE")
        self.upload = {
            "kind": kind,
            "size": size,
            "sha": sha.lower(),
            "next": 0,
            "data": bytearray(),
            "framing": None,
        }
        return self._ack("BEGIN", "0", *self._chunk_sizes())

    def _chunk_sizes(self) -> tuple[str, ...]:
        if self.protocol >= 2:
            return str(CHUNK_BYTES), str(BINARY_CHUNK_BYTES)
        return (str(CHUNK_BYTES),)

    def _chunk(self, args, now_s):
        u = self.upload
        if not u:
            return self._nak("CHUNK", "NO_UPLOAD")
        if not args[0].isdigit():
            return self._nak("CHUNK", "MALFORMED")
        seq = int(args[0])
        if seq != u["next"]:
            return self._accept(seq, b"", "text")
        try:
            payload = base64.b64decode(args[1], validate=True)
            crc = int(args[2], 16)
        except (binascii.Error, ValueError):
            return self._nak("CHUNK", "MALFORMED")
        if not payload or len(payload) > CHUNK_BYTES:
            return self._nak("CHUNK", "MALFORMED")
        if zlib.crc32(payload) != crc:
            return self._nak("CHUNK", "CHUNK_CRC", str(u["next"]))
        return self._accept(seq, payload, "text")

    def _accept(self, seq: int, payload: bytes, framing: str) -> bytes:
        u = self.upload
        if u["framing"] not in (None, framing):
            return self._nak("CHUNK", "MALFORMED", u["framing"])
        if seq < u["next"]:
            return self._ack("CHUNK", str(seq))
        if seq > u["next"]:
            return self._nak("CHUNK", "SEQUENCE", str(u["next"]))
        full = CHUNK_BYTES if framing == "text" else BINARY_CHUNK_BYTES
        if len(u["data"]) + len(payload) > u["size"]:
            return self._nak("CHUNK", "SIZE")
        if len(payload) != full and len(u["data"]) + len(payload) != u["size"]:
            return self._nak("CHUNK", "SIZE", str(len(u["data"])))
        u["framing"] = framing
        u["data"] += payload
        u["next"] += 1
        return self._ack("CHUNK", str(seq))

    def _commit(self, args, now_s):
        u = self.upload
        if not u:
            return self._nak("COMMIT", "NO_UPLOAD")
        if len(u["data"]) < u["size"]:
            return self._nak("COMMIT", "SIZE", str(len(u["data"])))
        self.upload = None
        if hashlib.sha256(u["data"]).hexdigest() != u["sha"]:
            return self._nak("COMMIT", "SHA256")
        self._store(u["kind"], bytes(u["data"]))
        return self._ack("COMMIT", u["kind"], str(u["size"]))

    def _rollback(self, args, now_s):
        kind = args[0]
        if kind not in STORE_FILES:
            return self._nak("ROLLBACK", "BAD_KIND")
        if self.store:
            current, prev = (
                self.store / STORE_FILES[kind],
                self.store / (STORE_FILES[kind] + ".prev"),
            )
            if not prev.exists():
                return self._nak("ROLLBACK", "NO_PREVIOUS", kind)
            old = prev.read_bytes()
            if current.exists():
                os.replace(current, prev)
            current.write_bytes(old)
        else:
            if kind not in self.previous:
                return self._nak("ROLLBACK", "NO_PREVIOUS", kind)
            self.files[kind], self.previous[kind] = self.previous[kind], self.files.get(kind, b"")
        return self._ack("ROLLBACK", kind)

    def _store(self, kind: str, data: bytes) -> None:
        if not self.store:
            if kind in self.files:
                self.previous[kind] = self.files[kind]
            self.files[kind] = data
            return
        current = self.store / STORE_FILES[kind]
        staging = self.store / (STORE_FILES[kind] + ".staging")
        staging.write_bytes(data)
        if current.exists():
            prev = self.store / (STORE_FILES[kind] + ".prev")
            prev.unlink(missing_ok=True)
            os.link(current, prev)
        os.replace(staging, current)


def cobs_decode(data: bytes) -> bytes | None:
    """Consistent Overhead Byte Stuffing, decoded; None when `data` is not a valid block."""
    out = bytearray()
    i = 0
    while i < len(data):
        code = data[i]
        i += 1
        if code == 0 or i + code - 1 > len(data):
            return None
        out += data[i : i + code - 1]
        i += code - 1
        if code != 0xFF and i < len(data):
            out.append(0)
    return bytes(out) if 0 not in data else None


def nmea_epoch(t_s: float) -> bytes:
    """A GGA and a PLPS sentence, as lpsd writes them between its replies."""
    tod = t_s % 86400.0
    hh, rem = divmod(tod, 3600.0)
    mm, ss = divmod(rem, 60.0)
    t = f"{int(hh):02d}{int(mm):02d}{ss:05.2f}"
    gga = f"GNGGA,{t},4459.973977,N,00730.095421,E,4,07,1.1,251.20,M,0.00,M,0.0,"
    plps = f"PLPS,{t},125.400,-48.200,1.200,1.50,-0.80,30.00,0.011,0.008,0.05,7,1,V,0.12"
    return frame(gga) + frame(plps)


class PtyPeer:
    """Serves a FakeServer on a pty; `path` is what the client opens with serial_for_url.

    mode: "normal"; "silent" (reads, never answers); "slow" (answers after `delay_s`);
    "garbage" (sends random bytes between everything); "drop" (loses `drop_rate` of replies).
    """

    def __init__(
        self,
        server: FakeServer | None = None,
        mode: str = "normal",
        epoch_s: float = 0.1,
        delay_s: float = 0.0,
        drop_rate: float = 0.0,
        seed: int = 1,
    ):
        self.server = server or FakeServer()
        self.mode = mode
        self.epoch_s = epoch_s
        self.delay_s = delay_s
        self.drop_rate = drop_rate
        self.rng = random.Random(seed)
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.path = os.ttyname(slave)
        self._slave = slave  # kept open so the pty survives the client closing it
        self.received = bytearray()
        self.sent = bytearray()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _send(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self.master, view)
            except BlockingIOError:
                time.sleep(0.001)
                continue
            except OSError:
                return
            self.sent += view[:n]
            view = view[n:]

    def _run(self) -> None:
        import select

        t0 = time.monotonic()
        next_epoch = t0
        while not self._stop.is_set():
            r, _, _ = select.select([self.master], [], [], 0.01)
            now = time.monotonic()
            if r:
                try:
                    data = os.read(self.master, 65536)
                except OSError:
                    data = b""
                self.received += data
                if self.mode != "silent":
                    replies = self.server.feed(data, now - t0)
                    for reply in replies:
                        if self.mode == "drop" and self.rng.random() < self.drop_rate:
                            continue
                        if self.mode == "slow":
                            time.sleep(self.delay_s)
                        if self.mode == "garbage":
                            self._send(bytes(self.rng.randrange(256) for _ in range(20)) + b"\n")
                        self._send(reply)
            if self.epoch_s and now >= next_epoch:
                self._send(nmea_epoch(time.time()))
                next_epoch += self.epoch_s

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> PtyPeer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
