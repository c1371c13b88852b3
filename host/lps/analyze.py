"""`lps analyze`: position error statistics and plots from an `lps log`, as the thesis' §6 tables.

Fixes come from GGA sentences (any talker; checksums required), converted to the world ENU
frame of the beacon map's origin through ECEF on the exact WGS84 ellipsoid. Statistics
(docs/conventions.md "Statistics", docs/log_format.md "Statistics"):
- per axis: mean error (bias), mean absolute error (Tables 6-1, 6-3), standard deviation
  (sample, n - 1; Table 6-2), RMS;
- mean error = mean 3-D Euclidean error; CEP = median horizontal error; R95 = 95th percentile
  of the horizontal error (and of the 3-D error, stated as such); RMS = root mean square 3-D error;
  percentiles interpolate linearly between order statistics;
- static tests: per truth position (--point, or a truth file's points, grouped by time window or
  else by the nearest point);
- trajectory truth: errors against the truth interpolated linearly at each fix time;
- dynamic tests without truth (--line, Table 6-4): perpendicular distance of each fix to the
  total-least-squares line through the xy track; z deviation from a straight-line fit of z over
  the along-track distance; average speed = along-line distance from first to last fix / time.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import io
import json
import math
import os
import sys
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pynmea2
from numpy.typing import NDArray

from lps.atomic import atomic_write
from lps.beacon_map import BeaconMap, parse_origin, read_beacon_map
from lps.errors import LpsError
from lps.geodesy import GeodeticPoint, LocalFrame
from lps.logfile import Log, read_log_file

NS_PER_S = 1_000_000_000
NS_PER_DAY = 86_400 * NS_PER_S
MAX_TRUTH_GAP_S = 2.0  # a trajectory truth is not interpolated across longer gaps

# ---------------------------------------------------------------------------------------------
# Fixes from GGA


@dataclass
class Fixes:
    t_ns: NDArray  # int64, UTC ns (date from the receive time; day 0 for a plain capture)
    enu_m: NDArray  # (N, 3) world ENU
    quality: NDArray  # GGA fix quality
    used: NDArray  # GGA satellites field: beacons used
    counts: Counter = field(default_factory=Counter)  # why sentences were not used
    notes: list[str] = field(default_factory=list)
    # True heading (degrees) of the HDT sentence of the fix's epoch (the one before its GGA),
    # NaN where the epoch had none.
    heading_deg: NDArray | None = None

    def select(self, mask: NDArray) -> Fixes:
        heading = None if self.heading_deg is None else self.heading_deg[mask]
        return Fixes(
            self.t_ns[mask],
            self.enu_m[mask],
            self.quality[mask],
            self.used[mask],
            self.counts,
            heading_deg=heading,
        )

    def __len__(self) -> int:
        return len(self.t_ns)


def _time_of_day_ns(field_text: str) -> int | None:
    if len(field_text) < 6 or not field_text[:6].isdigit():
        return None
    hh, mm, ss = int(field_text[0:2]), int(field_text[2:4]), field_text[4:]
    try:
        seconds = float(ss)
    except ValueError:
        return None
    if hh > 23 or mm > 59 or not 0 <= seconds < 61:
        return None
    return (hh * 3600 + mm * 60) * NS_PER_S + round(seconds * NS_PER_S)


def _hdt_heading(sentence: str) -> float:
    """The heading of a valid $--HDT sentence, or NaN (bad checksum, empty field)."""
    try:
        msg = pynmea2.parse(sentence, check=True)
        return float(msg.heading) if msg.heading not in (None, "") else math.nan
    except (pynmea2.ParseError, pynmea2.ChecksumError, ValueError, TypeError, AttributeError):
        return math.nan


def extract_fixes(log: Log, frame: LocalFrame, qualities: set[int] | None = None) -> Fixes:
    """Valid GGA fixes of a log in the world frame; `qualities` keeps only those GGA qualities."""
    counts: Counter = Counter()
    t_list: list[int] = []
    lat: list[float] = []
    lon: list[float] = []
    h: list[float] = []
    q_list: list[int] = []
    used: list[int] = []
    heading: list[float] = []
    epoch_heading = math.nan  # the last HDT since the previous GGA
    previous_tod: int | None = None
    day_offset = 0
    for rec in log.records:
        s = rec.sentence.strip()
        if len(s) >= 7 and s[3:6] == "HDT" and s.startswith("$"):
            epoch_heading = _hdt_heading(s)
        if len(s) < 7 or s[3:6] != "GGA" or not s.startswith("$"):
            counts["other sentences"] += 1
            continue
        fix_heading, epoch_heading = epoch_heading, math.nan
        if "*" not in s:
            counts["GGA without checksum"] += 1
            continue
        try:
            msg = pynmea2.parse(s, check=True)
        except pynmea2.ChecksumError:
            counts["GGA with a bad checksum"] += 1
            continue
        except (pynmea2.ParseError, ValueError, TypeError, AttributeError):
            counts["unparsable GGA"] += 1
            continue
        try:
            quality = int(msg.gps_qual or 0)
        except ValueError:
            counts["unparsable GGA"] += 1
            continue
        if quality == 0 or not msg.lat or not msg.lon:
            counts["GGA without a fix"] += 1
            continue
        if qualities is not None and quality not in qualities:
            counts[f"GGA quality {quality} (not selected)"] += 1
            continue
        if msg.altitude is None or msg.altitude == "":
            counts["GGA without altitude"] += 1
            continue
        tod = _time_of_day_ns(msg.data[0])
        if tod is None:
            counts["GGA without a valid time"] += 1
            continue
        try:
            la, lo = float(msg.latitude), float(msg.longitude)
            alt = float(msg.altitude)
            sep = float(msg.geo_sep) if msg.geo_sep not in (None, "") else None
        except (ValueError, TypeError):
            counts["unparsable GGA"] += 1
            continue
        if not (-90 <= la <= 90 and -180 <= lo <= 180 and math.isfinite(alt)):
            counts["unparsable GGA"] += 1
            continue
        if sep is None:
            counts["GGA without geoid separation (altitude taken as ellipsoidal)"] += 1
            sep = 0.0
        if rec.rx_utc_ns is not None:
            # The GGA time of day on the receive date, on whichever day is nearest the receipt.
            day0 = (rec.rx_utc_ns // NS_PER_DAY) * NS_PER_DAY
            cands = [day0 + k * NS_PER_DAY + tod for k in (-1, 0, 1)]
            t = min(cands, key=lambda c: abs(c - rec.rx_utc_ns))
        else:
            if previous_tod is not None and tod < previous_tod - NS_PER_DAY // 2:
                day_offset += NS_PER_DAY
            previous_tod = tod
            t = tod + day_offset
        t_list.append(t)
        lat.append(la)
        lon.append(lo)
        h.append(alt + sep)
        q_list.append(quality)
        used.append(int(msg.num_sats) if str(msg.num_sats).isdigit() else -1)
        heading.append(fix_heading)
    enu = frame.geodetic_to_enu(np.array(lat), np.array(lon), np.array(h)).reshape(-1, 3)
    fixes = Fixes(
        np.array(t_list, dtype=np.int64),
        enu,
        np.array(q_list),
        np.array(used),
        counts,
        heading_deg=np.array(heading, dtype=float),
    )
    order = np.argsort(fixes.t_ns, kind="stable")
    out = fixes.select(order)
    out.counts = counts
    return out


# ---------------------------------------------------------------------------------------------
# Statistics


@dataclass
class ErrorStats:
    n: int
    mean_m: NDArray  # per axis: mean error (bias)
    mean_abs_m: NDArray  # per axis: mean absolute error
    std_m: NDArray  # per axis: sample standard deviation (NaN when n < 2)
    rms_m: NDArray  # per axis
    mean_3d_m: float  # mean Euclidean 3-D error
    rms_3d_m: float
    rms_h_m: float
    cep_h_m: float  # median horizontal error
    r95_h_m: float  # 95th percentile horizontal error
    median_3d_m: float
    r95_3d_m: float
    max_3d_m: float

    def as_json(self) -> dict[str, Any]:
        """Plain JSON; an unknown value (the spread of one fix) is omitted, never null/NaN."""
        out: dict[str, Any] = {}
        for key, value in vars(self).items():
            arr = np.asarray(value, dtype=float)
            if np.all(np.isfinite(arr)):
                out[key] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


def error_stats(errors_m: NDArray) -> ErrorStats:
    """Statistics of position errors (N, 3), ENU metres."""
    e = np.asarray(errors_m, dtype=float).reshape(-1, 3)
    if len(e) == 0:
        raise LpsError("no fixes to compute statistics from", "check the log and the selection")
    horiz = np.hypot(e[:, 0], e[:, 1])
    norm3 = np.linalg.norm(e, axis=1)
    std = e.std(axis=0, ddof=1) if len(e) > 1 else np.full(3, np.nan)
    return ErrorStats(
        n=len(e),
        mean_m=e.mean(axis=0),
        mean_abs_m=np.abs(e).mean(axis=0),
        std_m=std,
        rms_m=np.sqrt((e**2).mean(axis=0)),
        mean_3d_m=float(norm3.mean()),
        rms_3d_m=float(np.sqrt((norm3**2).mean())),
        rms_h_m=float(np.sqrt((horiz**2).mean())),
        cep_h_m=float(np.median(horiz)),
        r95_h_m=float(np.percentile(horiz, 95)),
        median_3d_m=float(np.median(norm3)),
        r95_3d_m=float(np.percentile(norm3, 95)),
        max_3d_m=float(norm3.max()),
    )


@dataclass
class LineStats:
    """Table 6-4: deviations of a straight transit from its least-squares line."""

    n: int
    duration_s: float
    speed_m_s: float
    xy_mean_m: float
    xy_std_m: float
    xy_max_m: float
    z_mean_m: float
    z_std_m: float
    z_max_m: float
    centre_m: NDArray  # a point on the xy line
    direction: NDArray  # unit xy direction of the line
    xy_deviation_m: NDArray  # per fix, unsigned
    z_deviation_m: NDArray  # per fix, unsigned
    along_m: NDArray  # per fix, along-line coordinate

    def as_json(self) -> dict[str, Any]:
        keys = ("n", "duration_s", "speed_m_s", "xy_mean_m", "xy_std_m", "xy_max_m")
        keys += ("z_mean_m", "z_std_m", "z_max_m")
        out = {k: float(getattr(self, k)) for k in keys if math.isfinite(getattr(self, k))}
        out["n"] = self.n
        out["line_point_m"] = self.centre_m.tolist()
        out["line_direction"] = self.direction.tolist()
        return out


def line_deviation(enu_m: NDArray, t_ns: NDArray) -> LineStats:
    p = np.asarray(enu_m, dtype=float).reshape(-1, 3)
    if len(p) < 3:
        raise LpsError(
            f"a line fit needs at least 3 fixes, got {len(p)}", "record a longer transit"
        )
    centre = p[:, :2].mean(axis=0)
    d = p[:, :2] - centre
    # Total least squares: the principal axis minimizes the perpendicular distances.
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    u = vt[0]
    order = np.argsort(t_ns, kind="stable")
    if np.dot(d[order[-1]] - d[order[0]], u) < 0:
        u = -u  # point the line along the direction of travel
    along = d @ u
    xy_dev = np.abs(d @ np.array([-u[1], u[0]]))
    design = np.column_stack([np.ones_like(along), along])
    coef, *_ = np.linalg.lstsq(design, p[:, 2], rcond=None)
    z_dev = np.abs(p[:, 2] - design @ coef)
    duration = float(t_ns[order[-1]] - t_ns[order[0]]) / NS_PER_S
    distance = float(along[order[-1]] - along[order[0]])
    return LineStats(
        n=len(p),
        duration_s=duration,
        speed_m_s=distance / duration if duration > 0 else float("nan"),
        xy_mean_m=float(xy_dev.mean()),
        xy_std_m=float(xy_dev.std(ddof=1)),
        xy_max_m=float(xy_dev.max()),
        z_mean_m=float(z_dev.mean()),
        z_std_m=float(z_dev.std(ddof=1)),
        z_max_m=float(z_dev.max()),
        centre_m=np.array([centre[0], centre[1], float(coef[0])]),
        direction=u,
        xy_deviation_m=xy_dev,
        z_deviation_m=z_dev,
        along_m=along,
    )


# ---------------------------------------------------------------------------------------------
# Truth


@dataclass
class TruthPoint:
    name: str
    position_m: NDArray
    start_ns: int | None = None
    end_ns: int | None = None


@dataclass
class StaticTruth:
    points: list[TruthPoint]


@dataclass
class TrajectoryTruth:
    t_ns: NDArray
    enu_m: NDArray
    # Yaw of R_world_body (docs/conventions.md: counter-clockwise from east), degrees, if given.
    yaw_deg: NDArray | None = None


def parse_time_ns(text: str, where: str) -> int:
    """UTC as integer nanoseconds, or ISO 8601 (a time without zone is UTC)."""
    s = text.strip()
    if s.lstrip("-").isdigit():
        return int(s)
    try:
        stamp = dt.datetime.fromisoformat(s.replace("Z", "+00:00"))
    except ValueError:
        raise LpsError(
            f"{where}: {text!r} is not a time",
            "write UTC as 2024-05-01T14:03:07.250Z or as integer nanoseconds",
        ) from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=dt.UTC)
    delta = stamp - dt.datetime(1970, 1, 1, tzinfo=dt.UTC)
    return (delta.days * 86400 + delta.seconds) * NS_PER_S + delta.microseconds * 1000


def _float(text: str, where: str, what: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise LpsError(f"{where}: {what} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise LpsError(f"{where}: {what} is {text!r}", "every value must be a finite number")
    return v


def load_truth(stream: io.TextIOBase | Any, source: str) -> StaticTruth | TrajectoryTruth:
    """A truth CSV (docs/log_format.md): static points or a timed trajectory."""
    rows = [r for r in stream if r.strip() and not r.lstrip().startswith("#")]
    reader = csv.DictReader(rows, skipinitialspace=True)
    cols = [c.strip() for c in (reader.fieldnames or [])]
    reader.fieldnames = cols
    for need in ("x_m", "y_m", "z_m"):
        if need not in cols:
            raise LpsError(
                f"{source}: truth column {need} is missing (columns: {', '.join(cols)})",
                "static: name,x_m,y_m,z_m[,start_utc,end_utc]; trajectory: t_utc,x_m,y_m,z_m",
            )
    time_col = next((c for c in ("t_utc", "t_utc_ns") if c in cols), None)
    attitude = {"roll_deg", "pitch_deg", "yaw_deg"}
    allowed = {"x_m", "y_m", "z_m"} | (
        {time_col} | attitude if time_col else {"name", "start_utc", "end_utc"}
    )
    unknown = [c for c in cols if c not in allowed]
    if unknown:
        raise LpsError(
            f"{source}: unknown truth column {unknown[0]!r}",
            f"allowed with these columns: {', '.join(sorted(allowed))}",
        )
    if time_col is None and "name" not in cols:
        raise LpsError(f"{source}: a truth file needs a name column (static) or t_utc (trajectory)")
    points: list[TruthPoint] = []
    times: list[int] = []
    enu: list[list[float]] = []
    yaw: list[float] = []
    for i, row in enumerate(reader):
        where = f"{source}: row {i + 2}"
        if None in row or any(v is None for v in row.values()):
            raise LpsError(f"{where}: wrong number of fields", "one value per column")
        xyz = [_float(row[k], where, k) for k in ("x_m", "y_m", "z_m")]
        if time_col:
            times.append(parse_time_ns(row[time_col], where))
            enu.append(xyz)
            if "yaw_deg" in cols:
                yaw.append(_float(row["yaw_deg"], where, "yaw_deg"))
            continue
        name = row["name"].strip()
        if not name:
            raise LpsError(f"{where}: empty name")
        if any(p.name == name for p in points):
            raise LpsError(f"{where}: duplicate truth point {name!r}")
        start = row.get("start_utc", "").strip() if "start_utc" in row else ""
        end = row.get("end_utc", "").strip() if "end_utc" in row else ""
        if bool(start) != bool(end):
            raise LpsError(f"{where}: give both start_utc and end_utc, or neither")
        tp = TruthPoint(name, np.array(xyz))
        if start:
            tp.start_ns, tp.end_ns = parse_time_ns(start, where), parse_time_ns(end, where)
            if tp.end_ns <= tp.start_ns:
                raise LpsError(f"{where}: end_utc is not after start_utc")
        points.append(tp)
    if time_col:
        if len(times) < 2:
            raise LpsError(f"{source}: a trajectory needs at least 2 rows")
        t = np.array(times, dtype=np.int64)
        if np.any(np.diff(t) <= 0):
            raise LpsError(f"{source}: trajectory times must increase strictly")
        return TrajectoryTruth(t, np.array(enu), np.array(yaw) if yaw else None)
    if not points:
        raise LpsError(f"{source}: no truth points")
    windows = [p.start_ns is not None for p in points]
    if any(windows) and not all(windows):
        raise LpsError(f"{source}: give time windows for all points or for none")
    return StaticTruth(points)


def read_truth(path: str) -> StaticTruth | TrajectoryTruth:
    try:
        with open(path, encoding="utf-8", newline="") as f:
            return load_truth(f, path)
    except FileNotFoundError as err:
        raise LpsError(f"truth file {path} does not exist", "check the path") from err


# ---------------------------------------------------------------------------------------------
# Analyses


@dataclass
class GroupResult:
    name: str
    truth_m: NDArray | None
    fixes: Fixes
    errors_m: NDArray
    stats: ErrorStats


@dataclass
class Analysis:
    kind: str  # static, trajectory, line, precision
    groups: list[GroupResult] = field(default_factory=list)
    overall: ErrorStats | None = None
    line: LineStats | None = None
    fixes: Fixes | None = None
    truth: StaticTruth | TrajectoryTruth | None = None
    notes: list[str] = field(default_factory=list)
    heading_errors_deg: NDArray | None = None  # HDT - true heading, per fix with an HDT
    heading_t_ns: NDArray | None = None


def heading_stats(errors_deg: NDArray) -> dict[str, float]:
    """Mean, RMS and largest absolute heading error, degrees."""
    return {
        "n": int(len(errors_deg)),
        "mean_deg": float(np.mean(errors_deg)),
        "rms_deg": float(np.sqrt(np.mean(errors_deg**2))),
        "max_abs_deg": float(np.max(np.abs(errors_deg))),
    }


def analyze_static(fixes: Fixes, truth: StaticTruth) -> Analysis:
    """Per-position statistics (Tables 6-1 to 6-3)."""
    result = Analysis(kind="static", fixes=fixes, truth=truth)
    if len(fixes) == 0:
        raise LpsError("the log has no usable GGA fixes", "check `lps analyze` notes above")
    truth_xyz = np.array([p.position_m for p in truth.points])
    if truth.points[0].start_ns is not None:
        labels = np.full(len(fixes), -1)
        for k, p in enumerate(truth.points):
            inside = (fixes.t_ns >= p.start_ns) & (fixes.t_ns <= p.end_ns)
            labels[inside & (labels == -1)] = k
        outside = int(np.sum(labels == -1))
        if outside:
            result.notes.append(f"{outside} fixes outside every truth window were not used")
    else:
        dist = np.linalg.norm(fixes.enu_m[:, None, :] - truth_xyz[None, :, :], axis=2)
        labels = np.argmin(dist, axis=1)
        if len(truth.points) > 1:
            result.notes.append("fixes were assigned to the nearest truth point (no time windows)")
    used = labels >= 0
    for k, p in enumerate(truth.points):
        mask = labels == k
        if not np.any(mask):
            result.notes.append(f"no fixes for truth point {p.name}")
            continue
        group = fixes.select(mask)
        errors = group.enu_m - p.position_m
        result.groups.append(GroupResult(p.name, p.position_m, group, errors, error_stats(errors)))
    if not result.groups:
        raise LpsError("no fix falls in any truth window", "check the truth file's times (UTC)")
    all_err = np.concatenate([g.errors_m for g in result.groups])
    result.overall = error_stats(all_err)
    result.fixes = fixes.select(used)
    return result


def analyze_trajectory(fixes: Fixes, truth: TrajectoryTruth) -> Analysis:
    """Errors against a timed truth, interpolated linearly at each fix time."""
    result = Analysis(kind="trajectory", fixes=fixes, truth=truth)
    t = fixes.t_ns
    inside = (t >= truth.t_ns[0]) & (t <= truth.t_ns[-1])
    idx = np.clip(np.searchsorted(truth.t_ns, t), 1, len(truth.t_ns) - 1)
    gap = (truth.t_ns[idx] - truth.t_ns[idx - 1]) / NS_PER_S
    ok = inside & (gap <= MAX_TRUTH_GAP_S)
    dropped = len(t) - int(ok.sum())
    if dropped:
        result.notes.append(
            f"{dropped} fixes outside the truth's time span or across a truth gap "
            f"> {MAX_TRUTH_GAP_S:g} s were not used"
        )
    if not np.any(ok):
        raise LpsError(
            "no fix falls within the truth trajectory's time span",
            "check that the truth times are UTC and cover the log",
        )
    sel = fixes.select(ok)
    tt = (truth.t_ns - truth.t_ns[0]).astype(float)
    tf = (sel.t_ns - truth.t_ns[0]).astype(float)
    ref = np.column_stack([np.interp(tf, tt, truth.enu_m[:, k]) for k in range(3)])
    errors = sel.enu_m - ref
    stats = error_stats(errors)
    if truth.yaw_deg is not None and sel.heading_deg is not None:
        have = np.isfinite(sel.heading_deg)
        if np.any(have):
            yaw = np.interp(tf[have], tt, np.unwrap(np.radians(truth.yaw_deg)))
            true_heading = (90.0 - np.degrees(yaw)) % 360.0  # conventions.md: true heading
            err = (sel.heading_deg[have] - true_heading + 180.0) % 360.0 - 180.0
            result.heading_errors_deg = err
            result.heading_t_ns = sel.t_ns[have]
        else:
            result.notes.append("the truth has yaw_deg but the log has no HDT headings")
    result.groups.append(GroupResult("trajectory", None, sel, errors, stats))
    result.overall = stats
    result.fixes = sel
    return result


def analyze_line(fixes: Fixes) -> Analysis:
    line = line_deviation(fixes.enu_m, fixes.t_ns)
    return Analysis(kind="line", fixes=fixes, line=line)


def analyze_precision(fixes: Fixes) -> Analysis:
    """Without truth: scatter about the mean position (precision, not accuracy)."""
    if len(fixes) == 0:
        raise LpsError("the log has no usable GGA fixes", "check `lps analyze` notes above")
    mean = fixes.enu_m.mean(axis=0)
    errors = fixes.enu_m - mean
    stats = error_stats(errors)
    result = Analysis(kind="precision", fixes=fixes, overall=stats)
    result.groups.append(GroupResult("about the mean", mean, fixes, errors, stats))
    result.notes.append("no truth given: statistics are about the mean position (precision)")
    return result


# ---------------------------------------------------------------------------------------------
# Output


def _cm(v: float) -> str:
    return f"{v * 100:.2f}" if math.isfinite(v) else "-"


def format_analysis(a: Analysis) -> str:
    out: list[str] = []
    if a.kind == "line":
        s = a.line
        assert s is not None
        out.append("dynamic test: deviation from the least-squares line (as Table 6-4)")
        out.append(
            f"{'n':>6}{'duration s':>12}{'speed m/s':>11}"
            f"{'xy mean':>9}{'xy std':>8}{'xy max':>8}{'z mean':>8}{'z std':>8}{'z max':>8}  (cm)"
        )
        speed = f"{s.speed_m_s:.2f}" if math.isfinite(s.speed_m_s) else "-"
        out.append(
            f"{s.n:>6}{s.duration_s:>12.2f}{speed:>11}{_cm(s.xy_mean_m):>9}{_cm(s.xy_std_m):>8}"
            f"{_cm(s.xy_max_m):>8}{_cm(s.z_mean_m):>8}{_cm(s.z_std_m):>8}{_cm(s.z_max_m):>8}"
        )
        return "\n".join(out) + "\n"
    title = {
        "static": "static test per position (as Tables 6-1 to 6-3)",
        "trajectory": "errors against the truth trajectory",
        "precision": "precision about the mean position (no truth)",
    }[a.kind]
    out.append(title + "; errors in cm, CEP = median horizontal, R95 = 95 % horizontal")
    out.append(
        f"{'#':>3} {'position':<10}{'location (m)':>26}{'n':>6}"
        f"{'|ex|':>7}{'|ey|':>7}{'|ez|':>7}{'sx':>7}{'sy':>7}{'sz':>7}"
        f"{'mean':>7}{'CEP':>7}{'R95':>7}{'RMS':>7}"
    )
    rows = list(enumerate(a.groups, start=1))
    for i, g in rows:
        s = g.stats
        loc = "" if g.truth_m is None else ", ".join(f"{c:.2f}" for c in g.truth_m)
        out.append(
            f"{i:>3} {g.name:<10}{loc:>26}{s.n:>6}"
            + "".join(f"{_cm(v):>7}" for v in s.mean_abs_m)
            + "".join(f"{_cm(v):>7}" for v in s.std_m)
            + f"{_cm(s.mean_3d_m):>7}{_cm(s.cep_h_m):>7}{_cm(s.r95_h_m):>7}{_cm(s.rms_3d_m):>7}"
        )
    if a.overall is not None and len(a.groups) > 1:
        s = a.overall
        out.append(
            f"{'':>3} {'all':<10}{'':>26}{s.n:>6}"
            + "".join(f"{_cm(v):>7}" for v in s.mean_abs_m)
            + "".join(f"{_cm(v):>7}" for v in s.std_m)
            + f"{_cm(s.mean_3d_m):>7}{_cm(s.cep_h_m):>7}{_cm(s.r95_h_m):>7}{_cm(s.rms_3d_m):>7}"
        )
    if a.overall is not None:
        s = a.overall
        bias = ", ".join(_cm(v) for v in s.mean_m)
        out.append(
            f"overall: mean error (bias) x, y, z = {bias} cm; horizontal RMS {_cm(s.rms_h_m)} cm;"
            f" 3-D median {_cm(s.median_3d_m)}, R95 {_cm(s.r95_3d_m)}, max {_cm(s.max_3d_m)} cm"
        )
    if a.heading_errors_deg is not None and len(a.heading_errors_deg):
        h = heading_stats(a.heading_errors_deg)
        out.append(
            f"heading (HDT - truth): n {h['n']}, mean {h['mean_deg']:.4f}, RMS {h['rms_deg']:.4f},"
            f" max {h['max_abs_deg']:.4f} deg"
        )
    return "\n".join(out) + "\n"


def analysis_json(a: Analysis) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": a.kind, "notes": a.notes}
    if a.fixes is not None:
        out["fixes"] = len(a.fixes)
        out["excluded_sentences"] = dict(a.fixes.counts)
    out["groups"] = [
        {
            "name": g.name,
            **({"truth_m": g.truth_m.tolist()} if g.truth_m is not None else {}),
            "stats": g.stats.as_json(),
        }
        for g in a.groups
    ]
    if a.overall is not None:
        out["overall"] = a.overall.as_json()
    if a.line is not None:
        out["line"] = a.line.as_json()
    if a.heading_errors_deg is not None and len(a.heading_errors_deg):
        out["heading"] = heading_stats(a.heading_errors_deg)
    return out


# ---------------------------------------------------------------------------------------------
# Plots (PNG, matplotlib's Agg backend, imported only when plotting)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str) -> None:
    with atomic_write(path, binary=True) as f:
        fig.savefig(f, format="png", dpi=110)


def _finish(fig: Any, ax: Any, title: str, path: str, paths: list[str]) -> None:
    """The common end of every plot: grid, legend, title, atomic save, close."""
    import matplotlib.pyplot as plt

    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    _save(fig, path)
    paths.append(path)
    plt.close(fig)


def plot_analysis(a: Analysis, directory: str, beacon_map: BeaconMap | None = None) -> list[str]:
    """Trajectory, error scatter (Figures 6-4/6-5) and error over time; returns the paths."""
    if not os.path.isdir(directory):
        raise LpsError(f"plot directory {directory} does not exist", "create it first")
    plt = _pyplot()
    paths: list[str] = []
    assert a.fixes is not None
    t0 = int(a.fixes.t_ns.min()) if len(a.fixes) else 0
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig, ax = plt.subplots(figsize=(7, 6))
    for i, g in enumerate(a.groups or [None]):
        fx = g.fixes if g is not None else a.fixes
        label = g.name if g is not None and len(a.groups) > 1 else "fixes"
        ax.plot(
            fx.enu_m[:, 0], fx.enu_m[:, 1], ".", ms=2, color=colors[i % len(colors)], label=label
        )
    if isinstance(a.truth, StaticTruth):
        for p in a.truth.points:
            ax.plot(p.position_m[0], p.position_m[1], "kx", ms=8)
            ax.annotate(p.name, p.position_m[:2], textcoords="offset points", xytext=(4, 4))
    elif isinstance(a.truth, TrajectoryTruth):
        ax.plot(a.truth.enu_m[:, 0], a.truth.enu_m[:, 1], "k-", lw=0.8, label="truth")
    if a.line is not None:
        s = a.line
        ends = np.array([s.along_m.min(), s.along_m.max()])
        xy = s.centre_m[:2] + ends[:, None] * s.direction
        ax.plot(xy[:, 0], xy[:, 1], "k-", lw=1, label="least-squares line")
    if beacon_map is not None:
        pos = beacon_map.positions_m()
        ax.plot(pos[:, 0], pos[:, 1], "r^", ms=7, label="beacons")
        for b in beacon_map.beacons:
            ax.annotate(
                b.name or str(b.id),
                b.position_m[:2],
                textcoords="offset points",
                xytext=(4, -10),
                color="r",
            )
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    _finish(fig, ax, "trajectory", os.path.join(directory, "trajectory.png"), paths)

    if a.groups:
        fig, ax = plt.subplots(figsize=(6, 6))
        for i, g in enumerate(a.groups):
            ax.plot(
                g.errors_m[:, 0] * 100,
                g.errors_m[:, 1] * 100,
                ".",
                ms=3,
                color=colors[i % len(colors)],
                label=g.name,
            )
            bias = g.errors_m.mean(axis=0) * 100  # the group's mean error (its bias)
            ax.plot(bias[0], bias[1], "P", ms=10, mec="k", color=colors[i % len(colors)])
        if a.overall is not None:
            circle = plt.Circle((0, 0), a.overall.cep_h_m * 100, fill=False, ls="--", color="k")
            ax.add_patch(circle)
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0, color="k", lw=0.5)
        ax.set_xlabel("x error (cm)")
        ax.set_ylabel("y error (cm)")
        ax.set_aspect("equal", adjustable="datalim")
        _finish(
            fig,
            ax,
            "error in x and y (+: mean per position; dashed: CEP)",
            os.path.join(directory, "error_scatter.png"),
            paths,
        )

    fig, ax = plt.subplots(figsize=(8, 4))
    if a.line is not None:
        t = (a.fixes.t_ns - t0) / NS_PER_S
        ax.plot(t, a.line.xy_deviation_m * 100, ".", ms=3, label="xy deviation")
        ax.plot(t, a.line.z_deviation_m * 100, ".", ms=3, label="z deviation")
        ax.set_ylabel("deviation from the line (cm)")
    else:
        for k, axis in enumerate("xyz"):
            t_all = np.concatenate([(g.fixes.t_ns - t0) / NS_PER_S for g in a.groups])
            e_all = np.concatenate([g.errors_m[:, k] for g in a.groups]) * 100
            ax.plot(t_all, e_all, ".", ms=2, color=colors[k], label=f"{axis} error")
        ax.set_ylabel("error (cm)")
    ax.set_xlabel("time since the first fix (s)")
    _finish(fig, ax, "error over time", os.path.join(directory, "error_time.png"), paths)

    if a.heading_errors_deg is not None and a.heading_t_ns is not None and len(a.heading_t_ns):
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.plot((a.heading_t_ns - t0) / NS_PER_S, a.heading_errors_deg, ".", ms=2, label="HDT")
        ax.set_ylabel("heading error (deg)")
        ax.set_xlabel("time since the first fix (s)")
        _finish(fig, ax, "heading error", os.path.join(directory, "heading_time.png"), paths)
    return paths


# ---------------------------------------------------------------------------------------------
# CLI


def parse_point(text: str) -> NDArray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise LpsError(f"--point {text!r} is not x,y,z", "ENU metres, e.g. --point 10.46,8.47,1.35")
    return np.array(values)


def resolve_origin(log: Log, beacon_map: BeaconMap | None) -> tuple[GeodeticPoint, list[str]]:
    notes: list[str] = []
    header_origin = None
    if log.header is not None and "origin" in log.header:
        header_origin = parse_origin(log.header["origin"], "log header")
    if beacon_map is not None:
        if header_origin is not None and header_origin != beacon_map.origin:
            notes.append("the map's origin differs from the log header's; using the map's")
        return beacon_map.origin, notes
    if header_origin is None:
        raise LpsError(
            "no origin for the ENU frame: the log header has none",
            "pass --map BEACON_MAP.yaml (its origin defines x, y, z)",
        )
    return header_origin, notes


def parse_qualities(text: str | None) -> set[int] | None:
    if not text:
        return None
    try:
        values = {int(v) for v in text.split(",")}
    except ValueError:
        values = set()
    if not values or any(v < 1 or v > 9 for v in values):
        raise LpsError(
            f"--quality {text!r} is not a list of GGA qualities 1-9", "e.g. --quality 4,5"
        )
    return values


def run(args: argparse.Namespace) -> int:
    modes = sum(x is not None and x is not False for x in (args.truth, args.point, args.line))
    if modes > 1:
        raise LpsError("give one of --truth, --point, --line", "they are different analyses")
    point = parse_point(args.point) if args.point else None
    log = read_log_file(args.log)
    beacon_map = read_beacon_map(args.map) if args.map else None
    origin, notes = resolve_origin(log, beacon_map)
    truth = read_truth(args.truth) if args.truth else None
    fixes = extract_fixes(log, LocalFrame(origin), parse_qualities(args.quality))
    for problem in log.problems() + notes:
        print(f"lps: warning: {problem}", file=sys.stderr)
    for reason, count in sorted(fixes.counts.items()):
        if reason != "other sentences":
            print(f"lps: note: {count} x {reason}", file=sys.stderr)
    if len(fixes) == 0:
        raise LpsError(
            f"{args.log}: no usable GGA fixes ({len(log.records)} sentences read)",
            "is the unit outputting GGA with a fix? see the notes above",
        )
    if point is not None:
        analysis = analyze_static(fixes, StaticTruth([TruthPoint("point", point)]))
    elif isinstance(truth, StaticTruth):
        analysis = analyze_static(fixes, truth)
    elif isinstance(truth, TrajectoryTruth):
        analysis = analyze_trajectory(fixes, truth)
    elif args.line:
        analysis = analyze_line(fixes)
    else:
        analysis = analyze_precision(fixes)
    for note in analysis.notes:
        print(f"lps: note: {note}", file=sys.stderr)
    sys.stdout.write(format_analysis(analysis))
    if args.json:
        with atomic_write(args.json) as f:
            json.dump(analysis_json(analysis), f, indent=1)
            f.write("\n")
    if args.plots:
        for path in plot_analysis(analysis, args.plots, beacon_map):
            print(f"wrote {path}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "analyze",
        help="position error statistics and plots from a log (thesis Tables 6-1 to 6-4)",
        description="Statistics of GGA fixes in an `lps log` file (docs/log_format.md) against "
        "a truth point, a truth file, or a least-squares line.",
    )
    p.add_argument("log", help="log file from `lps log` (JSON Lines) or a plain NMEA capture")
    p.add_argument("--truth", help="truth CSV: static points or a timed trajectory")
    p.add_argument("--point", help="static test at one known position x,y,z (ENU m)")
    p.add_argument("--line", action="store_true", help="dynamic test: deviation from a line")
    p.add_argument("--map", help="beacon map: its origin defines ENU (else the log header's)")
    p.add_argument("--quality", help="use only these GGA qualities, e.g. 4,5 (default: all fixes)")
    p.add_argument("--plots", metavar="DIR", help="write trajectory/error PNGs into DIR")
    p.add_argument("--json", help="write the statistics as JSON")
    p.set_defaults(func=run)
