//! The training pipeline shared by `train` and `eval`: windows → grouped split → forest →
//! conformal threshold on calibration negatives → held-out metrics → model card.

use crate::data::{PathMeta, WindowSet};
use crate::fit_forest;
use crate::split::{grouped_split, Part};
use mlcp_features::FeatureSpec;
use mlcp_model::card::{
    CardMetrics, DataSummary, FeatureUse, ModelCard, SplitSummary, ThresholdInfo,
};
use mlcp_model::{conformal_threshold, ForestParams, Metrics, Mlcp, ModelError};
use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

/// Default train / calibration / test fractions (by batch).
pub const DEFAULT_FRACTIONS: [f64; 3] = [0.6, 0.2, 0.2];

/// Everything `train` needs besides the windows.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    pub name: String,
    pub spec: FeatureSpec,
    pub params: ForestParams,
    pub alert_fpr: f64,
    pub fractions: [f64; 3],
    pub command: String,
    pub data_dir: String,
    pub data_hash: String,
    /// The LSTM's hidden units and epoch cap (`train --lstm-hidden/--lstm-epochs`); `None`
    /// keeps `LstmParams`' defaults. Only the LSTM reads them.
    pub lstm_hidden: Option<usize>,
    pub lstm_epochs: Option<usize>,
    /// `train --threshold-folds K`: set the forest's threshold on out-of-fold scores of every
    /// negative of the train and calibration parts (K batch-grouped folds) instead of on the
    /// calibration part alone. `None`: split-conformal, as the bundled model.
    pub threshold_folds: Option<usize>,
    /// `train --threshold P` (forest only): store `P` as the alert threshold instead of the
    /// conformal one (chosen outside training, e.g. on validation logs); the card records the
    /// conformal threshold it replaces and the false-alert rates observed at `P`.
    pub fixed_threshold: Option<f64>,
    /// `train --ablate`: the per-step features the windows were stripped of (recorded in the
    /// card; the stripping itself is [`WindowSet::ablate`], done before the split).
    pub ablated: Vec<String>,
    /// `train --sliding-negatives`: what was added to the train part.
    pub sliding: Option<mlcp_model::card::SlidingNegatives>,
    /// `train --sliding-positives`: what was added to the train part.
    pub sliding_positives: Option<mlcp_model::card::SlidingPositives>,
    /// The data's recipe, when it has wide families.
    pub recipe: Option<crate::recipe::Recipe>,
    /// `train --or-ttc S [--or-ttc-threshold P]`: the default alert policy stored on the card.
    pub alert_policy: Option<mlcp_model::card::AlertPolicy>,
}

/// Splits a window set by batch, stratified by label.
pub fn split_windows(
    paths: &[PathMeta],
    set: &WindowSet,
    fractions: [f64; 3],
    seed: u64,
) -> Vec<Part> {
    let groups: Vec<u64> = set.path_index.iter().map(|&p| paths[p].batch_id).collect();
    grouped_split(&groups, &set.y, fractions, seed)
}

/// Fits on `train`, returning the forest and the seconds the fit took.
pub fn timed_fit(
    set: &WindowSet,
    params: &ForestParams,
) -> Result<(mlcp_model::FlatForest, f64), ModelError> {
    let t0 = Instant::now();
    let forest = fit_forest(&set.x, &set.y, set.n_features, params)?;
    Ok((forest, t0.elapsed().as_secs_f64()))
}

/// Trains the model on the train part, sets the threshold on the calibration part, measures on
/// the test part, and writes the card.
pub fn train_model(
    cfg: &TrainConfig,
    paths: &[PathMeta],
    set: &WindowSet,
    parts: &[Part],
) -> Result<Mlcp, ModelError> {
    check_alert_fpr(cfg.alert_fpr)?;
    let train = set.subset(|i| parts[i] == Part::Train);
    let calib = set.subset(|i| parts[i] == Part::Calibration);
    let test = set.subset(|i| parts[i] == Part::Test);
    let (forest, train_time_s) = timed_fit(&train, &cfg.params)?;
    let neg: Vec<f64> = match cfg.threshold_folds {
        Some(k) => out_of_fold_negatives(paths, set, parts, &cfg.params, k)?,
        None => (0..calib.len())
            .filter(|&i| calib.y[i] == 0)
            .map(|i| forest.score(calib.row(i)))
            .collect(),
    };
    let test_scores = forest.score_rows(&test.x);
    let fixed = cfg.fixed_threshold.map(|p| {
        let calib_fa = neg.iter().filter(|&&s| s > p).count() as f64 / neg.len().max(1) as f64;
        (p, calib_fa, Metrics::from_scores(&test_scores, &test.y, p))
    });
    let fitted = Fitted {
        family: None,
        family_note: None,
        params: Some(cfg.params.clone()),
        train_time_s,
        n_trees: forest.n_trees(),
        n_nodes: forest.n_nodes(),
        score_name: "vote share",
        top_features: top_features(&cfg.spec, &forest),
        calib_negatives: neg,
        test_scores,
    };
    let (mut threshold, mut card) = calibrate_and_card(cfg, paths, set, parts, &test.y, fitted)?;
    if let Some(k) = cfg.threshold_folds {
        let pool = match &cfg.sliding {
            Some(sn) => format!(
                " (the train part's {} sliding negatives included)",
                sn.windows
            ),
            None => String::new(),
        };
        card.threshold.negatives = Some("out-of-fold negatives".into());
        card.threshold.method = format!(
            "cross-conformal: the ⌈(n+1)(1-α)⌉-th smallest vote share of the n negatives of the train and calibration parts{pool}, each scored by a forest fitted without its batch's fold ({k} batch-grouped folds)"
        );
    }
    if let Some((p, calib_fa, at)) = fixed {
        let t = &mut card.threshold;
        t.method = format!(
            "given by `train --threshold {p}`, chosen outside training (e.g. on validation logs), not calibrated; the conformal rule at α = {} gave {:.4} ({})",
            t.alert_fpr, t.value, t.method
        );
        t.fixed = true;
        t.value = p;
        t.calibration_false_alert_rate = calib_fa;
        t.test_false_alert_rate = at.false_alert_rate();
        card.metrics.test_at_threshold = at;
        threshold = p;
    }
    Mlcp::new(cfg.spec.clone(), forest, threshold, card)
}

/// Out-of-fold vote shares of the negatives of the train and calibration parts: their batches
/// are dealt into `k` folds (shuffled, seeded by the forest's seed), and each fold's negatives
/// are scored by a forest (the same parameters) fitted on the other folds of both parts.
pub fn out_of_fold_negatives(
    paths: &[PathMeta],
    set: &WindowSet,
    parts: &[Part],
    params: &ForestParams,
    k: usize,
) -> Result<Vec<f64>, ModelError> {
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    if k < 2 {
        return Err(ModelError::Params {
            flag: "--threshold-folds",
            what: format!("must be at least 2, got {k}"),
        });
    }
    let pool = |i: usize| parts[i] != Part::Test;
    let batch = |i: usize| paths[set.path_index[i]].batch_id;
    let mut batches: Vec<u64> = (0..set.len()).filter(|&i| pool(i)).map(batch).collect();
    batches.sort_unstable();
    batches.dedup();
    let mut rng = rand::rngs::StdRng::seed_from_u64(params.seed ^ 0xC0F0_1D5E_ED00_0001);
    batches.shuffle(&mut rng);
    let fold_of: BTreeMap<u64, usize> = batches
        .iter()
        .enumerate()
        .map(|(j, &b)| (b, j % k))
        .collect();
    let fold = |i: usize| fold_of[&batch(i)];
    let mut neg = Vec::new();
    for f in 0..k {
        let fit = set.subset(|i| pool(i) && fold(i) != f);
        let (forest, _) = timed_fit(&fit, params)?;
        neg.extend(
            (0..set.len())
                .filter(|&i| pool(i) && fold(i) == f && set.y[i] == 0)
                .map(|i| forest.score(set.row(i))),
        );
    }
    Ok(neg)
}

/// `--alert-fpr` is a rate in (0, 1).
pub(crate) fn check_alert_fpr(alert_fpr: f64) -> Result<(), ModelError> {
    if alert_fpr > 0.0 && alert_fpr < 1.0 {
        return Ok(());
    }
    Err(ModelError::Params {
        flag: "--alert-fpr",
        what: format!("must be in (0, 1), got {alert_fpr}"),
    })
}

/// A fitted detector as its card and threshold need it: what it is, and its scores on the
/// calibration negatives and on the test part.
pub(crate) struct Fitted {
    pub family: Option<String>,
    pub family_note: Option<String>,
    pub params: Option<ForestParams>,
    pub train_time_s: f64,
    pub n_trees: usize,
    pub n_nodes: usize,
    /// What the detector's score is, for the card ("vote share", "score").
    pub score_name: &'static str,
    pub top_features: Vec<FeatureUse>,
    pub calib_negatives: Vec<f64>,
    pub test_scores: Vec<f64>,
}

/// The steps every family's training shares after the fit: the conformal threshold on the
/// calibration negatives, the test metrics (labels `test_y`) at 0.5 and at the threshold, and
/// the model card.
pub(crate) fn calibrate_and_card(
    cfg: &TrainConfig,
    paths: &[PathMeta],
    set: &WindowSet,
    parts: &[Part],
    test_y: &[u8],
    fitted: Fitted,
) -> Result<(f64, ModelCard), ModelError> {
    let neg = &fitted.calib_negatives;
    let threshold = calibrated_threshold(neg, cfg.alert_fpr)?;
    let at_threshold = Metrics::from_scores(&fitted.test_scores, test_y, threshold);
    let card = ModelCard {
        name: cfg.name.clone(),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        task: task(&cfg.spec),
        command: cfg.command.clone(),
        spec: Some(cfg.spec.clone()),
        family: fitted.family,
        family_note: fitted.family_note,
        params: fitted.params,
        data: data_summary(cfg, paths, set),
        split: split_summary(paths, set, parts, cfg),
        metrics: CardMetrics {
            test_majority: Metrics::from_scores(&fitted.test_scores, test_y, 0.5),
            test_at_threshold: at_threshold.clone(),
            train_time_s: fitted.train_time_s,
            n_trees: fitted.n_trees,
            n_nodes: fitted.n_nodes,
        },
        threshold: threshold_info(
            threshold,
            cfg.alert_fpr,
            fitted.score_name,
            neg,
            &at_threshold,
        ),
        top_features: fitted.top_features,
        ablated_features: cfg.ablated.clone(),
        sliding_negatives: cfg.sliding.clone(),
        sliding_positives: cfg.sliding_positives.clone(),
        alert_policy: cfg.alert_policy.clone(),
    };
    Ok((threshold, card))
}

/// The split-conformal threshold on the calibration negatives' scores `neg`.
pub(crate) fn calibrated_threshold(neg: &[f64], alert_fpr: f64) -> Result<f64, ModelError> {
    conformal_threshold(neg, alert_fpr).ok_or_else(|| {
        ModelError::Training(format!(
            "{} calibration negative windows cannot bound the false-alert rate at {} (need at least {}); use more data or a larger --alert-fpr",
            neg.len(),
            alert_fpr,
            (1.0 / alert_fpr - 1.0).ceil()
        ))
    })
}

/// The card's threshold section: `value` set on the calibration negatives' `score`s `neg`.
pub(crate) fn threshold_info(
    value: f64,
    alert_fpr: f64,
    score: &str,
    neg: &[f64],
    test_at: &Metrics,
) -> ThresholdInfo {
    let calib_fa = neg.iter().filter(|&&s| s > value).count() as f64 / neg.len().max(1) as f64;
    ThresholdInfo {
        value,
        alert_fpr,
        method: format!(
            "split-conformal: the ⌈(n+1)(1-α)⌉-th smallest {score} of the n calibration negatives"
        ),
        n_calibration_negatives: neg.len(),
        calibration_false_alert_rate: calib_fa,
        test_false_alert_rate: test_at.false_alert_rate(),
        fixed: false,
        negatives: None,
    }
}

/// The card's task sentence.
pub(crate) fn task(spec: &FeatureSpec) -> String {
    format!(
        "Imminent-collision MLCP: from {} s of the adversary's kinematics relative to the ego, predict whether it collides with the ego {} s after the window ends (cut-in by an adjacent-lane vehicle).",
        spec.window_s, spec.lead_s
    )
}

pub(crate) fn data_summary(cfg: &TrainConfig, paths: &[PathMeta], set: &WindowSet) -> DataSummary {
    let mut by_type: BTreeMap<String, [usize; 2]> = BTreeMap::new();
    for (&p, &y) in set.path_index.iter().zip(&set.y) {
        by_type
            .entry(paths[p].path_type.as_str().into())
            .or_default()[y as usize] += 1;
    }
    DataSummary {
        dir: cfg.data_dir.clone(),
        sha256: cfg.data_hash.clone(),
        n_paths: paths.len(),
        n_windows: set.len(),
        skipped_outside: set.skipped,
        by_type,
        generator_seed: generator_seed(&cfg.data_dir),
        recipe: cfg.recipe.clone().map(|mut r| {
            let seed = generator_seed(&cfg.data_dir).unwrap_or(0);
            let scenarios = paths
                .iter()
                .filter(|p| p.path_type == mlcp_ce::PathType::Scenario)
                .count()
                .saturating_sub(r.family_paths)
                / mlcp_sim::scenario::ScenarioKind::ALL.len();
            let dir = std::path::Path::new(&cfg.data_dir);
            let config = if mlcp_ce::made_with_custom_config(dir) {
                format!(" --config {}", dir.join(mlcp_ce::CONFIG_FILE).display())
            } else {
                String::new()
            };
            r.generate = format!(
                "mlcp-audit generate{config} --seed {seed} --scenarios {scenarios} --out {}",
                cfg.data_dir
            );
            r
        }),
    }
}

/// The `seed` recorded in `DIR/summary.json`, if any.
fn generator_seed(dir: &str) -> Option<u64> {
    let text = std::fs::read(std::path::Path::new(dir).join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    v.get("seed")?.as_u64()
}

pub(crate) fn split_summary(
    paths: &[PathMeta],
    set: &WindowSet,
    parts: &[Part],
    cfg: &TrainConfig,
) -> SplitSummary {
    let mut windows: BTreeMap<String, [usize; 2]> = BTreeMap::new();
    let mut batches: BTreeMap<String, BTreeSet<u64>> = BTreeMap::new();
    for i in 0..set.len() {
        let k = parts[i].as_str().to_string();
        windows.entry(k.clone()).or_default()[set.y[i] as usize] += 1;
        batches
            .entry(k)
            .or_default()
            .insert(paths[set.path_index[i]].batch_id);
    }
    SplitSummary {
        grouped_by: "batch_id".into(),
        fractions: cfg.fractions,
        seed: cfg.params.seed,
        windows,
        batches: batches.into_iter().map(|(k, v)| (k, v.len())).collect(),
    }
}

/// Per-step features ranked by split count (summed over steps), top 10.
fn top_features(spec: &FeatureSpec, forest: &mlcp_model::FlatForest) -> Vec<FeatureUse> {
    let per = spec.step_features.len().max(1);
    let mut sums = vec![0usize; per];
    for (f, c) in forest.split_counts().into_iter().enumerate() {
        sums[f % per] += c;
    }
    let mut v: Vec<FeatureUse> = spec
        .step_features
        .iter()
        .zip(sums)
        .map(|(f, splits)| FeatureUse {
            feature: f.clone(),
            splits,
        })
        .collect();
    v.sort_by(|a, b| b.splits.cmp(&a.splits).then(a.feature.cmp(&b.feature)));
    v.truncate(10);
    v
}
