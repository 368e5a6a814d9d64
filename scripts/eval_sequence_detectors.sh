#!/usr/bin/env bash
# Issue 16's numbers in one command: the forest, the DTW-kernel SVM and the LSTM on the same data
# — Table I and lead time X = 1..5 s (`eval`), then one model file per family (`train --family`)
# scored on the SUMO corpus (`eval --experiment transfer`) with its alert threshold chosen on the
# corpus's validation part only and the reported part scored once with it.
#
#   scripts/eval_sequence_detectors.sh [DATA_DIR] [OUT_DIR]
#
# DATA_DIR defaults to data/gen-default (made with the bundled model's recipe,
# `mlcp-audit generate --seed 0 --scenarios 60`, when missing); OUT_DIR to reports/eval-seq.
# Builds the binary with the `lstm` feature: release, or the dev profile with PROFILE=dev (our
# crate is optimised there too; candle is not, so LSTM training is slower).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-data/gen-default}"
out="${2:-reports/eval-seq}"
if [ "${PROFILE:-release}" = dev ]; then
  cargo build --features lstm
  bin="${CARGO_TARGET_DIR:-target}/debug/mlcp-audit"
else
  cargo build --release --features lstm
  bin="${CARGO_TARGET_DIR:-target}/release/mlcp-audit"
fi
if [ ! -f "$data/paths.parquet" ]; then
  "$bin" generate --seed 0 --scenarios 60 --out "$data"
fi
mkdir -p "$out"
"$bin" eval --data "$data" --experiment table1 --no-linfa-forests --out "$out/table1"
"$bin" eval --data "$data" --experiment lead-time --no-linfa-forests --out "$out/lead-time"
for family in forest dtw-svm lstm; do
  "$bin" train --data "$data" --family "$family" --seed 0 --alert-fpr 0.02 \
    --out "$out/models/$family.mlcp"
  "$bin" eval --experiment transfer --model "$out/models/$family.mlcp" \
    --threshold-from-validation --part reported --out "$out/transfer-$family"
done
echo "reports in $out"
