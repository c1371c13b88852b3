#!/usr/bin/env bash
# Runs every benchmark of BUILD_DIR (default build) and prints medians and ratios to ours.
# One line per benchmark binary; add yours below. Timings come from one run on this machine.
set -euo pipefail
build=${1:-build}
reps=${BENCH_REPETITIONS:-10}
run() { echo; echo "== $*"; "$@"; }
timed() { run "$@" --benchmark_repetitions="$reps" --benchmark_report_aggregates_only=true; }

timed "$build/bench/bench_resect"
run "$build/bench/bench_resect_success"
timed "$build/bench/bench_detect"
run .venv/bin/python bench/detect_quality_bench.py --build "$build" --seeds "${BENCH_DETECT_SEEDS:-1-8}" --clutter-frames "${BENCH_CLUTTER_FRAMES:-100000}"
run bash bench/beacond_lateness.sh "$build" 10
run .venv/bin/python bench/host_tools_bench.py --build "$build" --log-seconds "${BENCH_LOG_SECONDS:-10}" --flash-mb "${BENCH_FLASH_MB:-10}" --text-too
run .venv/bin/python bench/lpsd_bench.py --build "$build" --seconds "${BENCH_LPSD_SECONDS:-60}"
run .venv/bin/python bench/calibrate_bench.py --build "$build" --views "${BENCH_CALIB_VIEWS:-15}"
run .venv/bin/python bench/field_calibrate_bench.py --build "$build" --seconds "${BENCH_FIELD_SECONDS:-300}"
run .venv/bin/python bench/drift_bench.py --build "$build" --hour-seconds "${BENCH_DRIFT_SECONDS:-3600}"
