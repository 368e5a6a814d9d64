//! The model card: what a model is, what it was trained on, how well it does, how to rebuild it;
//! stored inside the model and written beside it as Markdown and JSON.

use super::metrics::Metrics;
use super::params::ForestParams;
use mlcp_features::FeatureSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;

/// The documented command that rebuilds `models/default.mlcp` and its card.
pub const REBUILD_COMMAND: &str = "scripts/rebuild_model.sh";

/// Logs per family in the fingerprint.
pub const SAMPLE_PER_FAMILY: usize = 2;

/// How a model's data was made, as far as the data directory tells.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// The command that rebuilds the bundled model from nothing.
    pub rebuild: String,
    /// The generation command (seed from `summary.json`, `--scenarios` from the path counts).
    pub generate: String,
    /// SHA-256 of the first frames of every family (see the module docs).
    pub family_sample_sha256: String,
    /// Family logs in the data.
    pub family_paths: usize,
}

/// Scripted scenario kinds that `generate --scenarios N` makes N of each (the simulator's
/// `ScenarioKind::ALL`; `mlcp-train` checks the two agree).
pub const SCENARIO_KINDS: usize = 4;

/// Everything a reader of a model needs to trust and reproduce it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelCard {
    pub name: String,
    /// `mlcp-audit` version that trained it.
    pub tool_version: String,
    /// What the model answers.
    pub task: String,
    /// The exact command that reproduces it.
    pub command: String,
    pub spec: Option<FeatureSpec>,
    /// The model family (`forest`, `dtw-svm`, `lstm`); absent on cards written before families.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<String>,
    /// What the detector is (architecture, training settings), for the families without `params`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family_note: Option<String>,
    /// The forest's settings (forests only).
    pub params: Option<ForestParams>,
    pub data: DataSummary,
    pub split: SplitSummary,
    pub metrics: CardMetrics,
    pub threshold: ThresholdInfo,
    /// Per-step features by how often the forest splits on them.
    pub top_features: Vec<FeatureUse>,
    /// Per-step features set to 0 in every training window (`train --ablate`), so the model
    /// never uses them; empty for a model trained on all features.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ablated_features: Vec<String>,
    /// Extra negative windows in the train part (`train --sliding-negatives`); they are
    /// counted in the data and split tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_negatives: Option<SlidingNegatives>,
    /// Extra positive windows in the train part (`train --sliding-positives`); they are
    /// counted in the data and split tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sliding_positives: Option<SlidingPositives>,
    /// The default alert policy when it is more than the model alone (`train --or-ttc`);
    /// absent: the model alone at [`ThresholdInfo::value`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alert_policy: Option<AlertPolicy>,
}

/// `train --or-ttc S --or-ttc-threshold P [--or-ttc-lateral L]`: by default `scan` alerts where the model's score
/// is strictly above `threshold` or the time-to-collision rule with horizon `ttc_s` fires
/// (`scan --model-only` scores with the model alone at [`ThresholdInfo::value`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AlertPolicy {
    pub ttc_s: f64,
    /// The model's threshold within the union.
    pub threshold: f64,
    /// The TTC rule extrapolates the other's motion across the ego's heading for at most this
    /// many seconds of its horizon (`train --or-ttc-lateral`; `scan --ttc-lateral`); absent:
    /// the whole horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ttc_lateral_s: Option<f64>,
    /// The TTC rule extrapolates accelerations, not constant velocities (`train
    /// --or-ttc-accel`; `scan --ttc-accel`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub ttc_accel: bool,
    /// How the policy was chosen (given by `train`, from outside training).
    pub method: String,
}

/// `train --sliding-positives H`: positive windows ending X + R … X + `up_to_s` seconds
/// before contact on the paths with a collision, added to the train part.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SlidingPositives {
    pub up_to_s: f64,
    /// How many were added.
    pub windows: usize,
}

/// `train --sliding-negatives S`: negative windows every `every_s` seconds over the paths
/// without a collision, added to the train part.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SlidingNegatives {
    pub every_s: f64,
    /// How many were added.
    pub windows: usize,
}

/// The training data.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DataSummary {
    pub dir: String,
    /// SHA-256 over `paths.parquet` and every frame file, in path-id order.
    pub sha256: String,
    pub n_paths: usize,
    pub n_windows: usize,
    /// Paths whose window falls outside a track (skipped).
    pub skipped_outside: usize,
    /// Windows per path type: [label 0, label 1].
    pub by_type: BTreeMap<String, [usize; 2]>,
    /// `seed` from the data directory's `summary.json` (the generator's seed), when present.
    #[serde(default)]
    pub generator_seed: Option<u64>,
    /// How the data is rebuilt and its checkable fingerprint (data with wide families).
    #[serde(default)]
    pub recipe: Option<Recipe>,
}

/// How the windows were split.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitSummary {
    pub grouped_by: String,
    pub fractions: [f64; 3],
    pub seed: u64,
    /// Windows per part: [negatives, positives].
    pub windows: BTreeMap<String, [usize; 2]>,
    pub batches: BTreeMap<String, usize>,
}

/// Held-out results.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CardMetrics {
    /// Test windows, alert when more than half the trees vote collision.
    pub test_majority: Metrics,
    /// Test windows, alert when the vote share exceeds the conformal threshold.
    pub test_at_threshold: Metrics,
    pub train_time_s: f64,
    pub n_trees: usize,
    pub n_nodes: usize,
}

/// The stored alert threshold.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ThresholdInfo {
    /// Alert when the vote share is strictly greater than this.
    pub value: f64,
    /// The false-alert rate on negative windows the threshold bounds (α).
    pub alert_fpr: f64,
    pub method: String,
    pub n_calibration_negatives: usize,
    pub calibration_false_alert_rate: f64,
    pub test_false_alert_rate: f64,
    /// Set with `train --threshold` (not calibrated: `alert_fpr` bounds nothing then). Left
    /// out of the card's JSON when false, so cards written before the flag read and compare
    /// as they did.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fixed: bool,
    /// Which negatives `n_calibration_negatives` counts when they are not the calibration
    /// part's (`train --threshold-folds`: out-of-fold negatives); absent: the calibration part's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub negatives: Option<String>,
}

impl ThresholdInfo {
    /// The negatives the threshold's rates are observed on, as the card's text names them.
    pub fn negatives_name(&self) -> &str {
        self.negatives.as_deref().unwrap_or("calibration negatives")
    }
}

/// How often the forest splits on one per-step feature (summed over the window's steps).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeatureUse {
    pub feature: String,
    pub splits: usize,
}

impl ModelCard {
    /// The card as Markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Model card: {}\n", self.name);
        let _ = writeln!(s, "{}\n", self.task);
        let _ = writeln!(s, "Reproduce with:\n\n```sh\n{}\n```\n", self.command);
        let _ = writeln!(s, "Trained by mlcp-audit {}.\n", self.tool_version);
        if let Some(spec) = &self.spec {
            let _ = writeln!(
                s,
                "## Features\n\nWindow of Y = {} s sampled every R = {} s ({} steps) ending X = {} s before the (potential) collision; {} features per step (version {}): {}. Time-to-collision capped at {} s. {} features in all.\n",
                spec.window_s, spec.step_s, spec.n_steps(), spec.lead_s, spec.step_features.len(),
                spec.version, spec.step_features.join(", "), spec.ttc_cap_s, spec.n_features()
            );
        }
        if let Some(p) = &self.params {
            let _ = writeln!(
                s,
                "## Model\n\nRandom forest ({:?} backend): {} trees, max depth {}, min samples per leaf {}, features per split {}, seed {}; {} nodes in all. Score = share of trees voting collision (a tree votes ½ where its leaf holds as many training windows of each label, bootstrap repeats counted).\n",
                p.backend, p.n_trees, p.max_depth, p.min_samples_leaf,
                p.mtry.map_or("√features".to_string(), |m| m.to_string()), p.seed, self.metrics.n_nodes
            );
        }
        if let (Some(f), Some(note)) = (&self.family, &self.family_note) {
            let _ = writeln!(s, "## Model\n\nFamily `{f}`. {note}.\n");
        }
        let d = &self.data;
        let _ = writeln!(
            s,
            "## Data\n\n`{}` (SHA-256 `{}`): {} paths, {} windows, {} paths skipped (window outside a track).\n",
            d.dir, d.sha256, d.n_paths, d.n_windows, d.skipped_outside
        );
        if let Some(r) = &d.recipe {
            let _ = writeln!(
                s,
                "Generated by `{}`; rebuilt with the model by `{}`. {} wide-family logs; SHA-256 of the first {} frames of each family: `{}`.\n",
                r.generate,
                r.rebuild,
                r.family_paths,
                SAMPLE_PER_FAMILY,
                r.family_sample_sha256
            );
        } else if let Some(seed) = d.generator_seed {
            // Scripted scenarios come in equal numbers per kind (`generate --scenarios N`).
            let n_scen: usize = d.by_type.get("scenario").map_or(0, |v| v[0] + v[1]);
            let scen = if n_scen > 0 {
                format!(" --scenarios {}", n_scen / SCENARIO_KINDS)
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "Generated with seed {seed} (`mlcp-audit generate --seed {seed}{scen} --out {}`).\n",
                d.dir
            );
        }
        if let Some(sn) = &self.sliding_negatives {
            let _ = writeln!(
                s,
                "Sliding negatives: {} windows ending every {} s over the paths without a collision (the ego with every other vehicle, where `scan` would score them) were added to the train part (`--sliding-negatives`); the tables below count them.\n",
                sn.windows, sn.every_s
            );
        }
        if let Some(sp) = &self.sliding_positives {
            let _ = writeln!(
                s,
                "Sliding positives: {} windows of the paths with a collision, ending up to {} s before the window at X, in steps of R (`--sliding-positives`), were added to the train part; the tables below count them.\n",
                sp.windows, sp.up_to_s
            );
        }
        if !self.ablated_features.is_empty() {
            let _ = writeln!(
                s,
                "Ablated: {} set to 0 at every step of every training window (`--ablate`), so the forest never splits on them.\n",
                self.ablated_features.join(", ")
            );
        }
        let _ = writeln!(s, "| path type | label 0 | label 1 |\n|---|---|---|");
        for (k, v) in &d.by_type {
            let _ = writeln!(s, "| {k} | {} | {} |", v[0], v[1]);
        }
        let sp = &self.split;
        let _ = writeln!(
            s,
            "\nSplit grouped by `{}` (fractions train/calibration/test {:?}, seed {}), stratified by label:\n",
            sp.grouped_by, sp.fractions, sp.seed
        );
        let _ = writeln!(
            s,
            "| part | batches | negatives | positives |\n|---|---|---|---|"
        );
        for (k, v) in &sp.windows {
            let b = sp.batches.get(k).copied().unwrap_or(0);
            let _ = writeln!(s, "| {k} | {b} | {} | {} |", v[0], v[1]);
        }
        let _ = writeln!(s, "\n## Held-out test metrics\n");
        let _ = writeln!(s, "| rule | recall | precision | F1 | balanced acc. | ROC-AUC | TP | FP | TN | FN |\n|---|---|---|---|---|---|---|---|---|---|");
        for (name, m) in [
            ("majority vote (> 0.5)", &self.metrics.test_majority),
            ("conformal threshold", &self.metrics.test_at_threshold),
        ] {
            let _ = writeln!(
                s,
                "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |",
                m.recall,
                m.precision,
                m.f1,
                m.balanced_accuracy,
                m.roc_auc,
                m.tp,
                m.fp,
                m.tn,
                m.fn_
            );
        }
        let _ = writeln!(s, "\nTraining time: {:.3} s.\n", self.metrics.train_time_s);
        let t = &self.threshold;
        if t.fixed {
            let _ = writeln!(
                s,
                "## Alert threshold\n\nAlert when the vote share > **{:.4}**.\n\nHow it was set: {}. Observed false-alert rate at it: {:.4} on the {} {}, {:.4} on test.\n",
                t.value, t.method, t.calibration_false_alert_rate, t.n_calibration_negatives,
                t.negatives_name(), t.test_false_alert_rate
            );
        } else {
            let _ = writeln!(
                s,
                "## Alert threshold\n\nAlert when the vote share > **{:.4}**.\n\nHow it was set: {}. It bounds the false-alert rate on negative windows at α = {} (given windows exchangeable with the {} {}). Observed false-alert rate: {:.4} on them, {:.4} on test.\n",
                t.value, t.method, t.alert_fpr, t.n_calibration_negatives, t.negatives_name(),
                t.calibration_false_alert_rate, t.test_false_alert_rate
            );
        }
        if let Some(a) = &self.alert_policy {
            let along = if a.ttc_accel {
                "each vehicle extrapolated with its acceleration along its path (a braking one stops)"
            } else {
                "at constant velocity"
            };
            let motion = match a.ttc_lateral_s {
                Some(l) => format!(
                    "{along}, the other's motion across the ego's heading for at most **{l} s** of it"
                ),
                None => along.to_string(),
            };
            let _ = writeln!(
                s,
                "## Alert policy\n\n`scan` alerts by default where the vote share > **{:.4}** or the time-to-collision rule fires (the boxes touch within **{} s** {motion}); `scan --model-only` alerts with the model alone at the threshold above.\n\nHow it was set: {}.\n",
                a.threshold, a.ttc_s, a.method
            );
        }
        if !self.top_features.is_empty() {
            let _ = writeln!(
                s,
                "## Features the forest splits on most\n\n| feature | splits |\n|---|---|"
            );
            for f in &self.top_features {
                let _ = writeln!(s, "| {} | {} |", f.feature, f.splits);
            }
        }
        s
    }
}
