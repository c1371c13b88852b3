"""The beacon bench test: run lps-beacon-bench on a replay or scenario and judge each beacon.

Library first: `run_bench()` returns lps-beacon-bench's JSON report, `evaluate()` turns it and
the expected IDs into one row per beacon (seen, ID ok, chip period within tolerance, bright
enough), `format_table()` prints them. `lps beacon bench` (lps.beacon) is the CLI over these.
docs/host_tools.md, "Bench-testing beacons", describes the method and the report.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from lps.errors import LpsError

BINARY = "lps-beacon-bench"
DEFAULT_PPM_TOLERANCE = 100.0  # docs/blink_code.md: beacons keep time to +-100 ppm
REPO_ROOT = Path(__file__).resolve().parents[2]


def find_binary() -> Path:
    """LPS_BUILD_DIR/bin, else the repository's build/bin, else PATH."""
    candidates = []
    if os.environ.get("LPS_BUILD_DIR"):
        candidates.append(Path(os.environ["LPS_BUILD_DIR"]) / "bin" / BINARY)
    candidates.append(REPO_ROOT / "build" / "bin" / BINARY)
    for path in candidates:
        if path.is_file():
            return path
    found = shutil.which(BINARY)
    if found:
        return Path(found)
    raise LpsError(
        f"{BINARY} not found (looked in {', '.join(str(c.parent) for c in candidates)} and PATH)",
        "build it (`make build`) or set LPS_BUILD_DIR to the build directory",
    )


def run_bench(
    replay: str | None = None,
    scenario: str | None = None,
    options: dict[str, float] | None = None,
    binary: Path | None = None,
) -> dict:
    """Runs lps-beacon-bench; options are its `--name value` flags (camera_fps, seconds, ...)."""
    if (replay is None) == (scenario is None):
        raise LpsError("give a replay or a scenario (one)", "--replay FILE.lpsr or --scenario FILE")
    source = replay if replay is not None else scenario
    if not Path(source).is_file():
        raise LpsError(f"{source}: no such file", "check the path")
    cmd = [str(binary or find_binary())]
    cmd += ["--replay", replay] if replay is not None else ["--scenario", scenario]
    for name, value in (options or {}).items():
        if value is not None:
            cmd += [f"--{name.replace('_', '-')}", str(value)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        lines = [line for line in proc.stderr.splitlines() if line.startswith(BINARY)]
        message = lines[0] if lines else proc.stderr.strip() or f"exit {proc.returncode}"
        raise LpsError(message, f"`{' '.join(cmd)}` exited with {proc.returncode}")
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError as err:
        raise LpsError(f"{BINARY} printed no JSON report: {err}") from err


def parse_expect(text: str) -> list[int]:
    """`0,1,2` or with inclusive ranges `0:3,17` -> sorted unique IDs."""
    ids: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if ":" in part:
                lo, hi = (int(x) for x in part.split(":", 1))
                if hi < lo:
                    raise ValueError
                ids.update(range(lo, hi + 1))
            else:
                ids.add(int(part))
        except ValueError:
            raise LpsError(
                f"--expect: {part!r} is not an ID or a range", "e.g. --expect 0,1,2 or 0:3,17"
            ) from None
    if not ids or min(ids) < 0:
        raise LpsError(f"--expect {text!r}: no IDs", "e.g. --expect 0,1,2")
    return sorted(ids)


@dataclass
class Row:
    """One beacon's verdict. `reasons` names what failed (empty when it passed)."""

    id: int
    expected: bool
    seen: bool = False
    id_ok: bool = False
    chip_period_ns: float | None = None
    error_ppm: float | None = None
    period_ok: bool = False
    period_resolved: bool = False
    brightness_dn: float | None = None
    brightness_ok: bool = False
    reasons: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.reasons


def evaluate(
    report: dict,
    expected: list[int],
    chip_period_ns: float | None = None,
    ppm_tolerance: float = DEFAULT_PPM_TOLERANCE,
    min_brightness_dn: float = 0.0,
) -> list[Row]:
    """One row per expected ID, then one per unexpected ID and per undecoded modulated track."""
    reference = float(chip_period_ns or report["configured"]["chip_period_ns"])
    beacons = {b["id"]: b for b in report.get("beacons", [])}
    rows = []
    for beacon_id in sorted(set(expected) | set(beacons)):
        row = Row(beacon_id, beacon_id in expected)
        b = beacons.get(beacon_id)
        if b is None:
            row.reasons.append("not seen")
            rows.append(row)
            continue
        row.seen = b.get("observations", 0) > 0
        # One track held the ID all along: it never re-decoded to another ID and was re-acquired.
        row.id_ok = b.get("tracks", 0) == 1
        period = b.get("chip_period", {})
        if "measured_ns" in period:
            row.chip_period_ns = period["measured_ns"]
            row.error_ppm = 1e6 * (row.chip_period_ns - reference) / reference
            row.period_ok = abs(row.error_ppm) <= ppm_tolerance
            # The decode-drift fallback (short exposures) may not resolve the tolerance at all.
            resolution = period.get("resolution_ppm", period.get("sigma_ppm", 0.0))
            row.period_resolved = resolution <= ppm_tolerance
            row.period_ok = row.period_ok and row.period_resolved
        row.brightness_dn = b.get("amplitude_dn")
        row.brightness_ok = row.brightness_dn is not None and row.brightness_dn >= min_brightness_dn
        if not row.expected:
            row.reasons.append("unexpected ID")
        if not row.seen:
            row.reasons.append("no observations")
        if not row.id_ok:
            row.reasons.append(f"ID held by {b.get('tracks', 0)} tracks")
        if row.error_ppm is None:
            row.reasons.append("chip period not measured")
        elif not row.period_resolved:
            row.reasons.append(
                f"chip period unresolved (+-{resolution:.0f} ppm > {ppm_tolerance:g}; "
                "record with a long exposure or for longer)"
            )
        elif not row.period_ok:
            row.reasons.append(f"chip period {row.error_ppm:+.0f} ppm (> {ppm_tolerance:g})")
        if not row.brightness_ok:
            row.reasons.append(f"brightness below {min_brightness_dn:g} DN")
        rows.append(row)
    return rows


def format_table(rows: list[Row], report: dict) -> str:
    def mark(ok: bool) -> str:
        return "ok" if ok else "FAIL"

    header = (
        f"{'id':>5}  {'seen':>4}  {'ID':>4}  {'chip period ns':>15}  {'error ppm':>9}  "
        f"{'':>4}  {'brightness DN':>13}  verdict"
    )
    lines = [header]
    for r in rows:
        period = f"{r.chip_period_ns:15.1f}" if r.chip_period_ns is not None else f"{'-':>15}"
        ppm = f"{r.error_ppm:+9.1f}" if r.error_ppm is not None else f"{'-':>9}"
        bright = f"{r.brightness_dn:13.1f}" if r.brightness_dn is not None else f"{'-':>13}"
        verdict = "PASS" if r.passed else "FAIL: " + "; ".join(r.reasons)
        lines.append(
            f"{r.id:>5}  {'yes' if r.seen else 'no':>4}  {mark(r.id_ok):>4}  {period}  {ppm}  "
            f"{mark(r.period_ok):>4}  {bright}  {verdict}"
        )
    for t in report.get("unidentified", []):
        lines.append(
            f"    ?  modulated track {t['track']} at ({t['x_px']:.1f}, {t['y_px']:.1f}) px never "
            "decoded: FAIL"
        )
    totals = report.get("totals", {})
    lines.append(
        f"{totals.get('frames', 0)} frames, {report.get('duration_s', 0):.2f} s, configured chip "
        f"period {report['configured']['chip_period_ns']} ns"
    )
    return "\n".join(lines)


def passed(rows: list[Row], report: dict) -> bool:
    return all(r.passed for r in rows) and not report.get("unidentified")


def add_arguments(parser) -> None:
    """The bench options of `lps beacon bench` (--chip-period-ns is shared with decode-sim)."""
    g = parser.add_argument_group("bench (lps beacon bench)")
    g.add_argument("--replay", help="bench: a replay file (.lpsr) of the bench")
    g.add_argument("--scenario", help="bench: a scenario (YAML) rendered by the simulator")
    g.add_argument("--expect", help="bench: the IDs on the bench, e.g. 0,1,2 or 0:3,17")
    g.add_argument(
        "--ppm-tolerance",
        type=float,
        default=DEFAULT_PPM_TOLERANCE,
        help="bench: allowed chip-period error (default %(default)g ppm)",
    )
    g.add_argument(
        "--min-brightness-dn",
        type=float,
        default=0.0,
        help="bench: minimum fitted amplitude, DN",
    )
    g.add_argument("--seconds", type=float, help="bench: stop after this much of the source")
    for name in ("camera-fps", "frames-per-chip", "dn-per-e", "read-noise-e", "black-level-dn"):
        g.add_argument(f"--{name}", type=float, help="bench, replay only: as lps-beacon-bench's")
    g.add_argument("--json", action="store_true", help="bench: print the raw report instead")


def run_cli(args) -> int:
    if not args.expect:
        raise LpsError("lps beacon bench needs --expect", "e.g. --expect 0,1,2")
    expected = parse_expect(args.expect)
    options = {"seconds": args.seconds}
    for name in ("camera_fps", "frames_per_chip", "dn_per_e", "read_noise_e", "black_level_dn"):
        value = getattr(args, name)
        if value is not None:
            options[name] = int(value) if name == "frames_per_chip" else value
    report = run_bench(args.replay, args.scenario, options)
    rows = evaluate(
        report, expected, args.chip_period_ns, args.ppm_tolerance, args.min_brightness_dn
    )
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(rows, report))
    return 0 if passed(rows, report) else 1
