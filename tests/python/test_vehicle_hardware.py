"""hardware/vehicle: the camera configurations name real parts and the default one is what
tests/scenarios/default.yaml simulates; BOM, wiring and power budget agree with each other."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
HW = ROOT / "hardware" / "vehicle"
SCENARIO = ROOT / "tests" / "scenarios" / "default.yaml"

# Raspberry Pi 40-pin header, independent of wiring.yaml: BCM GPIO -> physical pin.
BCM_TO_PIN = {
    2: 3, 3: 5, 4: 7, 17: 11, 27: 13, 22: 15, 10: 19, 9: 21, 11: 23, 0: 27, 5: 29, 6: 31,
    13: 33, 19: 35, 26: 37, 14: 8, 15: 10, 18: 12, 23: 16, 24: 18, 25: 22, 8: 24, 7: 26,
    1: 28, 12: 32, 16: 36, 20: 38, 21: 40,
}  # fmt: skip
POWER_PINS = {1: "3V3", 17: "3V3", 2: "5V", 4: "5V"} | dict.fromkeys(
    [6, 9, 14, 20, 25, 30, 34, 39], "GND"
)
# MAX3232 SOIC-16 (TI and Maxim datasheets).
MAX3232 = {11: "T1IN", 12: "R1OUT", 13: "R1IN", 14: "T1OUT", 15: "GND", 16: "VCC"}


@pytest.fixture(scope="module")
def cameras():
    return yaml.safe_load((HW / "cameras.yaml").read_text())


@pytest.fixture(scope="module")
def scenario():
    return yaml.safe_load(SCENARIO.read_text())


@pytest.fixture(scope="module")
def wiring():
    return yaml.safe_load((HW / "wiring.yaml").read_text())


@pytest.fixture(scope="module")
def bom():
    with (HW / "bom.csv").open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def budget():
    return yaml.safe_load((HW / "power_budget.yaml").read_text())


def expand_refs(field: str) -> set[str]:
    """'MNT1-MNT4' -> {MNT1..MNT4}; 'C1-C4' likewise; single refs as they are."""
    refs = set()
    for part in field.split(","):
        part = part.strip()
        m = re.fullmatch(r"([A-Z]+)(\d+)-\1?(\d+)", part)
        if m:
            prefix, lo, hi = m.group(1), int(m.group(2)), int(m.group(3))
            assert lo < hi, part
            refs |= {f"{prefix}{i}" for i in range(lo, hi + 1)}
        else:
            refs.add(part)
    return refs


def mounts(config: dict) -> list[dict]:
    if "cameras" in config:
        assert "mount" not in config, "a configuration has either mount or cameras"
        return [c["mount"] for c in config["cameras"]]
    return [config["mount"]]


def fx_px(lens: dict, sensor: dict, binning: int = 1) -> float:
    return lens["focal_length_mm"] * 1000.0 / (sensor["pixel_size_um"] * binning)


def horizontal_fov_deg(lens: dict, sensor: dict) -> float:
    half_width_mm = sensor["width"] * sensor["pixel_size_um"] / 2000.0
    f = lens["focal_length_mm"]
    if lens["projection"] == "pinhole":
        return 2.0 * math.degrees(math.atan(half_width_mm / f))
    assert lens["projection"] == "equidistant", lens
    return 2.0 * math.degrees(half_width_mm / f)


def max_fps(sensor: dict, rows: int, binning: int = 1) -> float:
    line_us = sensor["line_time_us"] if binning == 1 else sensor["binned_2x2_line_time_us"]
    return 1e6 / ((rows + sensor["vblank_min_lines"]) * line_us)


def rot(rpy_deg) -> list[list[float]]:
    """R = Rz(yaw) Ry(pitch) Rx(roll), docs/conventions.md."""
    r, p, y = (math.radians(a) for a in rpy_deg)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def optical_axis_body(rpy_deg) -> list[float]:
    """Camera z in the body frame for the simulator's mount convention (docs/scenarios.md):
    R_body_camera = R(rpy) * B with B taking camera z to body x, so the axis is R(rpy)'s first
    column."""
    r = rot(rpy_deg)
    return [r[0][0], r[1][0], r[2][0]]


def test_every_configuration_names_existing_parts(cameras):
    assert "default" in cameras["configurations"]
    for name, cfg in cameras["configurations"].items():
        assert cfg["sensor"] in cameras["sensors"], name
        assert cfg["lens"] in cameras["lenses"], name
        assert cfg["filter"] in cameras["filters"], name
        assert cfg["sbc"] in cameras["sbcs"], name
        if "mirror" in cfg:
            assert cfg["mirror"] in cameras["mirrors"], name
        for m in mounts(cfg):
            assert len(m["position_m"]) == 3 and len(m["rpy_deg"]) == 3, name
        cams = len(mounts(cfg))
        assert cams <= cfg.get("sbc_count", 1) * cameras["sbcs"][cfg["sbc"]]["csi_ports"], name


def test_sensor_timing_reproduces_the_documented_rates(cameras):
    for name, s in cameras["sensors"].items():
        assert s["shutter"] in ("global", "rolling"), name
        fps = max_fps(s, s["height"])
        assert s["full_frame_fps"] <= fps * 1.01, name  # the timing allows the documented rate
        assert fps <= 1.2 * s["full_frame_fps"], name  # and is not far above it
    imx296 = cameras["sensors"]["imx296"]
    assert imx296["line_time_us"] == pytest.approx(1100 / 74.25, rel=1e-3)
    assert max_fps(imx296, imx296["height"]) == pytest.approx(60, rel=0.01)
    assert max_fps(imx296, 96) > 300  # the default band


def test_windows_fit_and_reach_their_rates(cameras):
    for name, cfg in cameras["configurations"].items():
        sensor = cameras["sensors"][cfg["sensor"]]
        binning = cfg.get("binning", 1)
        if cfg["window"] is None:  # full frames
            assert cfg["frame_rate_hz"] <= max_fps(sensor, sensor["height"]) * 1.01, name
            continue
        x, y, w, h = cfg["window"]
        assert 0 <= x and x + w <= sensor["width"] // binning, name
        assert 0 <= y and y + h <= sensor["height"] // binning, name
        assert cfg["frame_rate_hz"] <= max_fps(sensor, h, binning), name
        # the band holds the optical centre row: level, it looks at the horizon
        centre_row = (sensor["height"] // binning - 1) / 2
        assert y <= centre_row <= y + h - 1, name


def test_default_matches_the_default_scenario(cameras, scenario):
    cfg = cameras["configurations"]["default"]
    sensor = cameras["sensors"][cfg["sensor"]]
    lens = cameras["lenses"][cfg["lens"]]
    optics, sim_sensor = scenario["optics"], scenario["sensor"]
    assert lens["focal_length_mm"] == 2.8 and lens["f_number"] == 2.0
    fx = fx_px(lens, sensor)
    assert fx == pytest.approx(811.6, abs=0.05)
    assert optics["camera"]["fx"] == pytest.approx(fx, rel=0.005)
    assert optics["camera"]["fy"] == pytest.approx(fx, rel=0.005)
    assert optics["focal_length_mm"] == pytest.approx(lens["focal_length_mm"])
    assert optics["f_number"] == pytest.approx(lens["f_number"])
    assert optics["camera"]["cx"] == pytest.approx((sensor["width"] - 1) / 2)
    assert optics["camera"]["cy"] == pytest.approx((sensor["height"] - 1) / 2)
    filt = cameras["filters"][cfg["filter"]]
    for key in ("center_nm", "fwhm_nm", "peak_transmission"):
        assert optics["filter"][key] == pytest.approx(filt[key]), key
    for key in ("width", "height", "pixel_size_um", "bit_depth", "shutter"):
        assert sim_sensor[key] == sensor[key], key
    assert sim_sensor["window"] == cfg["window"]
    assert sim_sensor["frame_rate_hz"] == cfg["frame_rate_hz"]
    assert sim_sensor["vblank_lines"] == sensor["vblank_min_lines"]
    assert sim_sensor["line_time_us"] == pytest.approx(sensor["line_time_us"], rel=0.02)
    mount = scenario["vehicle"]["T_body_camera"]
    assert mount["position_m"] == cfg["mount"]["position_m"]
    assert mount["rpy_deg"] == cfg["mount"]["rpy_deg"]


def test_default_field_of_view_and_resolution(cameras):
    cfg = cameras["configurations"]["default"]
    sensor = cameras["sensors"][cfg["sensor"]]
    lens = cameras["lenses"][cfg["lens"]]
    assert horizontal_fov_deg(lens, sensor) == pytest.approx(83.78, abs=0.01)
    centre_deg_per_px = math.degrees(sensor["pixel_size_um"] / (lens["focal_length_mm"] * 1000))
    assert centre_deg_per_px == pytest.approx(0.0706, abs=1e-4)
    band_deg = 2 * math.degrees(math.atan(cfg["window"][3] / 2 / fx_px(lens, sensor)))
    assert band_deg == pytest.approx(6.77, abs=0.01)
    long_range = cameras["configurations"]["long_range"]
    assert fx_px(cameras["lenses"][long_range["lens"]], sensor) == pytest.approx(1739.13, abs=0.01)


@pytest.mark.parametrize("name", ["all_round_2", "all_round_4"])
def test_all_round_rigs_leave_no_gap(cameras, name):
    cfg = cameras["configurations"][name]
    fov = horizontal_fov_deg(cameras["lenses"][cfg["lens"]], cameras["sensors"][cfg["sensor"]])
    yaws = []
    for m in mounts(cfg):
        axis = optical_axis_body(m["rpy_deg"])
        assert abs(axis[2]) < 1e-9, name  # looking at the horizon
        yaws.append(math.degrees(math.atan2(axis[1], axis[0])) % 360)
    yaws.sort()
    gaps = [(b - a) % 360 for a, b in zip(yaws, yaws[1:] + yaws[:1], strict=True)]
    assert max(gaps) <= fov, (name, fov, gaps)  # neighbouring fields overlap


def beacons_in_view(cameras: dict, name: str, range_m: float) -> np.ndarray:
    """Beacons in a configuration's horizontal fields within range_m, over a deterministic sweep of
    poses on an infinite 100 m beacon grid (positions every 10 m in one cell, headings every 10
    deg); beacons nearer than 8.5 m are below the default band (README "Mounting")."""
    cfg = cameras["configurations"][name]
    half = math.radians(
        horizontal_fov_deg(cameras["lenses"][cfg["lens"]], cameras["sensors"][cfg["sensor"]]) / 2
    )
    yaws = [math.atan2(*reversed(optical_axis_body(m["rpy_deg"])[:2])) for m in mounts(cfg)]
    grid = np.array([(i * 100.0, j * 100.0) for i in range(-6, 7) for j in range(-6, 7)])
    x, y, heading = np.meshgrid(
        np.arange(5, 100, 10.0), np.arange(5, 100, 10.0), np.radians(np.arange(0, 360, 10.0))
    )
    d = grid[None, :, :] - np.stack([x.ravel(), y.ravel()], axis=1)[:, None, :]
    r = np.hypot(d[..., 0], d[..., 1])
    bearing = np.arctan2(d[..., 1], d[..., 0]) - heading.ravel()[:, None]
    seen = np.zeros_like(r, dtype=bool)
    for yaw in yaws:
        seen |= np.abs((bearing - yaw + np.pi) % (2 * np.pi) - np.pi) < half
    return ((r > 8.5) & (r < range_m) & seen).sum(axis=1)


def test_beacons_in_view_on_a_100m_grid(cameras):
    # README "The default camera": one forward camera needs beacons read out to ~250 m on a 100 m
    # grid; fore and aft cameras manage with 200 m, four cameras with 150 m.
    assert (beacons_in_view(cameras, "default", 150) >= 3).mean() < 0.1
    assert (beacons_in_view(cameras, "default", 250) >= 4).mean() > 0.9
    assert (beacons_in_view(cameras, "long_range", 250) >= 4).mean() < 0.1
    assert (beacons_in_view(cameras, "fore_aft", 200) >= 4).mean() > 0.99
    assert (beacons_in_view(cameras, "all_round_4", 150) >= 4).mean() == 1.0


def test_mount_convention_matches_the_rig_file_orientations():
    # docs/camera_models.md: forward [[0,0,1],[-1,0,0],[0,-1,0]], left [[1,0,0],[0,0,1],[0,-1,0]],
    # up [[0,1,0],[-1,0,0],[0,0,1]]; the simulator's rpy composes with the forward one.
    b = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]

    def mount_matrix(rpy):
        r = rot(rpy)
        return [[sum(r[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

    for rpy, want in (
        ([0, 0, 0], b),
        ([0, 0, 90], [[1, 0, 0], [0, 0, 1], [0, -1, 0]]),
        ([0, -90, 0], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
    ):
        got = mount_matrix(rpy)
        assert all(
            got[i][j] == pytest.approx(want[i][j], abs=1e-12) for i in range(3) for j in range(3)
        ), rpy


def test_bom_is_complete(bom):
    assert {"ref", "qty", "description", "manufacturer", "mpn", "unit_price_usd", "source"} <= set(
        bom[0]
    )
    refs = [r for row in bom for r in expand_refs(row["ref"])]
    assert len(refs) == len(set(refs)), "a ref appears twice"
    for row in bom:
        if row["package"] != "per metre":
            assert int(row["qty"]) == len(expand_refs(row["ref"])), row["ref"]
        assert float(row["unit_price_usd"]) > 0, row["ref"]
        assert row["source"], row["ref"]
    text = " ".join(r["description"] + " " + r["mpn"] for r in bom)
    for needle in (
        "Raspberry Pi 5",
        "IMX296",
        "2.8 mm",
        "455 nm",
        "MAX3232",
        "D-sub 9",
        "D36V50F5",
        "SM8S26A",
    ):
        assert needle in text, needle
    total = sum(int(r["qty"]) * float(r["unit_price_usd"]) for r in bom)
    assert 250 < total < 600  # one unit, one camera


def test_bom_covers_every_part_in_the_wiring(bom, wiring, budget):
    bom_refs = {r for row in bom for r in expand_refs(row["ref"])}
    named = {wiring["sbc"]["ref"], wiring["camera"]["ref"], wiring["camera"]["cable"]}
    named |= set(wiring["pinouts"])
    named |= {pin.split(".", 1)[0] for net in wiring["nets"] for pin in net["pins"]}
    for rail in wiring["power_rails"]:
        named.add(rail["source"])
        named |= set(rail.get("loads", []))
    named |= {p["ref"] for p in budget["loads_5v"] + budget["losses"]} | {
        budget["buck"]["ref"],
        budget["fuse"]["ref"],
    }
    assert named <= bom_refs, named - bom_refs


def test_wiring_pins_exist_in_the_pin_maps(wiring):
    pinouts = {ref: {str(k): v for k, v in pins.items()} for ref, pins in wiring["pinouts"].items()}
    seen = set()
    for net in wiring["nets"]:
        for pin in net["pins"]:
            ref, number = pin.split(".", 1)
            assert number in pinouts[ref], pin
            assert pin not in seen, f"{pin} is on two nets"
            seen.add(pin)
    # the header map itself against BCM numbering and the power pins
    header = {int(k): v for k, v in wiring["pinouts"]["U1"].items()}
    assert set(header) == set(range(1, 41))
    for bcm, pin in BCM_TO_PIN.items():
        assert header[pin] == f"GPIO{bcm}", pin
    for pin, name in POWER_PINS.items():
        assert header[pin] == name, pin
    u2 = {int(k): v for k, v in wiring["pinouts"]["U2"].items()}
    for pin, name in MAX3232.items():
        assert u2[pin] == name, pin


def test_serial_chain_crosses_transmit_to_receive(wiring):
    uart = wiring["sbc"]["uart"]
    assert (uart["txd"]["gpio"], uart["rxd"]["gpio"]) == (14, 15)  # UART0 on a Raspberry Pi
    assert BCM_TO_PIN[uart["txd"]["gpio"]] == uart["txd"]["pin"]
    assert BCM_TO_PIN[uart["rxd"]["gpio"]] == uart["rxd"]["pin"]
    pinouts = {ref: {str(k): v for k, v in pins.items()} for ref, pins in wiring["pinouts"].items()}

    def net_of(pin: str) -> set[tuple[str, str]]:
        """The (ref, pin name) pairs on the net holding pin."""
        (net,) = [n for n in wiring["nets"] if pin in n["pins"]]
        return {(p.split(".")[0], pinouts[p.split(".")[0]][p.split(".")[1]]) for p in net["pins"]}

    sbc = wiring["sbc"]["ref"]
    assert ("U2", "T1IN") in net_of(f"{sbc}.{uart['txd']['pin']}")
    assert ("U2", "R1OUT") in net_of(f"{sbc}.{uart['rxd']['pin']}")
    # DCE-style DB9 (named from the DTE's side): the unit's transmitter drives pin 2, "RXD" of the
    # controller; the controller's "TXD" on pin 3 reaches the unit's receiver.
    assert ("J2", "RXD") in net_of("U2.14")  # T1OUT
    assert ("J2", "TXD") in net_of("U2.13")  # R1IN
    assert ("J2", "GND") in net_of("U2.15")
    # 3.3 V logic: the transceiver runs from the SBC's 3V3, never from 5V
    vcc = net_of("U2.16")
    assert ("U1", "3V3") in vcc and ("U1", "5V") not in vcc
    rates = wiring["sbc"]["baud_rates"]
    assert rates[0] == 9600 and rates[-1] == 921600
    assert 115200 <= wiring["sbc"]["transceiver_max_baud"] < 460800  # README names the faster parts


def test_power_budget_adds_up_and_fits(budget):
    loads = sum(p["w"] for p in budget["loads_5v"])
    assert budget["total_5v_w"] == pytest.approx(loads, abs=1e-9)
    losses = sum(p["w"] for p in budget["losses"])
    assert budget["total_input_w"] == pytest.approx(loads + losses, abs=1e-9)
    buck = budget["buck"]
    (buck_loss,) = [p["w"] for p in budget["losses"] if p["ref"] == buck["ref"]]
    assert buck_loss == pytest.approx(loads * (1 / buck["efficiency"] - 1), abs=0.01)
    assert buck["rating_w"] == pytest.approx(5.0 * 5.5)
    assert loads <= buck["derating"] * buck["rating_w"]
    worst_input_a = budget["total_input_w"] / budget["supply"]["min_v"]
    assert 1.5 * worst_input_a <= budget["fuse"]["rating_a"]
    assert budget["total_input_w"] == pytest.approx(10.78, abs=0.005)
