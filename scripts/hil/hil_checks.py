"""make hil's checks: what the VM sent back (framed step output, lpsd's NMEA) into pass/fail.

Pure functions over text, so tests/python/test_hil_checks.py runs them on a recorded transcript
without a VM. The blink code is decoded by lps.beacon.decode_sim_output, the same decoder the sim
backend's tests use: the kernel's gpio_value trace is turned into the sim backend's records.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import pynmea2
import yaml
from lps import beacon
from lps.codebook import Codebook
from lps.errors import LpsError

BEGIN = re.compile(r"^@@hil begin (\S+)$")
END = re.compile(r"^@@hil end (\S+) rc=(\d+)(?: t=([\d.]+)-([\d.]+))?$")
VIMC_CAMERA = "platform/vimc.0 Sensor B"


@dataclass
class Step:
    name: str
    rc: int | None  # None: the step never finished (the VM died or timed out inside it)
    output: str
    uptime_s: tuple[float, float] | None = None  # the VM's uptime at the step's start and end


@dataclass
class Check:
    name: str
    ok: bool
    detail: str
    data: dict = field(default_factory=dict)


def parse_transcript(text: str) -> tuple[dict[str, Step], bool]:
    """The steps of init.sh's report port, and whether the VM reached its end marker."""
    steps: dict[str, Step] = {}
    current: str | None = None
    lines: list[str] = []
    done = False
    for raw in text.replace("\r\n", "\n").split("\n"):
        line = raw.rstrip("\r")
        if m := BEGIN.match(line):
            if current is not None:  # a step cut off by another: keep what it printed
                steps[current] = Step(current, None, "\n".join(lines))
            current, lines = m.group(1), []
        elif (m := END.match(line)) and current == m.group(1):
            times = (float(m.group(3)), float(m.group(4))) if m.group(3) else None
            steps[current] = Step(current, int(m.group(2)), "\n".join(lines), times)
            current = None
        elif line == "@@hil done":
            done = True
        elif current is not None:
            lines.append(line)
    if current is not None:
        steps[current] = Step(current, None, "\n".join(lines).rstrip("\n"))
    return steps, done


def gpio_base(debugfs_line: str) -> int:
    """The chip's first global GPIO number from /sys/kernel/debug/gpio ("GPIOs 512-543")."""
    m = re.search(r"GPIOs (\d+)-(\d+)", debugfs_line)
    if not m:
        raise LpsError(f"no 'GPIOs N-M' in {debugfs_line!r}", "is debugfs mounted in the VM?")
    return int(m.group(1))


def trace_to_records(trace: str, base: int) -> list[tuple[int, int, int]]:
    """`<seconds> <gpio> <value>` gpio_value trace lines -> beacond's sim records.

    The sim backend writes every line's initial level at one timestamp, then one record per
    change; the kernel traces every line of every bulk set. The first value of each line becomes
    its initial record (at the first timestamp), and only changes are kept after it.
    """
    events = []
    for number, line in enumerate(trace.splitlines(), 1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 3 or parts[2] not in ("0", "1"):
            raise LpsError(f"gpio trace line {number}: {line!r}", "expected '<s> <gpio> <0|1>'")
        sec, _, frac = parts[0].partition(".")
        t_ns = int(sec) * 1_000_000_000 + int((frac + "000000000")[:9])
        events.append((t_ns, int(parts[1]) - base, int(parts[2])))
    if not events:
        raise LpsError("the gpio trace is empty", "did beacond set any line?")
    t0 = events[0][0]
    level: dict[int, int] = {}
    initial, changes = [], []
    for t, off, v in events:
        if off not in level:
            initial.append((t0, off, v))
        elif level[off] != v:
            changes.append((max(t, t0 + 1), off, v))
        level[off] = v
    return initial + changes


def fit_chip_period(records: list[tuple[int, int, int]], nominal_ns: float) -> dict:
    """Least-squares chip period from the edge times (each a whole number of chips after the
    first edge), with the residuals: how late or early each edge came against that grid."""
    t_first = records[0][0]
    edges = sorted({t for t, _, _ in records if t > t_first})
    if len(edges) < 3:
        raise LpsError("fewer than 3 edges in the gpio trace", "run beacond longer")
    t_ref = edges[0]
    xs = [t - t_ref for t in edges]
    # Chip numbers from the current estimate over a window that doubles each pass: a rate error
    # cannot slip the rounding by a chip before the window has measured it. The grid's phase is
    # the circular mean of the edges' phases, so one late edge (the first, say) cannot shift
    # the rounding of all the others.
    period, window = nominal_ns, 0.5e9
    while True:
        inside = [x for x in xs if x <= window]
        c = sum(math.cos(2 * math.pi * x / period) for x in inside)
        s = sum(math.sin(2 * math.pi * x / period) for x in inside)
        offset = math.atan2(s, c) / (2 * math.pi) * period
        pairs = [(round((x - offset) / period), x) for x in inside]
        n = len(pairs)
        k_mean = sum(k for k, _ in pairs) / n
        x_mean = sum(x for _, x in pairs) / n
        den = sum((k - k_mean) ** 2 for k, _ in pairs)
        if den > 0:
            period = sum((k - k_mean) * (x - x_mean) for k, x in pairs) / den
            offset = x_mean - period * k_mean
        if window >= xs[-1]:
            break
        window *= 2
    # Once more with only the edges close to the grid (three times the median distance): the
    # late wake-ups, milliseconds late under TCG and never early, would pull the line.
    ks = [round((x - offset) / period) for x in xs]
    dist = [abs(x - offset - k * period) for k, x in zip(ks, xs, strict=True)]
    limit = max(3 * sorted(dist)[len(dist) // 2], 100e3)
    pairs = [(k, x) for k, x, d in zip(ks, xs, dist, strict=True) if d <= limit]
    if len(pairs) >= 3:
        k_mean = sum(k for k, _ in pairs) / len(pairs)
        x_mean = sum(x for _, x in pairs) / len(pairs)
        den = sum((k - k_mean) ** 2 for k, _ in pairs)
        if den > 0:
            period = sum((k - k_mean) * (x - x_mean) for k, x in pairs) / den
            offset = x_mean - period * k_mean
    residuals = sorted(abs(x - offset - k * period) for k, x in zip(ks, xs, strict=True))
    return {
        "chip_period_ns": period,
        "error_ppm": (period - nominal_ns) / nominal_ns * 1e6,
        "edges": len(edges),
        "span_s": (edges[-1] - t_ref) / 1e9,
        "residual_p50_us": residuals[len(residuals) // 2] / 1e3,
        "residual_p99_us": residuals[min(len(residuals) - 1, int(0.99 * len(residuals)))] / 1e3,
        "residual_max_us": residuals[-1] / 1e3,
        "grid_offset_ns": offset,  # the grid's chip 0, relative to the first edge
    }


def snap_first_edge(records: list[tuple[int, int, int]], fit: dict) -> list[tuple[int, int, int]]:
    """The records with the first edge moved onto the fitted chip grid.

    decode_sim_output samples mid-chip counting from the first edge, which the sim backend
    writes on time; under TCG the first edge can come half a chip late (beacond's first wake-up),
    and every later sample would then sit on a chip boundary. The other edges keep their times.
    """
    t_first = records[0][0]
    t_edge = min(t for t, _, _ in records if t > t_first)
    period, offset = fit["chip_period_ns"], fit["grid_offset_ns"]
    # Edges are never early (absolute deadlines): the first one's chip starts at the grid point
    # at or before it.
    phase = offset % period
    snapped = max(t_first + 1, round(t_edge + (phase - period if phase > 0 else 0.0)))
    return [((snapped if t == t_edge else t), line, v) for t, line, v in records]


def check_blink(steps: dict[str, Step], config_path: Path, book: Codebook | None = None) -> Check:
    """beacond on gpio-sim: every configured line blinks its ID at the configured chip period."""
    config = yaml.safe_load(config_path.read_text())
    expected = {b["line"]: b["id"] for b in config["beacons"]}
    timing = config["timing"]
    nominal = timing["frames_per_chip"] / timing["camera_fps"] * 1e9
    trace, base = steps.get("gpio_trace"), steps.get("gpio_base")
    if trace is None or trace.rc != 0 or base is None:
        return Check("beacond_blink_code", False, "no gpio trace came back")
    try:
        records = trace_to_records(trace.output, gpio_base(base.output))
        active_low = bool(config["gpio"].get("active_low", False))
        fit = fit_chip_period(records, nominal)
        decoded = beacon.decode_sim_output(
            snap_first_edge(records, fit), round(nominal), book, active_low=active_low
        )
    except LpsError as e:
        return Check("beacond_blink_code", False, str(e))
    decoded_ids = {line: decoded.get(line) for line in expected}
    # The period fitted to every edge must be the configured one (absolute deadlines: no drift),
    # and most edges must sit on the chip grid. Single edges come late by up to a chip or so
    # under TCG (beacond's own lateness figures say so), which the decoder's majority absorbs.
    ok = (
        decoded_ids == expected
        and abs(fit["error_ppm"]) < 1000
        and fit["residual_p50_us"] < nominal / 8e3
    )
    detail = (
        f"decoded {decoded_ids} (expected {expected}); chip period {fit['chip_period_ns']:.0f} ns "
        f"({fit['error_ppm']:+.0f} ppm of {nominal:.0f}) over {fit['edges']} edges, "
        f"{fit['span_s']:.1f} s; edge residual p50 {fit['residual_p50_us']:.0f} us, "
        f"p99 {fit['residual_p99_us']:.0f} us, max {fit['residual_max_us']:.0f} us"
    )
    data = {"decoded": {str(k): v for k, v in decoded_ids.items()}, **fit}
    return Check("beacond_blink_code", ok, detail, data)


def parse_sim_values(text: str) -> dict[int, int]:
    """`0=0 1=0 ...` (init.sh's sim_values: gpio-sim's sim_gpioN/value) -> {offset: value}."""
    return {int(k): int(v) for k, v in re.findall(r"(\d+)=([01])\b", text)}


def check_sim_values(steps: dict[str, Step], config_path: Path) -> list[Check]:
    config = yaml.safe_load(config_path.read_text())
    lines = sorted(b["line"] for b in config["beacons"])
    dark = int(bool(config["gpio"].get("active_low", False)))
    checks = []
    for name in ("gpio_values_before", "gpio_values_after"):
        s = steps.get(name)
        values = parse_sim_values(s.output) if s else {}
        ok = s is not None and s.rc == 0 and len(values) == 32
        ok = ok and all(values[line] == dark for line in lines)
        checks.append(Check(name, ok, f"gpio-sim values {values}", {"values": values}))
    s = steps.get("gpio_steady")
    during, after = {}, {}
    if s is not None:
        for line in s.output.splitlines():
            if line.startswith("during:"):
                during = parse_sim_values(line)
            elif line.startswith("after:"):
                after = parse_sim_values(line)
    consumers = re.findall(r"line +(\d+):.*\"beacond\" +output", s.output if s else "")
    ok = (
        s is not None
        and s.rc == 0
        and all(during.get(line) == 1 - dark for line in lines)
        and all(v == dark for off, v in during.items() if off not in lines)
        and all(after.get(line) == dark for line in lines)
        and sorted(int(c) for c in consumers) == lines
        and "every line to its safe state" in s.output  # beacond's SIGTERM path
    )
    lit = [off for off, v in during.items() if v != dark]
    checks.append(
        Check(
            "gpio_steady",
            ok,
            f"steady mode: lines lit {lit} (expected {lines}), held by consumer beacond: "
            f"{sorted(int(c) for c in consumers)}; after SIGTERM "
            f"{'all dark' if after and all(v == dark for v in after.values()) else after}",
        )
    )
    return checks


def nmea_checksum_ok(sentence: str) -> bool:
    if not sentence.startswith("$") or len(sentence) < 4 or sentence[-3] != "*":
        return False
    x = 0
    for c in sentence[1:-3]:
        x ^= ord(c)
    return f"{x:02X}" == sentence[-2:].upper()


def check_nmea(text: str, lpsd_step: Step | None) -> Check:
    """lpsd's NMEA as the host read it from the VM's second UART."""
    sentences = [s.strip() for s in text.replace("\r", "\n").split("\n") if s.strip()]
    bad_checksum = [s for s in sentences if not nmea_checksum_ok(s)]
    counts: dict[str, int] = {}
    unparsed, gga_fixes, gga_times = [], 0, []
    for s in sentences:
        if not nmea_checksum_ok(s):
            continue
        try:
            msg = pynmea2.parse(s, check=True)
        except pynmea2.ParseError as e:
            # Proprietary sentences pynmea2 does not know (PLPS) are counted, not failed.
            if s.startswith("$P"):
                counts[s[1:5]] = counts.get(s[1:5], 0) + 1
                continue
            unparsed.append(f"{s} ({e})")
            continue
        # pynmea2 converts a typed field when it is read and hands back the raw text when the
        # conversion fails: every typed, non-empty field must convert.
        bad = [
            f[1]
            for i, f in enumerate(msg.fields)
            if len(f) > 2
            and i < len(msg.data)
            and msg.data[i]
            and isinstance(getattr(msg, f[1]), str)
        ]
        if bad:
            unparsed.append(f"{s} (fields {bad} do not convert)")
            continue
        kind = getattr(msg, "sentence_type", None) or type(msg).__name__
        counts[kind] = counts.get(kind, 0) + 1
        if kind == "GGA":
            gga_times.append(msg.timestamp)
            gga_fixes += int(msg.gps_qual or 0) > 0
    # The link is under test, not the solution: lpsd's synthetic camera runs far behind real
    # time under TCG, so how many epochs have a fix depends on the machine's load (reported).
    ok = (
        lpsd_step is not None
        and lpsd_step.rc == 0
        and not bad_checksum
        and not unparsed
        and counts.get("GGA", 0) >= 2
        and gga_times == sorted(set(gga_times))
    )
    detail = (
        f"{len(sentences)} sentences {counts}, {gga_fixes} GGA with a fix, "
        f"{len(bad_checksum)} bad checksums, {len(unparsed)} unparsable"
    )
    if gga_times != sorted(set(gga_times)):
        detail += "; GGA times not increasing"
    if lpsd_step is None or lpsd_step.rc != 0:
        detail += f"; lpsd rc={lpsd_step.rc if lpsd_step else None}"
    if bad_checksum or unparsed:
        detail += f"; first bad: {(bad_checksum + unparsed)[0]!r}"
    data = {"sentences": len(sentences), "counts": counts, "gga_with_fix": gga_fixes}
    return Check("lpsd_nmea_serial", ok, detail, data)


def _json_line(text: str) -> dict | None:
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                continue
    return None


def check_camera(steps: dict[str, Step], capture_n: int) -> list[Check]:
    checks = []
    s = steps.get("camera_list")
    ok = s is not None and s.rc == 0 and f"'{VIMC_CAMERA}'" in s.output
    checks.append(
        Check("camera_list", ok, (s.output.strip() if s else "missing")[:400] or "no output")
    )
    s = steps.get("camera_capture")
    j = _json_line(s.output) if s else None
    ok = (
        s is not None
        and s.rc == 0
        and j is not None
        and j.get("frames") == capture_n
        and j.get("timestamps_increasing") is True
        and j.get("camera") == VIMC_CAMERA
    )
    checks.append(
        Check("camera_capture", ok, str(j or (s.output if s else "missing"))[:400], j or {})
    )
    s = steps.get("camera_bad_mode")
    want = "has no sensor mode 1456x96 8-bit; available modes: "
    # ... and leaves the camera released (an acquired camera makes libcamera complain when
    # the manager stops).
    ok = (
        s is not None
        and s.rc == 1
        and want in s.output
        and "1920x1080 8-bit" in s.output
        and "Removing camera while still in use" not in s.output
    )
    checks.append(Check("camera_bad_mode", ok, (s.output.strip() if s else "missing")[:400]))
    s = steps.get("camera_gtest")
    vimc_tests = re.findall(
        r"\[ +(OK|SKIPPED|FAILED) +\] (LibcameraSourceVimc\.\w+)", s.output if s else ""
    )
    passed = [t for r, t in vimc_tests if r == "OK"]
    ok = s is not None and s.rc == 0 and len(passed) >= 3 and len(passed) == len(vimc_tests)
    summary = re.findall(r"\[ +(?:PASSED|FAILED|SKIPPED) +\].*", s.output if s else "")
    checks.append(
        Check("camera_gtest", ok, f"vimc tests {vimc_tests}; {'; '.join(summary)}", {"ok": passed})
    )
    s = steps.get("lpsd_vimc")
    summary_json = None
    if s is not None:
        for line in s.output.splitlines():
            if line.startswith("lpsd: summary "):
                summary_json = _json_line(line[len("lpsd: summary ") :])
    frames = (summary_json or {}).get("frames", 0)
    ok = s is not None and s.rc == 0 and frames > 0
    checks.append(
        Check(
            "lpsd_vimc_pipeline",
            ok,
            f"lpsd on vimc (frame differencing, detection): {summary_json}"
            if summary_json
            else (s.output[-400:] if s else "missing"),
            summary_json or {},
        )
    )
    return checks


def step_checks(steps: dict[str, Step], names: list[str]) -> list[Check]:
    out = []
    for name in names:
        s = steps.get(name)
        ok = s is not None and s.rc == 0
        detail = "missing" if s is None else f"rc={s.rc}: {s.output.strip()[-300:]}"
        out.append(Check(name, ok, detail))
    return out
