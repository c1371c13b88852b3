#!/usr/bin/env bash
# make demo: the whole system on the built-in default scenario (a tractor driving a pass across a
# 100 m beacon grid at noon, tests/scenarios/default.yaml). lpsd streams NMEA to a pty, the host
# logger records it, and `lps analyze` compares every fix and heading with the simulator's truth
# and draws the plots.
set -euo pipefail
build=${1:-build}
seconds=${DEMO_SECONDS:-60}
out=out/demo
mkdir -p "$out"
rm -f "$out"/log.jsonl "$out"/truth.csv "$out"/*.png
link="$out/lpsd.pty"

echo "== lpsd on the default scenario for ${seconds} s: NMEA on the pty $link"
"$build/bin/lpsd" --config firmware/config/default.yaml --pty "$link" \
  --duration "$((seconds + 2))" --truth "$out/truth.csv" 2> "$out/lpsd.stderr" &
lpsd_pid=$!
trap 'kill $lpsd_pid 2>/dev/null || true' EXIT
for _ in $(seq 100); do [[ -e "$link" ]] && break; sleep 0.05; done
[[ -e "$link" ]] || { cat "$out/lpsd.stderr"; echo "demo: lpsd did not create $link" >&2; exit 1; }

echo "== lps log: recording the stream with host receive times"
.venv/bin/lps log --port "$link" --out "$out/log.jsonl" --duration "$seconds" --force
wait "$lpsd_pid"
trap - EXIT
grep -h "summary" "$out/lpsd.stderr" | sed 's/^/   /'

echo "== lps analyze: validated fixes (GGA quality 4) against the truth"
.venv/bin/lps analyze "$out/log.jsonl" --truth "$out/truth.csv" --quality 4 \
  --map firmware/config/default_map.yaml --json "$out/analysis_q4.json"
echo "== lps analyze: every fix (qualities 4, 5 and 6), with plots in $out"
.venv/bin/lps analyze "$out/log.jsonl" --truth "$out/truth.csv" \
  --map firmware/config/default_map.yaml --plots "$out" --json "$out/analysis_all.json"
.venv/bin/python - "$out" <<'PY'
import json, sys
from collections import Counter
out = sys.argv[1]
q = Counter()
for line in open(f"{out}/log.jsonl"):
    rec = json.loads(line)
    s = rec.get("sentence", "")
    if s[3:6] == "GGA":
        q[s.split(",")[6]] += 1
n = sum(q.values())
print(f"== epochs by GGA quality (4 validated, 5 degraded, 6 coasting, 0 no fix): "
      + ", ".join(f"{k}: {v} ({100 * v / n:.1f} %)" for k, v in sorted(q.items())))
print(f"   plots: {out}/trajectory.png, error_scatter.png, error_time.png, heading_time.png")
PY
