"""host/lps/device.py against the protocol vectors, an in-process twin of the server, loop:// and
a pty peer that misbehaves (silent, slow, garbage, lost replies, a connection that drops)."""

from __future__ import annotations

import base64
import hashlib
import json
import time
from pathlib import Path

import pytest
from fake_lpsd import FakeServer, PtyPeer
from host_tool_support import rng_for
from lps import device
from lps.errors import LpsError

VECTORS = Path(__file__).resolve().parents[1] / "vectors"


@pytest.fixture(scope="module")
def frames():
    return json.loads((VECTORS / "protocol_frames.json").read_text())


class ServerDev:
    """A pyserial-like object wired to a FakeServer in-process, with NMEA/garbage in between."""

    def __init__(self, server: FakeServer, noise: bytes = b"", fail_after_writes: int = -1):
        self.server = server
        self.noise = noise
        self.timeout = 0.05
        self.incoming = bytearray()
        self.written: list[bytes] = []
        self.fail_after_writes = fail_after_writes
        self._t0 = time.monotonic()

    @property
    def now_s(self) -> float:  # the server's clock: real time, as on a line
        return time.monotonic() - self._t0

    @property
    def in_waiting(self) -> int:
        return len(self.incoming)

    def write(self, data: bytes) -> int:
        if self.fail_after_writes == 0:
            raise OSError(5, "Input/output error")
        self.fail_after_writes -= 1
        self.written.append(bytes(data))
        for reply in self.server.feed(data, self.now_s):
            self.incoming += self.noise + reply
        return len(data)

    def read(self, n: int = 1) -> bytes:
        out = bytes(self.incoming[:n])
        del self.incoming[:n]
        return out


def test_the_twin_server_passes_the_vectors(frames):
    """The test peer is trustworthy only if it answers exactly as lpsd's server must."""
    server = FakeServer()
    for step in frames["exchanges"]:
        assert server.feed(step["send"].encode(), step["t_s"]) == [step["expect"].encode()], step
    for case in frames["bad_input"]:
        data = bytes.fromhex(case["send_hex"]) if "send_hex" in case else case["send"].encode()
        assert FakeServer().feed(data) == [e.encode() for e in case["expect"]], case["name"]


def test_requests_are_the_vector_frames(frames):
    sent = {step["send"].encode() for step in frames["exchanges"]}
    dev = ServerDev(FakeServer())
    assert device.version(dev) == {"lpsd": "lpsd 0.1.0", "protocol": 2}
    assert device.status(dev)["used"] == 7
    assert device.get(dev, "output.rate_hz") == "10"
    assert device.unlock(dev, "lps") == 300.0
    assert device.set(dev, "output.rate_hz", 20) == "20"
    device.lock(dev)
    assert all(frame in sent for frame in dev.written), dev.written


def test_the_twin_server_passes_the_binary_vectors(frames):
    server = FakeServer()
    for step in frames["binary"]["exchanges"]:
        expect = [e.encode() for e in step["expect"]]
        assert server.feed(bytes.fromhex(step["send_hex"])) == expect, step["name"]
    assert server.files["calibration"] == base64.b64decode(frames["binary"]["content_base64"])


def test_the_binary_vector_upload_is_sent_frame_for_frame(frames):
    """Protocol 2: BEGIN offers binary frames, and the host's frames are the vectors' bytes."""
    binary = frames["binary"]
    content = base64.b64decode(binary["content_base64"])
    sent = {bytes.fromhex(step["send_hex"]) for step in binary["exchanges"]}
    dev = ServerDev(FakeServer())
    device.unlock(dev)
    result = device.upload(dev, "calibration", content)
    assert result.sha256 == binary["sha256"]
    chunks = [w for w in dev.written if w.startswith(b"\0")]
    assert len(chunks) == (len(content) + 1023) // 1024
    assert all(frame in sent for frame in chunks)
    assert dev.server.files["calibration"] == content
    # About 1.5 % overhead in the chunks, against base64 sentences' 60 %.
    assert sum(len(c) for c in chunks) < 1.02 * len(content)
    assert result.bytes_on_wire == sum(len(w) for w in dev.written[1:])  # all but the UNLOCK


def test_a_protocol_1_unit_gets_text_chunks():
    data = rng_for(5).bytes(3000)
    dev = ServerDev(FakeServer(protocol=1))
    device.unlock(dev)
    result = device.upload(dev, "map", data)
    assert dev.server.files["map"] == data
    assert not any(w.startswith(b"\0") for w in dev.written)
    assert result.chunks_sent == (len(data) + 127) // 128
    assert device.version(dev)["protocol"] == 1


def test_the_vector_upload_is_sent_chunk_for_chunk(frames):
    content = base64.b64decode(frames["file"]["content_base64"])
    sent = {step["send"].encode() for step in frames["exchanges"]}
    dev = ServerDev(FakeServer())
    device.unlock(dev)
    result = device.upload(dev, "map", content, binary=False)
    assert result.sha256 == frames["file"]["sha256"] and result.resumed_from == 0
    assert all(frame in sent for frame in dev.written)
    assert dev.server.files["map"] == content


def test_nmea_and_garbage_between_replies_are_skipped():
    noise = (
        b"$GNGGA,115305.12,,,,,0,00,,,M,,M,,*56\r\n\x00\xff garbage\r\n"
        b"$PLPSA,VERSION,ACK,x,1*00\r\n"
        b"$PLPS,cut off"
    )
    dev = ServerDev(FakeServer(), noise=noise)
    assert device.version(dev)["lpsd"] == "lpsd 0.1.0"
    assert device.get(dev, "output.talker") == "GN"


def test_a_nak_is_an_lps_error_with_code_reason_detail_and_hint():
    dev = ServerDev(FakeServer())
    with pytest.raises(device.DeviceNak) as info:
        device.get(dev, "no.such")
    err = info.value
    assert isinstance(err, LpsError)
    assert (err.code, err.reason, err.detail) == (7, "UNKNOWN_PARAM", "no.such")
    assert "no.such" in err.message and err.hint
    with pytest.raises(device.DeviceNak) as info:
        device.set(dev, "output.rate_hz", 20)
    assert info.value.reason == "LOCKED" and "unlock" in info.value.hint.lower()
    with pytest.raises(device.DeviceNak) as info:
        device.set(dev, "output.rate_hz", "fast", unlock_code="lps")
    assert info.value.reason == "BAD_VALUE"
    with pytest.raises(device.DeviceNak) as info:
        device.unlock(dev, "guess")
    assert info.value.reason == "BAD_CODE"


def test_a_field_the_protocol_cannot_carry_is_refused_before_sending():
    dev = ServerDev(FakeServer())
    with pytest.raises(LpsError, match="cannot carry"):
        device.set(dev, "output.talker", "G,N", unlock_code="lps")
    assert len(dev.written) == 1  # only the UNLOCK


def test_rollback_and_abort():
    dev = ServerDev(FakeServer())
    device.unlock(dev)
    with pytest.raises(device.DeviceNak, match="NO_PREVIOUS"):
        device.rollback(dev, "map")
    device.upload(dev, "map", b"old\n")
    device.upload(dev, "map", b"new\n")
    assert device.rollback(dev, "map") == "map"
    assert dev.server.files["map"] == b"old\n"
    device.upload(dev, "config", b"x" * 1000, commit_after=False)
    assert device.abort(dev) == "ABORTED"
    assert device.abort(dev) == "IDLE"


def test_busy_upload_names_the_other_kind():
    dev = ServerDev(FakeServer())
    device.unlock(dev)
    device.upload(dev, "config", b"x" * 1000, commit_after=False)
    with pytest.raises(device.DeviceNak) as info:
        device.upload(dev, "map", b"y" * 10)
    assert info.value.reason == "BUSY" and info.value.detail == "config"
    assert "abort" in info.value.hint


def test_resume_after_the_link_drops_mid_upload():
    rng = rng_for(1234)
    data = rng.bytes(200_000)  # 196 binary chunk frames
    server = FakeServer()
    for cut in rng.integers(2, 150, size=5):
        dev = ServerDev(server, fail_after_writes=int(cut))
        device.unlock(dev)
        with pytest.raises(device.LinkLost):
            device.upload(dev, "firmware", data)
        assert "firmware" not in server.files, "an interrupted upload changes nothing"
        written = server.upload["next"]
        assert written > 0
        dev = ServerDev(server)  # the reopened port
        device.unlock(dev)
        result = device.upload(dev, "firmware", data)
        assert result.resumed_from == written
        assert server.files.pop("firmware") == data


def test_damaged_requests_are_sent_again():
    """Flip a byte in some requests: the server answers ERR CHECKSUM or CHUNK_CRC, we re-send."""
    rng = rng_for(99)

    class Noisy(ServerDev):
        def write(self, data: bytes) -> int:
            if data.startswith(b"$PLPSC,CHUNK") and rng.random() < 0.1:
                damaged = bytearray(data)
                damaged[rng.integers(8, len(data) - 6)] ^= 0x01
                data = bytes(damaged)
            return super().write(data)

    data = rng.bytes(30_000)
    dev = Noisy(FakeServer())
    device.unlock(dev)
    result = device.upload(dev, "firmware", data, binary=False)
    assert dev.server.files["firmware"] == data
    assert result.chunks_sent > (len(data) + 127) // 128


def test_damaged_and_cut_binary_frames_are_sent_again():
    """A flipped bit is an ERR CHECKSUM; a frame cut short takes the next one with it (one ERR
    for two frames): the host goes back, or re-BEGINs after silence, and the file arrives whole."""
    rng = rng_for(7)

    class Noisy(ServerDev):
        def write(self, data: bytes) -> int:
            if data.startswith(b"\0") and rng.random() < 0.15:
                damaged = bytearray(data)
                if rng.random() < 0.5:
                    damaged[rng.integers(1, len(data) - 1)] ^= 0x08
                else:
                    del damaged[rng.integers(2, len(data)) :]
                data = bytes(damaged)
            return super().write(data)

    data = rng.bytes(60_000)
    dev = Noisy(FakeServer())
    device.unlock(dev)
    result = device.upload(dev, "firmware", data, timeout=0.6, retries=20)
    assert dev.server.files["firmware"] == data
    assert result.chunks_sent > (len(data) + 1023) // 1024


def test_loop_url_echoes_requests_and_times_out_with_a_hint():
    dev = device.open_port("loop://", 115200)
    with pytest.raises(LpsError) as info:
        device.version(dev, timeout=0.2, retries=1)
    assert "no reply to VERSION" in info.value.message
    assert info.value.hint


# -- over a real pseudo-terminal


def test_over_a_pty_with_nmea_interleaved():
    with PtyPeer(epoch_s=0.01) as peer:
        dev = device.open_port(peer.path, 921600)
        assert device.version(dev)["protocol"] == 2
        assert device.status(dev)["state"] == "validated"
        device.unlock(dev)
        data = rng_for(7).bytes(50_000)
        done = []
        device.upload(dev, "firmware", data, progress=lambda d, t: done.append((d, t)))
        assert peer.server.files["firmware"] == data
        assert done[-1] == (len(data), len(data))
        assert [d for d, _ in done] == sorted(d for d, _ in done)
        dev.close()


def test_a_silent_device_times_out_with_a_hint():
    with PtyPeer(mode="silent", epoch_s=0) as peer:
        dev = device.open_port(peer.path)
        with pytest.raises(LpsError) as info:
            device.status(dev, timeout=0.2, retries=1)
        assert "no reply to STATUS" in info.value.message and "2 tries" in info.value.message
        assert "nothing at all" in info.value.message
        assert "lpsd running" in info.value.hint
        dev.close()


def test_nmea_but_no_replies_says_so():
    with PtyPeer(mode="silent", epoch_s=0.02) as peer:
        dev = device.open_port(peer.path)
        with pytest.raises(LpsError) as info:
            device.version(dev, timeout=0.3, retries=0)
        assert "NMEA arrives" in info.value.hint
        dev.close()


def test_a_too_slow_device_times_out():
    with PtyPeer(mode="slow", delay_s=0.5, epoch_s=0) as peer:
        dev = device.open_port(peer.path)
        with pytest.raises(LpsError, match="no reply to VERSION") as info:
            device.version(dev, timeout=0.1, retries=0)
        assert "longer --timeout" in info.value.hint or "lpsd running" in info.value.hint
        dev.close()


def test_garbage_on_the_line():
    with PtyPeer(mode="garbage", seed=5) as peer:
        dev = device.open_port(peer.path)
        assert device.get(dev, "output.rate_hz") == "10"
        device.unlock(dev)
        data = rng_for(5).bytes(10_000)
        device.upload(dev, "map", data)
        assert peer.server.files["map"] == data
        dev.close()


def test_lost_replies_are_recovered_by_resync():
    with PtyPeer(mode="drop", drop_rate=0.05, seed=3, epoch_s=0) as peer:
        dev = device.open_port(peer.path)
        device.unlock(dev, timeout=0.3, retries=10)
        data = rng_for(3).bytes(20_000)
        device.upload(dev, "firmware", data, timeout=0.3, retries=10)
        assert (
            hashlib.sha256(peer.server.files["firmware"]).digest() == hashlib.sha256(data).digest()
        )
        dev.close()


def test_an_interrupted_upload_leaves_the_old_file(tmp_path):
    (tmp_path / "beacon_map.yaml").write_bytes(b"old map\n")
    with PtyPeer(FakeServer(store=tmp_path)) as peer:
        dev = device.open_port(peer.path)
        device.unlock(dev)
        data = rng_for(11).bytes(40_000)
        calls = []

        def stop_half_way(done, total):
            calls.append(done)
            if done > total // 2:
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            device.upload(dev, "map", data, progress=stop_half_way)
        dev.close()
        assert (tmp_path / "beacon_map.yaml").read_bytes() == b"old map\n"
        dev = device.open_port(peer.path)
        device.forget_pending(dev)
        device.unlock(dev)
        result = device.upload(dev, "map", data)
        assert result.resumed_from > 0
        assert (tmp_path / "beacon_map.yaml").read_bytes() == data
        assert (tmp_path / "beacon_map.yaml.prev").read_bytes() == b"old map\n"
        dev.close()
