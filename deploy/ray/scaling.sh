#!/usr/bin/env bash
# How a Ray fleet scan's throughput grows from 1 to 2 workers on this machine (issue 15, item 5).
#   bash deploy/ray/scaling.sh PYTHON [COPIES] [SHARDS]
# PYTHON: a Python with deploy/ray/requirements.txt installed. The inputs are the SUMO corpus's
# 104 CSV logs copied COPIES times (default 10: 1,040 small logs). For 1 and then 2 worker
# processes (`ray start --num-cpus`), a local head node is started in a private network namespace
# (loopback only), the driver scans the logs in SHARDS shards (default 8) with the release binary,
# each scan on one thread (the driver passes `--jobs 1`: one CPU per shard), and the wall time
# and logs/s are printed.
set -euo pipefail
cd "$(dirname "$0")/../.."
py="$1"; copies="${2:-10}"; shards="${3:-8}"
ray_bin="$(dirname "$py")/ray"
cargo build --release -q --bin mlcp-audit
td="${CARGO_TARGET_DIR:-target}"
case "$td" in /*) ;; *) td="$PWD/$td" ;; esac
bin="$td/release/mlcp-audit"
work="$(mktemp -d /tmp/ray-scaling-XXXX)"; trap 'rm -rf "$work"' EXIT
for c in $(seq "$copies"); do
  mkdir -p "$work/logs/$c"
  for f in validation/sumo/*/csv/*.csv; do cp "$f" "$work/logs/$c/"; done
done
n=$(find "$work/logs" -name '*.csv' | wc -l)
echo "$n logs, $(du -sh "$work/logs" | cut -f1), $shards shards"
for cpus in 1 2; do
  cat > "$work/run.sh" <<EOF
set -e
ip link set lo up
"$ray_bin" start --head --node-ip-address=127.0.0.1 --port=6399 --num-cpus=$cpus \
  --include-dashboard=false --disable-usage-stats --temp-dir="$work/ray-$cpus" >/dev/null 2>&1
s=\$(date +%s.%N)
"$py" deploy/ray/driver.py --address 127.0.0.1:6399 --binary "$bin" \
  --inputs "$work/logs" --out "$work/out-$cpus" --shards $shards --no-report -- --ttc 2.5 >/dev/null
e=\$(date +%s.%N)
"$ray_bin" stop --force >/dev/null 2>&1 || true
echo "\$s \$e"
EOF
  read -r s e < <(unshare --net bash "$work/run.sh" | tail -1)
  wall=$(echo "$e - $s" | bc -l)
  echo "workers=$cpus: $(printf '%.2f' "$wall") s, $(echo "$n / $wall" | bc -l | xargs printf '%.0f') logs/s"
done
