#!/usr/bin/env bash
# One run that times `mlcp-audit scan` and the Python baseline on the same 1-hour 20 Hz MCAP,
# best of N each: HOUR `quiet` (default), the scan benchmark's hour (the ego and 8 others around
# it, no event), or `events`, the bundled simulator's scenarios back to back (about 180 alerts
# and 150 collisions).
#   bash benches/python_baseline/compare.sh [PYTHON] [N] [HOUR]
# PYTHON: a Python with benches/python_baseline/requirements.txt installed (default: python3).
set -euo pipefail
cd "$(dirname "$0")/../.."
py="${1:-python3}"; n="${2:-3}"; hour="${3:-quiet}"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
cargo build --release -q --bin mlcp-audit --example mcap_decode_mem
target="${CARGO_TARGET_DIR:-target}/release"
case "$hour" in
  quiet) mode=write-dense ;;
  events) mode=write-events ;;
  *) echo "HOUR is quiet or events, not '$hour'" >&2; exit 2 ;;
esac
"$target/examples/mcap_decode_mem" "$mode" "$work/hour.mcap" >/dev/null
ls -l "$work/hour.mcap" | awk '{print "hour.mcap:", $5, "bytes"}'
best_rust=""
for i in $(seq "$n"); do
  s=$(date +%s.%N)
  "$target/mlcp-audit" -q scan "$work/hour.mcap" --out "$work/scan" >/dev/null || [ $? -eq 3 ]
  e=$(date +%s.%N)
  t=$(echo "$e - $s" | bc -l)
  echo "mlcp-audit scan run $i: $t s"
  if [ -z "$best_rust" ] || (( $(echo "$t < $best_rust" | bc -l) )); then best_rust=$t; fi
done
py_json=$("$py" benches/python_baseline/scan_baseline.py "$work/hour.mcap" --repeat "$n")
echo "python: $py_json"
best_py=$(echo "$py_json" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["total_s"])')
echo "best: mlcp-audit $best_rust s, python $best_py s, ratio $(echo "$best_py / $best_rust" | bc -l | cut -c1-5)x"
