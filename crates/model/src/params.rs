//! Random-forest hyperparameters and the learner that grows the trees: part of a model's card
//! (the training itself is in `mlcp-train`).

use crate::ModelError;
use serde::{Deserialize, Serialize};

/// Which learner grows the trees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// Our histogram CART, `mtry` features per split, parallel (default).
    Cart,
    /// linfa-trees `DecisionTree`s on bootstrap samples and a per-tree feature subset, parallel.
    /// Not bit-for-bit repeatable: linfa-trees picks a tied leaf's class in `HashMap` order.
    LinfaTrees,
    /// linfa-ensemble 0.8.1 `RandomForestParams` (sequential, per-tree feature subset).
    LinfaEnsemble,
}

/// Random-forest hyperparameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForestParams {
    pub n_trees: usize,
    /// Deepest split level (a tree of depth d has at most 2^d leaves).
    pub max_depth: usize,
    pub min_samples_leaf: u32,
    /// Features tried per split (CART); `None` = ⌈√features⌉.
    pub mtry: Option<usize>,
    /// Share of features each linfa tree sees (linfa backends only).
    pub feature_proportion: f64,
    pub seed: u64,
    pub backend: Backend,
}

impl Default for ForestParams {
    fn default() -> Self {
        ForestParams {
            n_trees: 100,
            max_depth: 16,
            min_samples_leaf: 1,
            mtry: None,
            feature_proportion: 0.5,
            seed: 0,
            backend: Backend::Cart,
        }
    }
}

impl ForestParams {
    /// Checks the values; the error names the flag to fix.
    pub fn check(&self) -> Result<(), ModelError> {
        let bad = |flag: &'static str, what: String| Err(ModelError::Params { flag, what });
        if self.n_trees == 0 || self.n_trees > 100_000 {
            return bad(
                "--trees",
                format!("must be 1..=100000, got {}", self.n_trees),
            );
        }
        if self.max_depth == 0 || self.max_depth > 64 {
            return bad(
                "--max-depth",
                format!("must be 1..=64, got {}", self.max_depth),
            );
        }
        if self.min_samples_leaf == 0 {
            return bad("--min-samples-leaf", "must be at least 1".into());
        }
        if self.mtry == Some(0) {
            return bad("--mtry", "must be at least 1".into());
        }
        if !(self.feature_proportion > 0.0 && self.feature_proportion <= 1.0) {
            return bad(
                "--feature-proportion",
                format!("must be in (0, 1], got {}", self.feature_proportion),
            );
        }
        Ok(())
    }

    /// Features tried per split for `n_features`.
    pub fn mtry_for(&self, n_features: usize) -> usize {
        self.mtry
            .unwrap_or_else(|| (n_features as f64).sqrt().ceil() as usize)
            .clamp(1, n_features.max(1))
    }
}
