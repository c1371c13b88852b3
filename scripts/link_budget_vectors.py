#!/usr/bin/env python3
"""Writes tests/vectors/link_budget_sbr.json: the link budget's S/B figures the simulator checks.

hardware/beacon/link_budget.py reports S/B as a ratio of optical powers (W/W); the sensor counts
photo-electrons, and without the filter the background's photons are redder (more per joule) than
the LED's, so both ratios are written. The C++ test (tests/cpp/sim/photometry_test.cpp) renders
tests/scenarios/noon_{filter,nofilter}_*m.yaml and compares its truth against them.
Run: `.venv/bin/python scripts/link_budget_vectors.py`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "hardware" / "beacon"))

import link_budget as lb  # noqa: E402


def main() -> int:
    config = lb.load()
    result = lb.evaluate(config)
    out: dict = {
        "source": "hardware/beacon/link_budget.py on link_budget.yaml; regenerate with "
        "`.venv/bin/python scripts/link_budget_vectors.py` when the model changes",
        "ranges_m": result["ranges_m"],
        # Electron counts are for this exposure; a scenario with another scales them.
        "exposure_s": config["camera"]["exposure_s"],
    }
    for key in ("with_filter", "without_filter"):
        d = result[key]
        out[key] = {
            "signal_to_background_w": d["signal_to_background"],
            "signal_to_background_e": [s / d["background_e"] for s in d["signal_e"]],
            "signal_e_peak_pixel": d["signal_e"],
            "background_e": d["background_e"],
        }
    path = ROOT / "tests" / "vectors" / "link_budget_sbr.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
