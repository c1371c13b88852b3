"""lpsd's configuration and maintenance protocol from the host ($PLPSC requests, $PLPSA replies).

Library first: every function takes an open pyserial-like object (`write(bytes)`, `read(n)`,
a settable `timeout`, optionally `in_waiting`), e.g. `open_port(url)` = `serial_for_url`, so a
device path, a pty, `loop://` or `socket://` all work. The protocol is docs/protocol.md,
"Configuration and maintenance protocol"; the frames are tests/vectors/protocol_frames.json.

The port also carries lpsd's NMEA output: reading skips every line that is not a `$PLPSA` reply
(NMEA, garbage, cut-off lines), so requests work on a live stream. Each request is retried on
silence or a damaged frame; a NAK raises `DeviceNak` (an `LpsError` with the code, reason and
detail) carrying a hint. Uploads send binary chunk frames (COBS, 1024 bytes, 1.7 % overhead) when
the device's BEGIN offers them (protocol 2) and base64 CHUNK sentences otherwise; they keep about
`window_bytes` in flight (replies come in order, one per request), go back to the chunk the device
expects after a refusal, and resynchronise with a repeated BEGIN (the protocol's resume) after
silence or a reconnect.
"""

from __future__ import annotations

import base64
import hashlib
import struct
import time
import weakref
import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from lps.errors import LpsError

KINDS = ("map", "calibration", "config", "firmware")
STORE_FILES = {
    "map": "beacon_map.yaml",
    "calibration": "calibration.yaml",
    "config": "lpsd.yaml",
    "firmware": "lpsd",
}
MAX_CHUNK_BYTES = 128
MAX_BINARY_CHUNK_BYTES = 1024
MAX_LINE_BYTES = 256
DEFAULT_TIMEOUT_S = 2.0
DEFAULT_RETRIES = 3
# Bytes in flight: below a UART driver's 4 kB receive buffer, and at 921600 baud 37 ms of line
# time, which covers the unit's reply latency (it serves the link between frames).
DEFAULT_WINDOW_BYTES = 3400
DEFAULT_UNLOCK_CODE = "lps"
_FORBIDDEN = set(",*$!\\^~")
_POLL_S = 0.05
_ERR_GRACE_S = 0.3  # how long our own reply may trail an ERR meant for an earlier line

# Reasons (docs/protocol.md table) and what the user can do about each.
REASONS = {
    1: "CHECKSUM",
    2: "MALFORMED",
    3: "TOO_LONG",
    4: "UNKNOWN_COMMAND",
    5: "LOCKED",
    6: "BAD_CODE",
    7: "UNKNOWN_PARAM",
    8: "BAD_VALUE",
    9: "NO_UPLOAD",
    10: "BUSY",
    11: "SEQUENCE",
    12: "CHUNK_CRC",
    13: "SIZE",
    14: "SHA256",
    15: "STORE",
    16: "BAD_KIND",
    17: "NO_PREVIOUS",
}
_HINTS = {
    "CHECKSUM": "the request was damaged on the line: check cabling, baud rate and noise",
    "MALFORMED": "this lpsd may speak another protocol version: compare `lps status` VERSION",
    "TOO_LONG": "a request line exceeded 256 bytes: shorten the value",
    "UNKNOWN_COMMAND": "this lpsd does not know the request: is its firmware older?",
    "LOCKED": "writes need UNLOCK first (--unlock-code, default 'lps'); an unlock lasts 5 min",
    "BAD_CODE": "the unit's maintenance.unlock_code differs from the code given (--unlock-code)",
    "UNKNOWN_PARAM": "check the name: `lps config show` lists the parameters this unit has",
    "BAD_VALUE": "the unit refused the value and nothing changed: check its range or spelling",
    "NO_UPLOAD": "the device has no upload in progress (lpsd restarted?): flash the file again",
    "BUSY": "another upload is in progress on the unit: `lps flash --abort` drops it",
    "SEQUENCE": "the device expects another chunk (handled by upload)",
    "CHUNK_CRC": "a chunk was damaged on the line (handled by upload)",
    "SIZE": "the file is empty, larger than the unit accepts, or was committed incomplete",
    "SHA256": "the file arrived corrupted and was dropped; nothing changed: flash it again",
    "STORE": "the unit's file system failed (full? read-only?); nothing changed",
    "BAD_KIND": f"the kind must be one of {', '.join(KINDS)}",
    "NO_PREVIOUS": "there is no previous version of that file on the unit to roll back to",
}


class DeviceNak(LpsError):
    """The device refused a request: `code`, `reason` (e.g. LOCKED) and `detail` as sent."""

    def __init__(self, command: str, code: int, reason: str, detail: str = ""):
        text = f"lpsd refused {command}: {reason} (code {code})" + (f": {detail}" if detail else "")
        super().__init__(text, _HINTS.get(reason, "see docs/protocol.md for the reason codes"))
        self.command = command
        self.code = code
        self.reason = reason
        self.detail = detail


class LinkLost(LpsError):
    """The port failed under us (unplugged, pty closed): reopen it and try again."""


@dataclass(frozen=True)
class Reply:
    command: str
    fields: tuple[str, ...]  # after ACK


# ---------------------------------------------------------------------------------------------
# Framing (pure)


def checksum(body: bytes | str) -> int:
    data = body.encode("latin-1") if isinstance(body, str) else body
    x = 0
    for byte in data:
        x ^= byte
    return x


def check_field(value: str, what: str = "value") -> str:
    """A field as the protocol carries it: printable ASCII without , * $ ! \\ ^ ~."""
    bad = [ch for ch in value if not (" " <= ch <= "~") or ch in _FORBIDDEN]
    if bad:
        raise LpsError(
            f"{what} {value!r} contains {bad[0]!r}, which a protocol field cannot carry",
            "fields are printable ASCII without , * $ ! \\ ^ ~",
        )
    return value


def encode_request(*fields: object) -> bytes:
    """`$PLPSC,<fields>*HH\\r\\n` with the XOR checksum in uppercase hex."""
    body = ",".join(["PLPSC", *(str(f) for f in fields)])
    line = f"${body}*{checksum(body):02X}\r\n".encode("ascii")
    if len(line) > MAX_LINE_BYTES:
        raise LpsError(f"request {fields[0]} is {len(line)} bytes", "the limit is 256 bytes")
    return line


def parse_sentence(line: bytes) -> list[str] | None:
    """The fields of one NMEA-style line (address first), or None unless it is well formed.

    Bytes before the last '$' are dropped (a '$' always starts a new sentence); the checksum
    must be present and right; every byte must be printable ASCII.
    """
    start = line.rfind(b"$")
    if start < 0:
        return None
    text = line[start + 1 :].rstrip(b"\r\n")
    star = text.rfind(b"*")
    if star < 0 or len(text) - star != 3 or any(b < 0x20 or b > 0x7E for b in text):
        return None
    try:
        if int(text[star + 1 :], 16) != checksum(text[:star]):
            return None
    except ValueError:
        return None
    return text[:star].decode("ascii").split(",")


# ---------------------------------------------------------------------------------------------
# Reading lines with a deadline, remembering partial lines between calls

_pending: weakref.WeakKeyDictionary[Any, bytearray] = weakref.WeakKeyDictionary()


@dataclass
class LineStats:
    """What the line carried while waiting for a reply, for the error message."""

    bytes: int = 0
    sentences: int = 0  # well-formed lines that were not our reply (NMEA)
    bad: int = 0  # lines that were not well formed

    def describe(self) -> str:
        if not self.bytes:
            return "nothing at all was received"
        return (
            f"received {self.bytes} bytes: {self.sentences} other sentence(s), "
            f"{self.bad} unreadable line(s)"
        )


def _buffer(dev: Any) -> bytearray:
    try:
        return _pending.setdefault(dev, bytearray())
    except TypeError:  # not weak-referenceable: keep it on the object
        buf = getattr(dev, "_lps_pending", None)
        if buf is None:
            buf = bytearray()
            dev._lps_pending = buf
        return buf


def forget_pending(dev: Any) -> None:
    """Drops any partial line kept for `dev` (after a reconnect, the old bytes mean nothing)."""
    _buffer(dev).clear()


def _write(dev: Any, data: bytes) -> None:
    try:
        dev.write(data)
    except OSError as err:  # serial.SerialException is an OSError
        raise LinkLost(f"writing to the port failed: {err}", "is the device still there?") from err


def read_line(dev: Any, deadline: float, stats: LineStats | None = None) -> bytes | None:
    """The next line ending in LF, or None when `deadline` (time.monotonic) passes first."""
    buf = _buffer(dev)
    while True:
        end = buf.find(b"\n")
        if end >= 0:
            line = bytes(buf[: end + 1])
            del buf[: end + 1]
            return line
        if len(buf) > 4 * MAX_LINE_BYTES:  # no LF for this long: garbage; keep a last '$...'
            start = buf.rfind(b"$")
            del buf[: start if start > 0 else len(buf)]
            if stats:
                stats.bad += 1
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return None
        try:
            if dev.timeout != _POLL_S:
                dev.timeout = _POLL_S
            waiting = getattr(dev, "in_waiting", 0)
            data = dev.read(waiting or 1)
        except OSError as err:
            raise LinkLost(
                f"reading from the port failed: {err}", "is the device still there?"
            ) from err
        if data:
            buf += data
            if stats:
                stats.bytes += len(data)


def _read_reply(dev: Any, commands: tuple[str, ...], deadline: float, stats: LineStats):
    """The next $PLPSA reply to one of `commands` (or ERR) as its fields, or None on timeout."""
    while True:
        line = read_line(dev, deadline, stats)
        if line is None:
            return None
        fields = parse_sentence(line)
        if fields is None:
            if line.strip():
                stats.bad += 1
            continue
        if fields[0] != "PLPSA" or len(fields) < 3:
            stats.sentences += 1
            continue
        if fields[1] in commands or fields[1] == "ERR":
            return fields
        stats.sentences += 1  # a late reply to an earlier request


def _nak(fields: list[str]) -> DeviceNak:
    try:
        code = int(fields[3])
    except (IndexError, ValueError):
        code = 0
    reason = fields[4] if len(fields) > 4 else REASONS.get(code, "?")
    return DeviceNak(fields[1], code, reason, ",".join(fields[5:]))


def _slow_error(command: str, seconds: float, tries: int, stats: LineStats) -> LpsError:
    if not stats.bytes:
        hint = "is lpsd running on that port? check the port name, the cable and that lpsd is up"
    elif stats.sentences and not stats.bad:
        hint = (
            "lpsd's NMEA arrives but no reply: is maintenance enabled in its config, or is this "
            "another NMEA source? a slow unit may need a longer --timeout"
        )
    else:
        hint = "the line carries unreadable data: check the baud rate (--baud) and the cabling"
    return LpsError(
        f"no reply to {command} within {seconds:g} s ({tries} tries); {stats.describe()}", hint
    )


def request(
    dev: Any,
    *fields: object,
    timeout: float = DEFAULT_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
) -> Reply:
    """Sends one request and returns its ACK; raises DeviceNak on a NAK, LpsError on silence.

    A request is re-sent on silence and when the device says a line arrived damaged (`ERR`):
    every request of the protocol may be repeated (a repeated chunk is acknowledged again, a
    repeated BEGIN resumes), except COMMIT, which `commit` handles. An `ERR` reply cannot say
    which line it was for (garbage on the line before our request gets one too), so after one
    we wait a little longer for our own reply before sending again.
    """
    command = str(fields[0])
    for value in fields[1:]:
        check_field(str(value))
    frame = encode_request(*fields)
    stats = LineStats()
    tries = 0
    while True:
        tries += 1
        _write(dev, frame)
        deadline = time.monotonic() + timeout
        err: DeviceNak | None = None
        while True:
            reply = _read_reply(dev, (command,), deadline, stats)
            if reply is None or reply[1] != "ERR":
                break
            err = _nak(reply)
            deadline = min(deadline, time.monotonic() + min(timeout, _ERR_GRACE_S))
        if reply is None:
            if tries > retries:
                raise err or _slow_error(command, timeout, tries, stats)
            continue
        if reply[2] == "ACK":
            return Reply(reply[1], tuple(reply[3:]))
        raise _nak(reply)


# ---------------------------------------------------------------------------------------------
# Requests


def _number(text: str) -> int | float | str:
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def version(dev: Any, **kw: Any) -> dict[str, Any]:
    """{'lpsd': 'lpsd 0.1.0', 'protocol': 1}."""
    reply = request(dev, "VERSION", **kw)
    out: dict[str, Any] = {"lpsd": reply.fields[0] if reply.fields else ""}
    if len(reply.fields) > 1:
        out["protocol"] = _number(reply.fields[1])
    return out


def status(dev: Any, **kw: Any) -> dict[str, Any]:
    """The daemon's `key=value` fields; numbers as int/float, the rest (sensor=1456x1088) as str."""
    reply = request(dev, "STATUS", **kw)
    out: dict[str, Any] = {}
    for item in reply.fields:
        key, sep, value = item.partition("=")
        if sep:
            out[key] = _number(value)
    return out


def sensor_size(fields: dict[str, Any]) -> tuple[int, int] | None:
    """(width, height) from a status' `sensor=WxH`, or None."""
    return parse_size(str(fields["sensor"])) if "sensor" in fields else None


def parse_size(text: str) -> tuple[int, int] | None:
    width, sep, height = text.lower().partition("x")
    if sep and width.isdigit() and height.isdigit():
        return int(width), int(height)
    return None


def get(dev: Any, name: str, **kw: Any) -> str:
    reply = request(dev, "GET", check_field(name, "parameter name"), **kw)
    return reply.fields[1] if len(reply.fields) > 1 else ""


def unlock(dev: Any, code: str = DEFAULT_UNLOCK_CODE, **kw: Any) -> float:
    """Allows writes; returns how long the unlock lasts after the last write, in seconds."""
    reply = request(dev, "UNLOCK", check_field(code, "unlock code"), **kw)
    return float(_number(reply.fields[0])) if reply.fields else 0.0


def lock(dev: Any, **kw: Any) -> None:
    request(dev, "LOCK", **kw)


def set(dev: Any, name: str, value: object, unlock_code: str | None = None, **kw: Any) -> str:
    """Sets a parameter (unlocking first with `unlock_code` if given); returns the value applied."""
    if unlock_code is not None:
        unlock(dev, unlock_code, **kw)
    reply = request(dev, "SET", check_field(name, "parameter name"), check_field(str(value)), **kw)
    return reply.fields[1] if len(reply.fields) > 1 else ""


set_parameter = set


def abort(dev: Any, **kw: Any) -> str:
    """Drops an upload in progress: 'ABORTED', or 'IDLE' when there was none."""
    reply = request(dev, "ABORT", **kw)
    return reply.fields[0] if reply.fields else ""


def rollback(dev: Any, kind: str, **kw: Any) -> str:
    """The previous version of `kind` becomes current again."""
    _check_kind(kind)
    reply = request(dev, "ROLLBACK", kind, **kw)
    return reply.fields[0] if reply.fields else kind


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise LpsError(f"unknown file kind {kind!r}", f"one of {', '.join(KINDS)}")


# ---------------------------------------------------------------------------------------------
# Uploads


@dataclass
class UploadResult:
    kind: str
    size: int
    sha256: str
    resumed_from: int  # the chunk the first BEGIN answered (0: a fresh upload)
    chunks_sent: int  # including re-sends
    bytes_on_wire: int  # request bytes written, every re-send included


def chunk_frame(seq: int, payload: bytes) -> bytes:
    return encode_request(
        "CHUNK", seq, base64.b64encode(payload).decode(), f"{zlib.crc32(payload):08X}"
    )


def cobs_encode(block: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (Cheshire & Baker 1999): the block without any 0x00."""
    out = bytearray()
    group = bytearray()
    for b in block:
        if b == 0:
            out.append(len(group) + 1)
            out += group
            group.clear()
            continue
        group.append(b)
        if len(group) == 254:
            out.append(0xFF)
            out += group
            group.clear()
    out.append(len(group) + 1)
    out += group
    return bytes(out)


def binary_chunk_frame(seq: int, payload: bytes) -> bytes:
    """0x00 0xA5 COBS('C' seq:u32le payload crc32:u32le) 0x00 (docs/protocol.md, "Binary
    chunks")."""
    if not 0 < len(payload) <= MAX_BINARY_CHUNK_BYTES:
        raise ValueError(f"a binary chunk carries 1..{MAX_BINARY_CHUNK_BYTES} bytes")
    block = b"C" + struct.pack("<I", seq) + payload
    return b"\0\xa5" + cobs_encode(block + struct.pack("<I", zlib.crc32(block))) + b"\0"


def upload(
    dev: Any,
    kind: str,
    data: bytes,
    progress: Callable[[int, int], None] | None = None,
    window: int | None = None,
    timeout: float = DEFAULT_TIMEOUT_S,
    retries: int = DEFAULT_RETRIES,
    commit_after: bool = True,
    binary: bool = True,
    window_bytes: int = DEFAULT_WINDOW_BYTES,
) -> UploadResult:
    """Uploads `data` as `kind` and commits it; the device must be unlocked.

    Binary chunk frames are used when the device offers them and `binary` is true; `window`
    chunks (default: as many as fit in `window_bytes`, at least one) are kept in flight.

    BEGIN answers the next chunk the device expects, so calling this again with the same file
    after a dropped connection (on the reopened port) resumes where the device stopped. The file
    becomes current only at COMMIT, after the device checked its SHA-256. `progress(done, total)`
    is called with bytes acknowledged. Raises LinkLost when the port fails (reopen and call again),
    DeviceNak on a refusal, LpsError when the device stays silent.
    """
    _check_kind(kind)
    if not data:
        raise LpsError("the file is empty", "the unit refuses an empty upload")
    sha = hashlib.sha256(data).hexdigest()
    size = len(data)
    kw = {"timeout": timeout, "retries": retries}
    wire = 0

    def begin() -> tuple[int, int, int]:
        nonlocal wire
        wire += len(encode_request("BEGIN", kind, size, sha))
        reply = request(dev, "BEGIN", kind, size, sha, **kw)
        try:
            max_binary = int(reply.fields[2]) if len(reply.fields) > 2 else 0
            return int(reply.fields[0]), int(reply.fields[1]), max_binary
        except (IndexError, ValueError):
            raise LpsError(f"BEGIN answered {reply.fields!r}", "is this lpsd?") from None

    next_seq, max_chunk, max_binary = begin()
    binary = binary and max_binary > 0
    if binary:
        # The device numbers chunks of the size it offers: every chunk but the last is full.
        chunk = max_binary
        if chunk > MAX_BINARY_CHUNK_BYTES:
            raise LpsError(f"the device offers binary chunks of {chunk} bytes", "update lps")
        make_frame = binary_chunk_frame
    else:
        chunk = max_chunk
        if chunk > MAX_CHUNK_BYTES:
            raise LpsError(f"the device offers chunks of {chunk} bytes", "update lps")
        make_frame = chunk_frame
    if chunk <= 0:
        raise LpsError(f"the device offers chunks of {chunk} bytes", "is this lpsd?")
    if window is None:
        window = window_bytes // len(make_frame(0, data[:chunk]))
    total = (size + chunk - 1) // chunk
    if next_seq > total:
        raise LpsError(f"the device expects chunk {next_seq} of {total}", "abort and flash again")
    resumed_from = next_seq
    acked = next_seq  # every chunk before it is written on the device
    send_next = next_seq
    inflight: deque[int] = deque()
    stale = 0  # replies still due for chunks sent before the last go-back
    sent = 0
    stalls = 0
    stats = LineStats()
    window = max(1, window)
    if progress:
        progress(min(acked * chunk, size), size)

    def go_back(to: int) -> None:
        nonlocal send_next, stale
        stale += len(inflight)
        inflight.clear()
        send_next = to

    while acked < total:
        while send_next < total and len(inflight) + stale < window:
            frame = make_frame(send_next, data[send_next * chunk : (send_next + 1) * chunk])
            _write(dev, frame)
            wire += len(frame)
            sent += 1
            inflight.append(send_next)
            send_next += 1
        reply = _read_reply(dev, ("CHUNK",), time.monotonic() + timeout, stats)
        if reply is None:
            stalls += 1
            if stalls > retries:
                raise _slow_error("CHUNK", timeout, stalls, stats)
            # Silence: lost requests or replies. BEGIN again says where the device is.
            inflight.clear()
            stale = 0
            forget_pending(dev)
            acked = begin()[0]
            send_next = acked
            continue
        before = acked
        if stale:
            stale -= 1
            if reply[2] == "ACK":
                acked = max(acked, int(reply[3]) + 1)
            continue
        if not inflight:
            continue  # a reply to nothing we have in flight (from an earlier run)
        seq = inflight.popleft()
        if reply[2] == "ACK":
            acked = max(acked, int(reply[3]) + 1)
        else:
            nak = _nak(reply)
            if nak.reason in ("SEQUENCE", "CHUNK_CRC") and nak.detail.isdigit():
                acked = max(acked, int(nak.detail))
                go_back(acked)
            elif reply[1] == "ERR" and nak.reason in ("CHECKSUM", "MALFORMED", "TOO_LONG"):
                go_back(seq)  # the frame was damaged on the line: send it again
            else:
                raise nak
            stalls += 1
            if stalls > retries + total:
                raise LpsError("the device keeps refusing chunks", "check the line for noise")
        if acked > before:
            stalls = 0
            if progress:
                progress(min(acked * chunk, size), size)
    # Replies to chunks re-sent after the device already had them.
    deadline = time.monotonic() + timeout
    while inflight or stale:
        if _read_reply(dev, ("CHUNK",), deadline, stats) is None:
            break
        if stale:
            stale -= 1
        else:
            inflight.popleft()
    result = UploadResult(kind, size, sha, resumed_from, sent, wire)
    if commit_after:
        commit(dev, kind, size, **kw)
        result.bytes_on_wire += len(encode_request("COMMIT"))
    return result


def commit(dev: Any, kind: str, size: int, **kw: Any) -> None:
    """COMMIT the upload of `kind` with `size` bytes; the device checks the SHA-256 first.

    COMMIT is the one request that cannot simply be repeated: when the first reply is lost and a
    repeat answers NO_UPLOAD, the first one most likely committed, but that cannot be told apart
    from a restarted lpsd, so this is an error saying so.
    """
    frame = encode_request("COMMIT")
    stats = LineStats()
    timeout = kw.get("timeout", DEFAULT_TIMEOUT_S)
    retries = kw.get("retries", DEFAULT_RETRIES)
    silent = False
    for _ in range(retries + 1):
        _write(dev, frame)
        reply = _read_reply(dev, ("COMMIT",), time.monotonic() + timeout, stats)
        if reply is None:
            silent = True
            continue
        if reply[2] == "ACK":
            if reply[3:5] != [kind, str(size)]:
                raise LpsError(f"COMMIT answered {reply[3:]}", f"expected {kind},{size}")
            return
        nak = _nak(reply)
        if nak.reason == "NO_UPLOAD" and silent:
            raise LpsError(
                "the reply to COMMIT was lost and the device no longer has the upload",
                "it most likely committed; flash the same file again to be sure (harmless)",
            )
        if reply[1] == "ERR" and nak.reason == "CHECKSUM":
            continue
        raise nak
    raise _slow_error("COMMIT", timeout, retries + 1, stats)


# ---------------------------------------------------------------------------------------------
# Ports


def open_port(url: str, baud: int = 115200, timeout: float = _POLL_S) -> Any:
    """A pyserial port for a device path, a pty, loop:// or socket:// (serial_for_url)."""
    import serial  # pyserial: imported here so the pure part needs no serial port

    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=timeout, write_timeout=10.0)
    except (serial.SerialException, ValueError, OSError) as err:
        raise LpsError(
            f"cannot open {url}: {err}",
            "give a device path (/dev/ttyUSB0), a pty, or a pyserial URL (socket://host:port); "
            "`lps ports` lists the serial ports",
        ) from err
