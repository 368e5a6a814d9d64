#!/bin/sh
# Rebuilds the bundled model (models/default.mlcp and its card) from nothing: the generation
# recipe, then training with the settings chosen on validation data (docs/method.md, "The
# bundled model"). The alert threshold 0.3 was chosen on the SUMO ordinary corpus's validation
# part, so it is stored, not re-fitted. The card's alert policy (the model at 0.55 for
# same-direction traffic, or the TTC rule at 2.0 s with braking extrapolated and a 1.5 s lateral
# cap) was chosen on the recorded corpus's validation part and the spent SUMO sets
# (docs/results/real-traffic/choice.md).
# Usage: scripts/rebuild_model.sh [DATA_DIR]   (default data/gen-default; gitignored)
set -eu
cd "$(dirname "$0")/.."
data="${1:-data/gen-default}"
bin="${CARGO_TARGET_DIR:-target}/release/mlcp-audit"
cargo build --release --quiet
rm -rf "$data"
"$bin" generate --seed 0 --scenarios 60 --out "$data"
"$bin" train --data "$data" --out models/default.mlcp --seed 0 --max-depth 16 --min-samples-leaf 10 \
    --sliding-negatives 5 --threshold-folds 5 --alert-fpr 0.05 --threshold 0.3 \
    --or-ttc 2 --or-ttc-threshold 0.55 --or-ttc-lateral 1.5 --or-ttc-accel
