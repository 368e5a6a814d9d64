#!/bin/sh
# Rebuilds the bundled model (models/default.mlcp and its card) from nothing: the generation
# recipe, then training with the settings chosen on validation data (docs/, "The bundled
# model"). The alert threshold 0.3 was chosen on the SUMO ordinary corpus's validation part
# (reports/eval-transfer-choice/selection_rule.md, stop 27), so it is stored, not re-fitted.
# The default alert policy, the model at 0.45 (0.4 until stop 30) or the TTC rule at 2.5 s, was chosen on the same
# validation logs (selection_rule.md, stop 28) and is stored on the card too, with the TTC
# rule's lateral cap of 1.5 s (chosen on validation at 16:01 and tested once on the third
# hold-outs, stop 28; adopted in stop 29) and its extrapolation of accelerations (chosen on
# validation in stop 29, rule log 18:25-18:28). The union's model threshold moved from 0.4 to
# 0.45 in stop 30 (chosen on every spent SUMO set pooled as validation, rule log 21:06-21:07).
# For recorded traffic (issue 32) the union's TTC horizon became 2.0 s and the model's threshold
# 0.55, chosen on the recorded corpus's validation part and the spent SUMO sets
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
