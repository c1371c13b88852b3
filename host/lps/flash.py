"""`lps flash`: validate a file, upload it to lpsd, have it verified and committed; rollback.

Nothing is sent that does not validate here first: a beacon map through the map reader
(duplicate IDs, unknown keys, ...), a calibration whose image size is not the unit's sensor
(STATUS `sensor=WxH`, or --sensor), a config that is not a YAML mapping, a firmware that is not
an ELF executable. The upload is chunked, CRC-checked per chunk and SHA-256-checked by the unit at
COMMIT; a dropped connection is reopened and the upload resumes where the unit stopped.
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from lps import device
from lps.beacon_map import load_beacon_map
from lps.errors import LpsError
from lps.ports import add_port_options
from lps.strict_yaml import load_yaml

ELF_MAGIC = b"\x7fELF"


# -- validation (pure)


class _OpenCvLoader(yaml.SafeLoader):
    """OpenCV FileStorage YAML: a `%YAML:1.0` line and `!!opencv-matrix` mappings."""


_OpenCvLoader.add_constructor(
    "tag:yaml.org,2002:opencv-matrix", lambda loader, node: loader.construct_mapping(node)
)


def _load_calibration_yaml(text: str, source: str) -> Any:
    if text.startswith("%YAML:"):
        text = text.split("\n", 1)[1] if "\n" in text else ""
    try:
        return yaml.load(text, Loader=_OpenCvLoader)
    except yaml.YAMLError as err:
        raise LpsError(f"{source}: not valid YAML: {err}", "check the calibration file") from err


def calibration_sizes(data: Any, source: str) -> list[tuple[str, int, int]]:
    """(camera, width, height) of every camera of a calibration (docs/camera_models.md).

    Accepts an OpenCV calibration (`image_width`, `image_height`) or a rig (`cameras:` or
    `rig: {cameras:}`) whose cameras carry inline `intrinsics` with `width`, `height`.
    """
    if not isinstance(data, dict):
        raise LpsError(
            f"{source}: a calibration must be a YAML mapping", "see docs/camera_models.md"
        )
    if "image_width" in data or "image_height" in data:
        return [
            (
                "camera",
                _size(data.get("image_width"), source, "image_width"),
                _size(data.get("image_height"), source, "image_height"),
            )
        ]
    rig = data.get("rig", data)
    cameras = rig.get("cameras") if isinstance(rig, dict) else None
    if not isinstance(cameras, list) or not cameras:
        raise LpsError(
            f"{source}: no image size found (neither image_width/image_height nor cameras:)",
            "upload an OpenCV calibration or a rig file with inline intrinsics",
        )
    out = []
    for i, cam in enumerate(cameras):
        where = f"cameras[{i}]"
        if not isinstance(cam, dict):
            raise LpsError(f"{source}: {where} is not a mapping", "see docs/camera_models.md")
        name = str(cam.get("name", where))
        intr = cam.get("intrinsics")
        if not isinstance(intr, dict):
            raise LpsError(
                f"{source}: {where} ({name}) has no inline intrinsics",
                "the unit stores one calibration file: inline each camera's intrinsics "
                "(width, height, ...) instead of calibration_file",
            )
        out.append(
            (
                name,
                _size(intr.get("width"), source, f"{where}.intrinsics.width"),
                _size(intr.get("height"), source, f"{where}.intrinsics.height"),
            )
        )
    return out


def _size(value: Any, source: str, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise LpsError(f"{source}: {what} is {value!r}", "a positive whole number of pixels")
    return value


def validate(
    kind: str, data: bytes, source: str, sensor: tuple[int, int] | None = None
) -> list[str]:
    """Raises LpsError unless `data` is a valid file of `kind`; returns notes to print."""
    if kind not in device.KINDS:
        raise LpsError(f"unknown kind {kind!r}", f"one of {', '.join(device.KINDS)}")
    if not data:
        raise LpsError(f"{source} is empty", "the unit refuses an empty file")
    if kind == "firmware":
        if not data.startswith(ELF_MAGIC):
            raise LpsError(
                f"{source} is not an ELF executable", "give the built lpsd binary (build/bin/lpsd)"
            )
        return [f"firmware: ELF executable, {len(data)} bytes"]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise LpsError(f"{source} is not UTF-8 text", f"is it really a {kind} file?") from err
    if kind == "map":
        beacon_map = load_beacon_map(io.StringIO(text), source)
        return [f"map: {len(beacon_map.beacons)} beacons, origin {beacon_map.origin}"]
    if kind == "config":
        loaded = load_yaml(text, source)
        if not isinstance(loaded, dict):
            raise LpsError(
                f"{source}: lpsd's config must be a YAML mapping, got {type(loaded).__name__}",
                "start from firmware/config/default.yaml",
            )
        return [f"config: {len(loaded)} top-level sections ({', '.join(map(str, loaded))})"]
    sizes = calibration_sizes(_load_calibration_yaml(text, source), source)
    if sensor is None:
        raise LpsError(
            "cannot check the calibration: the unit's sensor size is unknown",
            "give --sensor WxH (e.g. --sensor 1456x1088)",
        )
    for name, width, height in sizes:
        if (width, height) != tuple(sensor):
            raise LpsError(
                f"{source}: camera {name} is calibrated for {width}x{height}, but the unit's "
                f"sensor is {sensor[0]}x{sensor[1]}",
                "this calibration belongs to another camera; calibrate at the sensor's full size",
            )
    return [f"calibration: {len(sizes)} camera(s) at {sensor[0]}x{sensor[1]}"]


# -- the upload with reconnects


def flash(
    open_dev: Callable[[], Any],
    kind: str,
    data: bytes,
    unlock_code: str = device.DEFAULT_UNLOCK_CODE,
    progress: Callable[[int, int], None] | None = None,
    reconnect_s: float = 30.0,
    on_reconnect: Callable[[str], None] | None = None,
    window: int | None = None,
    binary: bool = True,
    **kw: Any,
) -> device.UploadResult:
    """Unlock, upload and commit through ports from `open_dev()`, reopening when the link drops.

    Each reopen re-BEGINs the same file, which the unit answers with the next chunk it expects.
    """
    dev = open_dev()
    try:
        while True:
            try:
                device.forget_pending(dev)
                device.unlock(dev, unlock_code, **kw)
                return device.upload(
                    dev, kind, data, progress=progress, window=window, binary=binary, **kw
                )
            except device.LinkLost as err:
                if on_reconnect:
                    on_reconnect(err.message)
                _close(dev)
                dev = _reopen(open_dev, reconnect_s, err)
    finally:
        _close(dev)


def _close(dev: Any) -> None:
    try:
        dev.close()
    except Exception:  # closing a dead port may fail in any way
        pass


def _reopen(open_dev: Callable[[], Any], within_s: float, cause: LpsError) -> Any:
    deadline = time.monotonic() + within_s
    while True:
        try:
            return open_dev()
        except LpsError as err:
            if time.monotonic() > deadline:
                raise LpsError(
                    f"the connection dropped ({cause.message}) and the port did not come back "
                    f"within {within_s:g} s: {err.message}",
                    "reconnect the unit and run the same `lps flash` again: it resumes",
                ) from err
            time.sleep(0.5)


class ProgressLine:
    """A one-line progress bar on stderr: percent, bytes, rate, time left."""

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream or sys.stderr
        self.t0 = time.monotonic()
        self.last = 0.0
        self.start_done: int | None = None
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if self.start_done is None:
            self.start_done = done
        if done < total and now - self.last < (0.2 if self.tty else 5.0):
            return
        self.last = now
        rate = (done - self.start_done) / max(now - self.t0, 1e-6)
        left = (total - done) / rate if rate > 0 else float("inf")
        width = 30
        bar = "#" * int(width * done / total) if total else ""
        eta = f"{left:.0f} s left" if left != float("inf") else ""
        text = (
            f"{self.label} [{bar:<{width}}] {100 * done / max(total, 1):5.1f}% "
            f"{done}/{total} B {rate / 1000:.1f} kB/s {eta}"
        )
        self.stream.write(("\r" if self.tty else "") + text + ("" if self.tty else "\n"))
        self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _run(args: argparse.Namespace) -> int:
    kw = {"timeout": args.timeout, "window": args.window, "binary": not args.text_chunks}
    if not args.port:
        raise LpsError("lps flash needs --port", "e.g. --port /dev/ttyUSB0 (or set LPS_PORT)")

    def open_dev():
        return device.open_port(args.port, args.baud)

    if args.abort or args.rollback:
        with open_dev() as dev:
            if args.abort:
                print(f"abort: {device.abort(dev, timeout=args.timeout)}")
            if args.rollback:
                if not args.kind:
                    raise LpsError("--rollback needs --kind", f"one of {', '.join(device.KINDS)}")
                device.unlock(dev, args.unlock_code, timeout=args.timeout)
                print(f"rolled back {device.rollback(dev, args.kind, timeout=args.timeout)}")
        return 0
    if not args.file or not args.kind:
        raise LpsError("lps flash needs FILE and --kind", f"--kind {'|'.join(device.KINDS)}")
    path = Path(args.file)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise LpsError(f"cannot read {path}: {err.strerror}", "check the path") from err
    sensor = device.parse_size(args.sensor) if args.sensor else None
    if args.sensor and sensor is None:
        raise LpsError(f"--sensor {args.sensor!r} is not WxH", "e.g. --sensor 1456x1088")
    if args.kind == "calibration" and sensor is None:
        with open_dev() as dev:
            sensor = device.sensor_size(device.status(dev, timeout=args.timeout))
    for note in validate(args.kind, data, str(path), sensor):
        print(note, file=sys.stderr)
    bar = ProgressLine(f"flash {args.kind}")

    def said(message: str) -> None:
        bar.finish()
        print(f"lps: connection lost ({message}); reopening {args.port} to resume", file=sys.stderr)

    result = flash(
        open_dev,
        args.kind,
        data,
        unlock_code=args.unlock_code,
        progress=bar,
        on_reconnect=said,
        reconnect_s=args.reconnect_s,
        **kw,
    )
    bar.finish()
    resumed = f", resumed at chunk {result.resumed_from}" if result.resumed_from else ""
    print(
        f"flashed {path} as {result.kind}: {result.size} bytes, sha256 {result.sha256} verified "
        f"and committed by the unit{resumed}; the previous version is kept "
        f"(lps flash --rollback --kind {result.kind})"
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "flash",
        help="upload a beacon map, calibration, config or firmware to lpsd (validated, resumable)",
        description="Validate FILE, upload it to lpsd in CRC-checked chunks, let the unit verify "
        "its SHA-256 and commit it atomically. A dropped connection is reopened and resumed.",
    )
    p.add_argument("file", nargs="?", help="the file to upload")
    p.add_argument("--kind", choices=device.KINDS, help="what the file is")
    p.add_argument(
        "--unlock-code",
        default=device.DEFAULT_UNLOCK_CODE,
        help="the unit's maintenance.unlock_code (default 'lps')",
    )
    p.add_argument("--sensor", help="calibration: the unit's sensor WxH (default: from STATUS)")
    p.add_argument(
        "--window",
        type=int,
        default=None,
        help=f"chunks in flight (default: about {device.DEFAULT_WINDOW_BYTES} bytes' worth)",
    )
    p.add_argument(
        "--text-chunks",
        action="store_true",
        help="send base64 CHUNK sentences even when the unit takes binary frames",
    )
    p.add_argument(
        "--reconnect-s", type=float, default=30.0, help="how long to wait for a dropped port"
    )
    p.add_argument("--abort", action="store_true", help="drop an upload in progress on the unit")
    p.add_argument(
        "--rollback", action="store_true", help="make the previous version of --kind current"
    )
    add_port_options(p)
    p.set_defaults(func=_run)
