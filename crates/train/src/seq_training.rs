//! `train --family dtw-svm|lstm`: the sequence detectors through the same grouped split,
//! conformal threshold, held-out metrics and model card as the forest
//! ([`crate::training::train_model`]). The LSTM stops early on a batch-grouped fifth of the
//! train part ([`validation_mask`]), never on the calibration part (whose negatives set the
//! threshold) or the test part.

use crate::data::{PathMeta, WindowSet};
use crate::split::{grouped_split, Part};
use crate::training::{calibrate_and_card, check_alert_fpr, train_model, Fitted, TrainConfig};
use mlcp_model::dtw_svm::DtwSvmParams;
use mlcp_model::{Detector, Mlcp, ModelError};
use std::time::Instant;

/// Which detector `train` fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Family {
    /// Random forest over the flattened window (the bundled model's family).
    Forest,
    /// SVM with the kernel exp(−γ·DTW) over the per-step sequences.
    DtwSvm,
    /// LSTM over the per-step sequences (training needs a build with the `lstm` feature).
    Lstm,
}

impl Family {
    /// The tag as on the command line and in model files.
    pub fn as_str(self) -> &'static str {
        match self {
            Family::Forest => "forest",
            Family::DtwSvm => "dtw-svm",
            Family::Lstm => "lstm",
        }
    }
}

/// The early-stopping windows of `set`: a batch-grouped, label-stratified fifth (seeded).
pub fn validation_mask(paths: &[PathMeta], set: &WindowSet, seed: u64) -> Vec<bool> {
    let groups: Vec<u64> = set.path_index.iter().map(|&p| paths[p].batch_id).collect();
    grouped_split(&groups, &set.y, [0.8, 0.2, 0.0], seed)
        .into_iter()
        .map(|p| p == Part::Calibration)
        .collect()
}

/// Trains a model of `family` (the forest through [`train_model`]).
pub fn train_family(
    family: Family,
    cfg: &TrainConfig,
    paths: &[PathMeta],
    set: &WindowSet,
    parts: &[Part],
) -> Result<Mlcp, ModelError> {
    check_alert_fpr(cfg.alert_fpr)?;
    let train = set.subset(|i| parts[i] == Part::Train);
    let step_dim = cfg.spec.step_features.len();
    let t0 = Instant::now();
    let detector = match family {
        Family::Forest => return train_model(cfg, paths, set, parts),
        Family::DtwSvm => {
            let p = DtwSvmParams {
                seed: cfg.params.seed,
                ..Default::default()
            };
            Detector::DtwSvm(crate::dtw_svm::fit(
                &train.x,
                &train.y,
                train.n_features,
                step_dim,
                &p,
            )?)
        }
        Family::Lstm => lstm_detector(cfg, paths, &train, step_dim)?,
    };
    let train_time_s = t0.elapsed().as_secs_f64();
    let calib = set.subset(|i| parts[i] == Part::Calibration);
    let test = set.subset(|i| parts[i] == Part::Test);
    let neg: Vec<f64> = detector
        .score_rows(&calib.x, cfg.spec.n_features())
        .into_iter()
        .zip(&calib.y)
        .filter(|(_, &y)| y == 0)
        .map(|(s, _)| s)
        .collect();
    let fitted = Fitted {
        family: Some(detector.family().into()),
        family_note: Some(detector.describe()),
        params: None,
        train_time_s,
        n_trees: 0,
        n_nodes: 0,
        score_name: "score",
        top_features: Vec::new(),
        calib_negatives: neg,
        test_scores: detector.score_rows(&test.x, cfg.spec.n_features()),
    };
    let (threshold, card) = calibrate_and_card(cfg, paths, set, parts, &test.y, fitted)?;
    Mlcp::with_detector(cfg.spec.clone(), detector, threshold, card)
}

#[cfg(feature = "lstm")]
fn lstm_detector(
    cfg: &TrainConfig,
    paths: &[PathMeta],
    train: &WindowSet,
    step_dim: usize,
) -> Result<Detector, ModelError> {
    let d = mlcp_model::lstm_net::LstmParams::default();
    let p = mlcp_model::lstm_net::LstmParams {
        seed: cfg.params.seed,
        hidden: cfg.lstm_hidden.unwrap_or(d.hidden),
        max_epochs: cfg.lstm_epochs.unwrap_or(d.max_epochs),
        ..d
    };
    let val = validation_mask(paths, train, p.seed);
    Ok(Detector::Lstm(crate::lstm::fit(train, &val, step_dim, &p)?))
}

#[cfg(not(feature = "lstm"))]
fn lstm_detector(
    _: &TrainConfig,
    _: &[PathMeta],
    _: &WindowSet,
    _: usize,
) -> Result<Detector, ModelError> {
    Err(ModelError::Training(
        "this build cannot train an LSTM: build with `--features lstm` (LSTM model files load and score in every build)".into(),
    ))
}
