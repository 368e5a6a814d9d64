//! Machine-learned correctness properties, as files and for inference: the detectors (random
//! forest, DTW-kernel SVM, LSTM) in their stored forms and how they score, save/load with a
//! versioned format, metrics, the conformal alert threshold and the model card. Fitting is in
//! `mlcp-train`; this crate knows no training, scanning or evaluation.
//!
//! Why our own trees: linfa-ensemble 0.8.1's `RandomForestParams` fits sequentially, samples
//! features once per tree, has no vote shares and breaks vote ties by `HashMap` order; and
//! linfa-trees' `DecisionTree` scans every row of the data set for every feature at every node
//! with hash-map class counts. Both are kept as backends ([`Backend::LinfaEnsemble`],
//! [`Backend::LinfaTrees`]) and measured against our histogram CART ([`Backend::Cart`]) in
//! `benches/forest.rs`; all three produce the same [`FlatForest`].
//!
//! ```no_run
//! use mlcp_model::ModelSource;
//! // `--model` / `$MLCP_AUDIT_MODEL` / the model built into the binary, in that order.
//! let model = ModelSource::resolve(None).load()?.model;
//! let window = vec![0.0; model.spec().n_features()];
//! let alert = model.score(&window) > model.threshold();
//! # Ok::<(), mlcp_model::ModelError>(())
//! ```

pub mod bundled;
pub mod card;
pub mod compiled;
pub mod detector;
pub mod dtw;
pub mod dtw_svm;
pub mod forest;
pub mod lstm_net;
pub mod metrics;
mod model;
pub mod params;

pub use bundled::{LoadedModel, ModelSource};
pub use card::ModelCard;
pub use compiled::CompiledForest;
pub use detector::Detector;
pub use forest::{FlatForest, ForestError};
pub use metrics::{conformal_threshold, roc_auc, Metrics};
pub use model::{Mlcp, MODEL_FORMAT, MODEL_FORMAT_VERSION};
pub use params::{Backend, ForestParams};

use mlcp_features::SpecError;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Environment variable that overrides the bundled model's path.
pub const MODEL_ENV: &str = "MLCP_AUDIT_MODEL";

/// Why a model could not be trained, loaded or used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("cannot read or write model file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("not an mlcp-audit model file: {0}")]
    NotAModel(String),
    #[error("model file format version {found} is not supported (this build reads version {supported}); retrain with `mlcp-audit train`")]
    FormatVersion { found: u32, supported: u32 },
    #[error("in model file {path}: {source}")]
    InFile {
        path: PathBuf,
        source: Box<ModelError>,
    },
    #[error("feature spec: {0}")]
    Spec(#[from] SpecError),
    #[error("corrupt forest: {0}")]
    Forest(#[from] ForestError),
    #[error("the forest expects {model} features per window, the feature spec gives {spec}")]
    FeatureCount { model: usize, spec: usize },
    #[error("alert threshold {0} is not in [0, 1]")]
    Threshold(f64),
    #[error("invalid {flag}: {what}")]
    Params { flag: &'static str, what: String },
    #[error("cannot train: {0}")]
    Training(String),
}

impl ModelError {
    /// Wraps the error with the file it concerns (I/O errors name it already).
    pub fn at(self, path: &Path) -> ModelError {
        match self {
            e @ ModelError::Io { .. } => e,
            e => ModelError::InFile {
                path: path.to_path_buf(),
                source: Box::new(e),
            },
        }
    }
}
