"""make hil's host-side checks without the VM: the transcript framing, the gpio trace into the
blink decoder, the chip-period fit and the NMEA checks, on a transcript recorded by `make hil`
(tests/python/data/hil/, see its README) and on waveforms built here from the codebook."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest
from lps.codebook import Codebook

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts" / "hil"))
import hil_checks  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "hil"
EXAMPLE = ROOT / "beacon_controller" / "config" / "example.yaml"
HIL_CONFIG = ROOT / "scripts" / "hil" / "beacond.yaml"  # what the recorded run used
EXPECTED = {17: 0, 27: 1, 22: 2, 23: 3}
CHIP_NS = 2 / 300 * 1e9
BASE = 992


@pytest.fixture(scope="module")
def book():
    return Codebook()


@pytest.fixture(scope="module")
def recorded():
    steps, done = hil_checks.parse_transcript((DATA / "transcript.txt").read_text())
    assert done
    return steps


def synthetic_trace(
    book,
    ids: dict[int, int],
    chip_ns: float,
    seconds: float,
    seed: int,
    jitter_us: float = 300.0,
    first_late_ns: float = 0.0,
) -> str:
    """gpio_value trace lines as the kernel writes them for beacond's bulk sets: every line's
    level at each chip boundary where any line changes, late by a random jitter."""
    rng = random.Random(seed)
    chips = {line: book.chips(i) for line, i in ids.items()}
    n = book.length_chips
    t0 = 10.0
    out = [f"{t0:.6f} {BASE + line} 0" for line in ids]
    prev = dict.fromkeys(ids, 0)
    first = True
    for k in range(int(seconds * 1e9 / chip_ns)):
        levels = {line: c[k % n] for line, c in chips.items()}
        if levels == prev:
            continue
        late = rng.expovariate(1 / (jitter_us * 1e3)) + (first_late_ns if first else 0.0)
        first = False
        t = t0 + 0.1 + (k * chip_ns + late) / 1e9
        out += [f"{t:.6f} {BASE + line} {v}" for line, v in levels.items()]
        prev = levels
    return "\n".join(out)


def steps_with_trace(trace: str) -> dict[str, hil_checks.Step]:
    base = f"gpiochip0: GPIOs {BASE}-{BASE + 31}, parent: platform/gpio-sim.0, lps-hil:"
    return {
        "gpio_trace": hil_checks.Step("gpio_trace", 0, trace),
        "gpio_base": hil_checks.Step("gpio_base", 0, base),
    }


def test_transcript_framing():
    text = "@@hil begin a\nx\r\ny\n@@hil end a rc=0\n@@hil begin b\npartial\n"
    steps, done = hil_checks.parse_transcript(text)
    assert steps["a"] == hil_checks.Step("a", 0, "x\ny")
    assert steps["b"].rc is None and steps["b"].output == "partial"
    assert not done
    assert hil_checks.parse_transcript("@@hil done\n")[1]


def test_recorded_gpio_trace_decodes_to_the_configured_ids(recorded, book):
    check = hil_checks.check_blink(recorded, HIL_CONFIG, book)
    assert check.ok, check.detail
    assert check.data["decoded"] == {str(k): v for k, v in EXPECTED.items()}
    assert abs(check.data["error_ppm"]) < 1000


def test_recorded_sim_values_and_steady_mode(recorded):
    checks = hil_checks.check_sim_values(recorded, HIL_CONFIG)
    assert [c.name for c in checks] == ["gpio_values_before", "gpio_values_after", "gpio_steady"]
    assert all(c.ok for c in checks), [c.detail for c in checks]


def test_recorded_camera_and_nmea(recorded):
    checks = hil_checks.check_camera(recorded, capture_n=10)
    assert all(c.ok for c in checks), [(c.name, c.detail) for c in checks]
    nmea = hil_checks.check_nmea((DATA / "nmea.log").read_text(), recorded["lpsd_serial"])
    assert nmea.ok, nmea.detail
    assert nmea.data["counts"]["GGA"] > 0


@pytest.mark.parametrize("seed", [1, 2])
def test_synthetic_trace_decodes_and_fits_the_period(book, seed):
    # example.yaml's 6.667 ms chip, with the first edge over half a chip late (beacond's first
    # wake-up under TCG): the decoder must count chips from the grid, not from that edge.
    trace = synthetic_trace(book, EXPECTED, CHIP_NS, 3.0, seed, first_late_ns=CHIP_NS * 0.55)
    check = hil_checks.check_blink(steps_with_trace(trace), EXAMPLE, book)
    assert check.ok, f"seed {seed}: {check.detail}"
    assert abs(check.data["error_ppm"]) < 50, f"seed {seed}"


def test_wrong_id_fails(book):
    trace = synthetic_trace(book, {**EXPECTED, 23: 9}, CHIP_NS, 3.0, seed=3)
    check = hil_checks.check_blink(steps_with_trace(trace), EXAMPLE, book)
    assert not check.ok
    assert check.data["decoded"]["23"] == 9


def test_wrong_chip_period_fails(book):
    # 0.3 % slow: still decodes (each period on its own), but the fitted period is off.
    trace = synthetic_trace(book, EXPECTED, CHIP_NS * 1.003, 3.0, seed=4, jitter_us=50)
    check = hil_checks.check_blink(steps_with_trace(trace), EXAMPLE, book)
    assert not check.ok
    assert check.data["error_ppm"] == pytest.approx(3000, abs=100)


def test_missing_trace_fails():
    check = hil_checks.check_blink({}, EXAMPLE)
    assert not check.ok and "no gpio trace" in check.detail


def nmea(body: str) -> str:
    x = 0
    for c in body:
        x ^= ord(c)
    return f"${body}*{x:02X}"


def gga(t: str) -> str:
    return nmea(f"GNGGA,{t},4807.038000,N,01131.000000,E,1,08,0.9,545.4,M,,M,,")


def test_nmea_checks_catch_bad_sentences():
    step = hil_checks.Step("lpsd_serial", 0, "")
    good = [gga("120000.00"), gga("120000.10")]
    check = hil_checks.check_nmea("\r\n".join(good) + "\r\n", step)
    assert check.ok, check.detail
    assert check.data["gga_with_fix"] == 2
    bad = good[1][:-2] + ("00" if good[1][-2:] != "00" else "01")
    check = hil_checks.check_nmea("\r\n".join([good[0], bad, good[1]]), step)
    assert not check.ok and "1 bad checksums" in check.detail
    check = hil_checks.check_nmea("\r\n".join(good[::-1]), step)
    assert not check.ok and "not increasing" in check.detail
    assert not hil_checks.check_nmea(good[0], step).ok  # one epoch is not a stream
    assert not hil_checks.check_nmea("", step).ok
    assert not hil_checks.check_nmea("\n".join(good), hil_checks.Step("lpsd_serial", 1, "")).ok
    garbled = nmea("GNGGA,12x,not,a,sentence")
    assert not hil_checks.check_nmea("\n".join([*good, garbled]), step).ok
