"""`lps export`: a log's fixes as CSV, JSON Lines or GeoJSON, one row per epoch.

An epoch joins the GGA and the $PLPS sentence with the same UTC time field (docs/protocol.md,
"NMEA output"); sentences without a valid checksum are skipped and counted. Unknown values are
empty CSV cells or omitted keys, never NaN. GeoJSON coordinates are [lon, lat, ellipsoidal
height] (RFC 7946), height = GGA altitude + geoid separation.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import IO, Any

from lps import device
from lps.atomic import atomic_write
from lps.errors import LpsError
from lps.logfile import Log, read_log_file

FORMATS = ("csv", "jsonl", "geojson")
COLUMNS = (
    "rx_utc_ns", "time", "lat_deg", "lon_deg", "alt_m", "geoid_sep_m", "quality", "beacons",
    "hdop", "age_s", "x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg", "sigma_h_m",
    "sigma_v_m", "sigma_yaw_deg", "beacons_used", "beacons_excluded", "state", "protection_m",
    "drift",
)  # fmt: skip
_PLPS = (
    (2, "x_m"), (3, "y_m"), (4, "z_m"), (5, "roll_deg"), (6, "pitch_deg"), (7, "yaw_deg"),
    (8, "sigma_h_m"), (9, "sigma_v_m"), (10, "sigma_yaw_deg"), (11, "beacons_used"),
    (12, "beacons_excluded"), (14, "protection_m"),
)  # fmt: skip


def _number(text: str) -> float | int | None:
    if not text:
        return None
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return None


def _degrees(value: str, hemisphere: str, width: int) -> float | None:
    """NMEA ddmm.mmmm / dddmm.mmmm and N/S/E/W to signed degrees."""
    if len(value) < width + 2 or hemisphere not in ("N", "S", "E", "W"):
        return None
    try:
        deg = int(value[:width]) + float(value[width:]) / 60.0
    except ValueError:
        return None
    return -deg if hemisphere in ("S", "W") else deg


def epochs(log: Log) -> tuple[list[dict[str, Any]], int]:
    """Rows (only known values as keys) and the number of lines skipped as unreadable."""
    rows: list[dict[str, Any]] = []
    skipped = 0
    for rec in log.records:
        fields = device.parse_sentence(rec.sentence.encode("latin-1"))
        if fields is None:
            skipped += 1
            continue
        address = fields[0]
        if address.endswith("GGA") and len(fields) >= 14:
            values: dict[str, Any] = {
                "lat_deg": _degrees(fields[2], fields[3], 2),
                "lon_deg": _degrees(fields[4], fields[5], 3),
                "quality": _number(fields[6]),
                "beacons": _number(fields[7]),
                "hdop": _number(fields[8]),
                "alt_m": _number(fields[9]),
                "geoid_sep_m": _number(fields[11]),
                "age_s": _number(fields[13]),
            }
        elif address == "PLPS" and len(fields) >= 15:
            values = {key: _number(fields[i]) for i, key in _PLPS}
            values["state"] = fields[13] or None
            # Field 15, the drift monitor's letter (O, F, U), is absent from older logs.
            values["drift"] = (fields[15] or None) if len(fields) > 15 else None
        else:
            continue
        time_field = fields[1]
        if not rows or rows[-1].get("time") != time_field or _clash(rows[-1], values):
            rows.append({"time": time_field})
            if rec.rx_utc_ns is not None:
                rows[-1]["rx_utc_ns"] = rec.rx_utc_ns
        rows[-1].update({k: v for k, v in values.items() if v is not None})
    return rows, skipped


def _clash(row: dict[str, Any], values: dict[str, Any]) -> bool:
    """A second GGA (or PLPS) with the same time is a new epoch, not a merge."""
    return any(k in row for k in values if k in ("quality", "x_m", "state"))


def write_rows(rows: list[dict[str, Any]], fmt: str, stream: IO[str]) -> None:
    if fmt == "csv":
        writer = csv.DictWriter(stream, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    elif fmt == "jsonl":
        for row in rows:
            stream.write(json.dumps({k: row[k] for k in COLUMNS if k in row}) + "\n")
    elif fmt == "geojson":
        features = []
        for row in rows:
            if "lat_deg" not in row or "lon_deg" not in row:
                continue
            coords = [row["lon_deg"], row["lat_deg"]]
            if "alt_m" in row:
                coords.append(row["alt_m"] + row.get("geoid_sep_m", 0.0))
            props = {k: row[k] for k in COLUMNS if k in row and k not in ("lat_deg", "lon_deg")}
            features.append(
                {"type": "Feature", "geometry": {"type": "Point", "coordinates": coords},
                 "properties": props}
            )  # fmt: skip
        json.dump({"type": "FeatureCollection", "features": features}, stream)
        stream.write("\n")
    else:
        raise LpsError(f"unknown format {fmt!r}", f"one of {', '.join(FORMATS)}")


def _run(args: argparse.Namespace) -> int:
    fmt = args.format or Path(args.out).suffix.lstrip(".").lower()
    if fmt == "json":
        fmt = "geojson" if args.out.endswith(".geojson") else "jsonl"
    if fmt not in FORMATS:
        raise LpsError(f"cannot tell the format of {args.out}", "give --format csv|jsonl|geojson")
    log = read_log_file(args.log)
    for problem in log.problems():
        print(f"lps export: note: {problem}", file=sys.stderr)
    rows, skipped = epochs(log)
    with atomic_write(args.out) as f:
        write_rows(rows, fmt, f)
    note = f", {skipped} unreadable line(s) skipped" if skipped else ""
    print(f"exported {len(rows)} epochs to {args.out} ({fmt}){note}", file=sys.stderr)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export",
        help="a log's fixes as CSV, JSON Lines or GeoJSON",
        description="Join each epoch's GGA and $PLPS of an `lps log` file (or a plain NMEA "
        "capture) into one row and write them as CSV, JSON Lines or GeoJSON.",
    )
    p.add_argument("log", help="the log (docs/log_format.md) or a plain NMEA capture")
    p.add_argument("--out", required=True, help="the output file")
    p.add_argument("--format", choices=FORMATS, help="default: from the --out extension")
    p.set_defaults(func=_run)
