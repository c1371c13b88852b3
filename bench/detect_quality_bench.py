"""Detection and ID decoding against issue 4's targets, over several draws of every scene.

Each scenario of tests/scenarios runs through `lps-eval detect --seeds FIRST-LAST` (its own
frames; min SBR 0.3): the same scene with other clocks, noise, scintillation and glints. Per
scenario, pooled over its draws: detection of beacon-frames after acquisition (and of those the
photons show, SNR >= 5 in a 3x3 aperture), the share of beacons identified within 0.5 s, the
median and p95 acquisition, wrong and ghost IDs per decode, the centroid's RMSE over its
Cramer-Rao bound (min / median / max of the runs); and observations of beacons while something
blocked their light (the occlusion scenario), which must be none. Then the clutter runs:
--clutter-frames frames each of glints, mains flicker, vibration and the default pass on their
own seed, for ghost IDs over >= 10^5 frames. Last, each target with the figure pooled over the
daylight field scenarios (all but night, the bench and the occlusion scenario) and whether it is
met. Figures in docs/detection.md.

Usage: bench/detect_quality_bench.py [--build build] [--seeds 1-8] [--scenarios a,b]
       [--clutter-frames 100000] [--jobs 2] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "tests/scenarios"
NOT_DAYLIGHT_FIELD = {"night", "bench"}  # the thesis' case; a workshop bench, not a field
# The default pass again with beacons blocked: scored for what it reports of blocked beacons
# (none may be), not pooled into the targets, where it would count the default pass twice.
NOT_IN_TARGETS = NOT_DAYLIGHT_FIELD | {"occlusion"}
CLUTTER = ("glints", "mains_flicker", "vibration", "default")
HIGH_SNR = ("noon_filter_25m", "night", "bench")  # the centroid's 0.05 px target
ACQUIRE_WITHIN_S = 0.5


def eval_detect(build: Path, scenario: str, args: list[str]) -> dict:
    cmd = [str(build / "bin/lps-eval"), "detect", "--scenario", str(SCENARIOS / f"{scenario}.yaml")]
    out = subprocess.run(cmd + args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def pool(runs: list[dict]) -> dict:
    """Counts summed over runs and their beacon episodes; ratios of the sums."""
    frames = beacon_frames = detected = visible = visible_detected = 0
    ideal = 0.0  # the beacon-frames an ideal detector would see, expected
    decodes = wrong = ghost = mislocated = 0
    blocked_frames = blocked_observations = 0
    scored = within = 0
    acquisitions: list[float] = []
    for r in runs:
        frames += r["frames"]
        decodes += r["decodes"]
        wrong += r["wrong_ids"]
        ghost += r["ghost_ids"]
        mislocated += r["mislocated"]
        blocked_frames += r.get("occluded_frames", 0)
        blocked_observations += r.get("occluded_observations", 0)
        for e in r["episodes"]:
            if not e["scored"]:
                continue
            scored += 1
            n = e["beacon_frames"]
            beacon_frames += n
            detected += round(e.get("detect_rate", 0) * n)
            v = round(e.get("visible_fraction", 0) * n)
            visible += v
            visible_detected += round(e.get("detect_rate_visible", 0) * v)
            ideal += e.get("ideal_detect_rate", 0) * n
            if e["acq_s"] is not None:
                acquisitions.append(e["acq_s"])
                within += e["acq_s"] <= ACQUIRE_WITHIN_S
    acquisitions.sort()
    ratios = sorted(r["centroid_crlb_ratio"] for r in runs if "centroid_crlb_ratio" in r)
    rmse = [r["centroid_rmse_px"] for r in runs if "centroid_rmse_px" in r]
    p = {
        "runs": len(runs),
        "frames": frames,
        "beacon_frames": beacon_frames,
        "beacons_scored": scored,
        "beacons_within_half_s": within,
        "decodes": decodes,
        "wrong_ids": wrong,
        "ghost_ids": ghost,
        "mislocated": mislocated,
        "occluded_frames": blocked_frames,
        "occluded_observations": blocked_observations,
        "detect_rate": detected / beacon_frames if beacon_frames else None,
        "detect_rate_visible": visible_detected / visible if visible else None,
        "ideal_detect_rate": ideal / beacon_frames if beacon_frames else None,
        "detect_rate_runs": [r.get("detect_rate") for r in runs],
        "correct_id_rate": within / scored if scored else None,
        "acq_median_s": statistics.median(acquisitions) if acquisitions else None,
        "acq_p95_s": acquisitions[min(len(acquisitions) - 1, int(0.95 * len(acquisitions)))]
        if acquisitions
        else None,
        "wrong_ids_per_decode": (wrong + ghost) / decodes if decodes else None,
        "centroid_crlb_ratio": [ratios[0], statistics.median(ratios), ratios[-1]]
        if ratios
        else None,
        "centroid_rmse_px_max": max(rmse) if rmse else None,
    }
    return p


def fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def spread(values: list[float | None]) -> str:
    v = sorted(x for x in values if x is not None)
    return f"{v[0]:.3f}-{v[-1]:.3f}" if v else "-"


def print_table(rows: dict[str, dict]) -> None:
    print(
        f"{'scenario':30} {'runs':>4} {'detect':>6} {'(draws)':>11} {'ideal':>6} {'visible':>7} "
        f"{'IDs<0.5s':>9} {'acq med':>7} {'acq p95':>7} {'wrong+ghost/dec':>15} "
        f"{'mislocated':>10} {'rmse/CRLB min-med-max':>22}"
    )
    for name, p in rows.items():
        c = p["centroid_crlb_ratio"]
        crlb = f"{c[0]:.2f}-{c[1]:.2f}-{c[2]:.2f}" if c else "-"
        ids = f"{p['beacons_within_half_s']}/{p['beacons_scored']}"
        wg = f"{p['wrong_ids'] + p['ghost_ids']}/{p['decodes']}"
        print(
            f"{name:30} {p['runs']:>4} {fmt(p['detect_rate'], '.4f'):>6} "
            f"{spread(p['detect_rate_runs']):>11} {fmt(p['ideal_detect_rate'], '.4f'):>6} "
            f"{fmt(p['detect_rate_visible'], '.4f'):>7} "
            f"{ids:>9} {fmt(p['acq_median_s'], '.3f'):>7} {fmt(p['acq_p95_s'], '.3f'):>7} "
            f"{wg:>15} {p['mislocated']:>10} {crlb:>22}"
        )


def poisson_upper(k: int, confidence: float = 0.95) -> float:
    """The one-sided upper limit on a Poisson mean after k events (3.0 for none at 95 %)."""
    lo, hi = 0.0, 10.0 + 10 * k
    for _ in range(100):
        lam = 0.5 * (lo + hi)
        cdf = sum(math.exp(-lam) * lam**i / math.factorial(i) for i in range(k + 1))
        lo, hi = (lam, hi) if cdf > 1 - confidence else (lo, lam)
    return hi


def worst(rows: dict[str, dict], key: str) -> tuple[str, float]:
    name = min((n for n in rows if rows[n][key] is not None), key=lambda n: rows[n][key])
    return name, rows[name][key]


def targets(
    field: dict, rows: dict[str, dict], clutter: dict | None, high_snr: dict
) -> list[tuple[str, str, bool]]:
    """(target, measured, met) pooled over the daylight field scenarios' draws; the detection
    and ID targets are met only if every one of those scenarios meets them (rows)."""
    t = []
    d = field["detect_rate"]
    wn, wd = worst(rows, "detect_rate")
    t.append(
        (
            "detection >= 0.99 of beacon-frames after acquisition",
            f"{d:.4f} of {field['beacon_frames']} (of the visible "
            f"{field['detect_rate_visible']:.4f}); worst {wn} {wd:.4f}, where an ideal "
            f"detector would see {rows[wn]['ideal_detect_rate']:.4f}",
            wd >= 0.99,
        )
    )
    c = field["correct_id_rate"]
    cn, cw = worst(rows, "correct_id_rate")
    t.append(
        (
            "correct ID within 0.5 s for >= 0.99 of beacons",
            f"{c:.4f} ({field['beacons_within_half_s']} of {field['beacons_scored']}); "
            f"worst {cn} {cw:.4f}",
            cw >= 0.99,
        )
    )
    a = field["acq_median_s"]
    t.append(("median acquisition <= 0.25 s", f"{a:.3f} s", a <= 0.25))
    # Every decode counts, the clutter runs' too; k wrong of n meet 1e-4 only if the 95 % upper
    # bound on the rate does (with none wrong, n >= 30,000), else "unproven" while k/n <= 1e-4.
    k = field["wrong_ids"] + field["ghost_ids"]
    n = field["decodes"]
    if clutter is not None:
        k += clutter["wrong_ids"] + clutter["ghost_ids"]
        n += clutter["decodes"]
    bound = poisson_upper(k) / n
    t.append(
        (
            "wrong IDs <= 1e-4 per decode",
            f"{k} of {n} decodes ({k / n:.1e}; 95 % upper bound {bound:.1e})",
            True if bound <= 1e-4 else (None if k / n <= 1e-4 else False),
        )
    )
    if clutter is not None:
        t.append(
            (
                "no ghost IDs over >= 10^5 frames of the clutter scenarios",
                f"{clutter['ghost_ids']} ghost, {clutter['wrong_ids']} wrong over "
                f"{clutter['frames']} frames delivered of {clutter['frames_asked']} each of "
                f"{', '.join(clutter['names'])}",
                clutter["ghost_ids"] == 0 and clutter["frames_asked"] >= 100_000,
            )
        )
    r = field["centroid_crlb_ratio"][2]
    t.append(("centroid RMSE <= 1.5 x CRLB (every run)", f"max {r:.2f} x", r <= 1.5))
    h = high_snr["centroid_rmse_px_max"]
    t.append(
        (
            "centroid RMSE <= 0.05 px at high SNR",
            f"max {h:.4f} px ({', '.join(high_snr['names'])})",
            h <= 0.05,
        )
    )
    return t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", type=Path, default=ROOT / "build")
    ap.add_argument("--seeds", default="1-8", help="FIRST-LAST: draws of each scene")
    ap.add_argument("--scenarios", help="comma-separated names (default: every file)")
    ap.add_argument(
        "--clutter-frames", type=int, default=100_000, help="frames per clutter run; 0: none"
    )
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write the pooled figures here")
    a = ap.parse_args()

    names = (
        a.scenarios.split(",") if a.scenarios else sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    )
    with ThreadPoolExecutor(a.jobs) as ex:
        seeded = {n: ex.submit(eval_detect, a.build, n, ["--seeds", a.seeds]) for n in names}
        clutter_names = [n for n in CLUTTER if n in names] if a.clutter_frames > 0 else []
        long = {
            n: ex.submit(eval_detect, a.build, n, ["--frames", str(a.clutter_frames)])
            for n in clutter_names
        }
        runs = {n: f.result()["runs"] for n, f in seeded.items()}
        clutter_runs = {n: f.result() for n, f in long.items()}

    rows = {n: pool(r) for n, r in runs.items()}
    print(f"== lps-eval detect --seeds {a.seeds}, each scenario's own frames, min SBR 0.3")
    print_table(rows)
    clutter = None
    if clutter_runs:
        print(f"\n== clutter: --frames {a.clutter_frames}, each scenario's own seed")
        print_table({n: pool([r]) for n, r in clutter_runs.items()})
        clutter = pool(list(clutter_runs.values()))
        clutter["names"] = list(clutter_runs)
        clutter["frames_asked"] = a.clutter_frames  # each; the camera drops 0.1 % of them

    blocked = pool([r for rs in runs.values() for r in rs])
    if blocked["occluded_frames"]:
        print(
            f"\nobservations of beacons while their light was blocked: "
            f"{blocked['occluded_observations']} in {blocked['occluded_frames']} blocked "
            f"beacon-frames ({', '.join(n for n, p in rows.items() if p['occluded_frames'])})"
        )

    field_names = [n for n in names if n not in NOT_IN_TARGETS]
    field = pool([r for n in field_names for r in runs[n]])
    high = pool([r for n in HIGH_SNR if n in runs for r in runs[n]])
    high["names"] = [n for n in HIGH_SNR if n in runs]
    result = {"seeds": a.seeds, "scenarios": rows, "daylight_field": field, "clutter": clutter}
    if field["beacons_scored"] and high["runs"]:
        print(f"\n== targets, pooled over {len(field_names)} daylight field scenarios x {a.seeds}")
        met = targets(field, {n: rows[n] for n in field_names}, clutter, high)
        label = {True: "met     ", False: "NOT MET ", None: "unproven"}
        for name, measured, ok in met:
            print(f"{label[ok]}  {name:58} {measured}")
        result["targets"] = [{"target": n, "measured": m, "met": ok} for n, m, ok in met]
    if a.json:
        a.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
