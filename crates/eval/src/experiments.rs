//! The paper's experiments on our data: Table I (forest vs SVM vs TTC and RSS rules on the
//! grouped test split), lead time (F1 for X = 1..5 s, Fig. 7), rudimentary (train on core pairs,
//! count rudimentary paths misclassified) and variants (train on core, test on variants, Table II).

use mlcp_features::FeatureSpec;
use mlcp_model::dtw_svm::DtwSvmParams;
use mlcp_model::lstm_net::LstmParams;
use mlcp_model::{Backend, ForestParams, Metrics, Mlcp, ModelError};
use mlcp_train::baselines::{RssParams, SvmModel, SvmParams, TtcRule};
use mlcp_train::data::{PathMeta, PathType, WindowSet};
use mlcp_train::split::Part;
use mlcp_train::training::{split_windows, timed_fit, DEFAULT_FRACTIONS};
use serde::Serialize;
use std::borrow::Cow;
use std::time::Instant;

/// One classifier's held-out result.
#[derive(Clone, Debug, Serialize)]
pub struct ModelRow {
    pub model: String,
    pub metrics: Metrics,
    /// Seconds to fit on the training windows (NaN when nothing is fitted).
    pub train_time_s: f64,
    pub note: String,
    /// F1 on each test split (one entry for a single split).
    pub f1_splits: Vec<f64>,
    /// Test windows and misclassified ones per path type (our forest's row only; empty
    /// elsewhere).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub by_path_type: Vec<TypeErrors>,
}

impl ModelRow {
    /// A row of one test split.
    pub fn new(
        model: impl Into<String>,
        metrics: Metrics,
        train_time_s: f64,
        note: String,
    ) -> Self {
        ModelRow {
            model: model.into(),
            f1_splits: vec![metrics.f1],
            metrics,
            train_time_s,
            note,
            by_path_type: Vec::new(),
        }
    }
}

/// How one path type's test windows fared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TypeErrors {
    pub path_type: String,
    pub windows: usize,
    pub misclassified: usize,
}

/// [`TypeErrors`] of alerts `pred` on `test` windows, in [`PathType`] order.
fn type_errors(paths: &[PathMeta], test: &WindowSet, pred: &[bool]) -> Vec<TypeErrors> {
    let mut by: std::collections::BTreeMap<PathType, (usize, usize)> = Default::default();
    for (i, &p) in pred.iter().enumerate() {
        let e = by.entry(paths[test.path_index[i]].path_type).or_default();
        e.0 += 1;
        e.1 += usize::from(p != (test.y[i] == 1));
    }
    by.into_iter()
        .map(|(t, (windows, misclassified))| TypeErrors {
            path_type: t.as_str().into(),
            windows,
            misclassified,
        })
        .collect()
}

/// Table I: every model on the same grouped test split, or on each of several (the counts
/// summed over them).
#[derive(Clone, Debug, Serialize)]
pub struct Table1 {
    pub lead_s: f64,
    /// Generated data sets pooled ([`pool_tables`]); 1 for one.
    pub sets: usize,
    /// Grouped splits scored, over all sets (split seeds `seed`, `seed + 1`, ... per set).
    pub splits: usize,
    /// Training windows per split (mean over the splits).
    pub train_windows: usize,
    /// Test windows per split (mean over the splits).
    pub test_windows: usize,
    /// The per-step features the learned models saw ([`Lineup::learned_features`]); empty:
    /// all of them.
    pub learned_features: Vec<String>,
    pub rows: Vec<ModelRow>,
}

/// Which models an experiment runs.
#[derive(Clone, Debug)]
pub struct Lineup {
    pub forest: ForestParams,
    /// Also fit the forest with the two linfa backends (Table I only).
    pub linfa_backends: bool,
    pub svm: SvmParams,
    /// The SVM with a DTW kernel (`None`: left out).
    pub dtw_svm: Option<DtwSvmParams>,
    /// The LSTM (`None`: left out; only fitted in builds with the `lstm` feature).
    pub lstm: Option<LstmParams>,
    pub rss: RssParams,
    /// The per-step features the learned models (forests, SVMs, LSTM) see, as indices into the
    /// spec's step features; `None`: all of them. The TTC and RSS rules always read the full
    /// window.
    pub learned_features: Option<Vec<usize>>,
    /// Our forest alerts above a vote share chosen for the best F1 on a batch-grouped quarter of
    /// the training windows (fitted on the other three quarters first), not above one half.
    pub tuned_vote: bool,
}

/// The vote share (0.05, 0.06, …, 0.95) above which `scores` alert with the best F1 against
/// `y`; ties go to the share nearest one half.
pub fn best_f1_share(scores: &[f64], y: &[u8]) -> f64 {
    let mut best: (f64, f64) = (f64::NEG_INFINITY, 0.5);
    for k in 5..=95 {
        let thr = f64::from(k) / 100.0;
        let f1 = Metrics::from_scores(scores, y, thr).f1;
        let nearer = (thr - 0.5).abs() < (best.1 - 0.5).abs();
        if f1 > best.0 + 1e-12 || ((f1 - best.0).abs() <= 1e-12 && nearer) {
            best = (f1, thr);
        }
    }
    best.1
}

impl Lineup {
    /// `set` as the learned models see it, and their features per step.
    fn learned<'a>(&self, spec: &FeatureSpec, set: &'a WindowSet) -> (Cow<'a, WindowSet>, usize) {
        let step_len = spec.step_features.len();
        match &self.learned_features {
            Some(cols) => (Cow::Owned(set.select_steps(cols, step_len)), cols.len()),
            None => (Cow::Borrowed(set), step_len),
        }
    }

    /// The same lineup with every learner's seed moved by `k` (the `k`-th repeated split).
    fn reseeded(&self, k: u64) -> Lineup {
        let mut l = self.clone();
        l.forest.seed = l.forest.seed.wrapping_add(k);
        if let Some(p) = &mut l.dtw_svm {
            p.seed = p.seed.wrapping_add(k);
        }
        if let Some(p) = &mut l.lstm {
            p.seed = p.seed.wrapping_add(k);
        }
        l
    }
}

fn forest_row(
    name: &str,
    p: &ForestParams,
    (paths, tuned): (&[PathMeta], bool),
    train: &WindowSet,
    test: &WindowSet,
) -> Result<ModelRow, ModelError> {
    let t0 = Instant::now();
    let share = tuned
        .then(|| {
            let parts = split_windows(paths, train, [0.75, 0.25, 0.0], p.seed);
            let fit_part = train.subset(|i| parts[i] == Part::Train);
            let tune_part = train.subset(|i| parts[i] != Part::Train);
            let (forest, _) = timed_fit(&fit_part, p)?;
            Ok::<_, ModelError>(best_f1_share(
                &forest.score_rows(&tune_part.x),
                &tune_part.y,
            ))
        })
        .transpose()?;
    let (forest, _) = timed_fit(train, p)?;
    let t = t0.elapsed().as_secs_f64();
    let scores = forest.score_rows(&test.x);
    let vote = match share {
        Some(v) => format!(
            "alert above a vote share of {v:.2} (best F1 on a grouped quarter of the training windows)"
        ),
        None => "majority vote".into(),
    };
    let thr = share.unwrap_or(0.5);
    let pred: Vec<bool> = scores.iter().map(|&v| v > thr).collect();
    Ok(ModelRow {
        by_path_type: type_errors(paths, test, &pred),
        ..ModelRow::new(
            name,
            Metrics::from_predictions(&pred, &test.y, Some(&scores)),
            t,
            format!("{} trees, max depth {}, {vote}", p.n_trees, p.max_depth),
        )
    })
}

fn dtw_svm_row(
    step_dim: usize,
    p: &DtwSvmParams,
    train: &WindowSet,
    test: &WindowSet,
) -> Result<ModelRow, ModelError> {
    let t0 = Instant::now();
    let svm = mlcp_train::dtw_svm::fit(&train.x, &train.y, train.n_features, step_dim, p)?;
    let train_time_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let d = svm.decide(&test.x);
    let per_s = test.len() as f64 / t0.elapsed().as_secs_f64().max(1e-9);
    let r = &svm.report;
    Ok(ModelRow::new(
        "SVM (smartcore SVC, DTW kernel)",
        Metrics::from_predictions(&d.alerts, &test.y, Some(&d.scores)),
        train_time_s,
        format!(
            "exp(-gamma DTW), Sakoe-Chiba band {} steps, symmetric2, normalised by n + m, step features standardised on train; C = {}, gamma = {:.3} (1 / median DTW), {} of {} train windows, {} support vectors; Gram sample of {}: eigenvalues {:.3}..{:.3}, {} negative ({:.1}% of the positive mass), not repaired; inference {:.0} windows/s",
            p.band, p.c, r.gamma, r.train_windows, train.len(), r.n_support, r.gram_sample,
            r.min_eigenvalue, r.max_eigenvalue, r.negative_eigenvalues, 100.0 * r.negative_mass, per_s
        ),
    ))
}

/// Table I / lead-time row of the LSTM: fit on the train windows but a batch-grouped fifth of
/// them ([`mlcp_train::seq_training::validation_mask`]), which only early-stops; score the test
/// windows (alert: score > 0.5).
#[cfg(feature = "lstm")]
fn lstm_row(
    step_dim: usize,
    p: &LstmParams,
    paths: &[PathMeta],
    train: &WindowSet,
    test: &WindowSet,
) -> Result<ModelRow, ModelError> {
    let val = mlcp_train::seq_training::validation_mask(paths, train, p.seed);
    let net = mlcp_train::lstm::fit(train, &val, step_dim, p)?;
    let t0 = std::time::Instant::now();
    let scores = net.score_rows(&test.x, test.n_features);
    let rate = test.len() as f64 / t0.elapsed().as_secs_f64().max(1e-9);
    let d = mlcp_train::baselines::Decisions {
        alerts: scores.iter().map(|&s| s > 0.5).collect(),
        scores,
    };
    let r = &net.report;
    Ok(ModelRow::new(
        "LSTM (candle-nn)",
        Metrics::from_predictions(&d.alerts, &test.y, Some(&d.scores)),
        r.train_time_s,
        format!(
            "{}; score > 0.5; inference {rate:.0} windows/s",
            net.describe()
        ),
    ))
}

#[cfg(not(feature = "lstm"))]
fn lstm_row(
    _: usize,
    _: &LstmParams,
    _: &[PathMeta],
    _: &WindowSet,
    _: &WindowSet,
) -> Result<ModelRow, ModelError> {
    Err(ModelError::Training(
        "this build has no LSTM training: build with `--features lstm`".into(),
    ))
}

/// Rows for every model of `lineup`, fitted on `train`, measured on `test`.
pub fn compare(
    spec: &FeatureSpec,
    lineup: &Lineup,
    paths: &[PathMeta],
    train: &WindowSet,
    test: &WindowSet,
) -> Result<Vec<ModelRow>, ModelError> {
    let (full_train, full_test) = (train, test);
    let (train, step_dim) = lineup.learned(spec, train);
    let (test, _) = lineup.learned(spec, test);
    let (train, test) = (train.as_ref(), test.as_ref());
    let mut rows = vec![forest_row(
        "Random forest (ours: CART)",
        &lineup.forest,
        (paths, lineup.tuned_vote),
        train,
        test,
    )?];
    if lineup.linfa_backends {
        for (name, b) in [
            ("Random forest (linfa-trees trees)", Backend::LinfaTrees),
            ("Random forest (linfa-ensemble)", Backend::LinfaEnsemble),
        ] {
            let p = ForestParams {
                backend: b,
                ..lineup.forest.clone()
            };
            let mut row = forest_row(name, &p, (paths, false), train, test)?;
            row.by_path_type.clear();
            row.note = format!(
                "{}; {:.0}% of features per tree",
                row.note,
                100.0 * p.feature_proportion
            );
            rows.push(row);
        }
    }
    let t0 = Instant::now();
    let svm = SvmModel::fit(&train.x, &train.y, train.n_features, &lineup.svm)?;
    let svm_t = t0.elapsed().as_secs_f64();
    let d = svm.decide(&test.x);
    rows.push(ModelRow::new(
        "SVM (linfa-svm, Gaussian kernel)",
        Metrics::from_predictions(&d.alerts, &test.y, Some(&d.scores)),
        svm_t,
        format!(
            "standardised flattened window, C = {}, eps = {} x features",
            lineup.svm.c, lineup.svm.eps_per_feature
        ),
    ));
    if let Some(p) = &lineup.dtw_svm {
        rows.push(dtw_svm_row(step_dim, p, train, test)?);
    }
    if let Some(p) = &lineup.lstm {
        rows.push(lstm_row(step_dim, p, paths, train, test)?);
    }
    let (train, test) = (full_train, full_test);
    let t0 = Instant::now();
    let ttc = TtcRule::fit(spec, &train.x, &train.y);
    let ttc_t = t0.elapsed().as_secs_f64();
    let d = ttc.decide(spec, &test.x);
    rows.push(ModelRow::new(
        "TTC threshold rule",
        Metrics::from_predictions(&d.alerts, &test.y, Some(&d.scores)),
        ttc_t,
        format!(
            "alert when TTC at the window end < {:.1} s (threshold with the best training F1)",
            ttc.threshold_s
        ),
    ));
    let d = lineup.rss.decide(spec, &test.x);
    let r = &lineup.rss;
    rows.push(ModelRow::new(
        "RSS minimum safe distance",
        Metrics::from_predictions(&d.alerts, &test.y, Some(&d.scores)),
        f64::NAN,
        format!(
            "dangerous at the window end; rho {} s, a_accel,max {}, a_brake,min {}, a_brake,max {}, lateral a_accel,max {}, a_brake,min {} m/s2, mu {} m",
            r.rho_s, r.a_accel_max, r.a_brake_min, r.a_brake_max, r.a_lat_accel_max, r.a_lat_brake_min, r.mu_m
        ),
    ));
    Ok(rows)
}

/// Train + calibration windows (everything but the test part) and the test windows.
pub fn train_test(paths: &[PathMeta], set: &WindowSet, seed: u64) -> (WindowSet, WindowSet) {
    let parts = split_windows(paths, set, DEFAULT_FRACTIONS, seed);
    let train = set.subset(|i| parts[i] != Part::Test);
    let test = set.subset(|i| parts[i] == Part::Test);
    (train, test)
}

/// Table I at the set's lead time on `splits` grouped splits (split and learner seeds
/// `lineup`'s, then one more each), plus `model` (when given) scored on the same test windows:
/// each row's counts summed over the splits, with each split's F1.
pub fn table1(
    spec: &FeatureSpec,
    lineup: &Lineup,
    paths: &[PathMeta],
    set: &WindowSet,
    model: Option<(&str, &Mlcp)>,
    splits: usize,
) -> Result<Table1, ModelError> {
    let splits = splits.max(1);
    if let Some((_, m)) = model {
        m.check_spec(spec)?;
    }
    let mut runs: Vec<Vec<ModelRow>> = Vec::with_capacity(splits);
    let (mut n_train, mut n_test) = (0, 0);
    for k in 0..splits {
        let lineup = lineup.reseeded(k as u64);
        let (train, test) = train_test(paths, set, lineup.forest.seed);
        n_train += train.len();
        n_test += test.len();
        let mut rows = compare(spec, &lineup, paths, &train, &test)?;
        if let Some((name, m)) = model {
            let scores = m.try_score_batch(&test.x, test.n_features)?;
            rows.push(ModelRow::new(
                format!("Model file {name}"),
                Metrics::from_scores(&scores, &test.y, m.threshold()),
                m.card().metrics.train_time_s,
                format!(
                    "its stored threshold {:.3}; trained on {} (may overlap this test split if trained on other data)",
                    m.threshold(),
                    m.card().data.dir
                ),
            ));
        }
        runs.push(rows);
    }
    let learned_features = lineup
        .learned_features
        .iter()
        .flatten()
        .filter_map(|&i| spec.step_features.get(i).cloned())
        .collect();
    Ok(Table1 {
        lead_s: set.lead_s,
        sets: 1,
        learned_features,
        splits,
        train_windows: (n_train as f64 / splits as f64).round() as usize,
        test_windows: (n_test as f64 / splits as f64).round() as usize,
        rows: pool_runs(runs),
    })
}

/// Table I of several generated data sets (the same lineup on each) as one: every split's
/// counts summed, windows per split averaged.
pub fn pool_tables(tables: Vec<Table1>) -> Option<Table1> {
    let first = tables.first()?;
    let lead_s = first.lead_s;
    let splits: usize = tables.iter().map(|t| t.splits).sum();
    let mean = |f: fn(&Table1) -> usize| {
        let w: usize = tables.iter().map(|t| f(t) * t.splits).sum();
        (w as f64 / splits.max(1) as f64).round() as usize
    };
    let (train_windows, test_windows) = (mean(|t| t.train_windows), mean(|t| t.test_windows));
    let sets = tables.iter().map(|t| t.sets).sum();
    let learned_features = first.learned_features.clone();
    Some(Table1 {
        learned_features,
        lead_s,
        sets,
        splits,
        train_windows,
        test_windows,
        rows: pool_runs(tables.into_iter().map(|t| t.rows).collect()),
    })
}

/// Per-type counts of several splits summed, in [`PathType`] order of first appearance.
fn pool_types<'a>(runs: impl Iterator<Item = &'a [TypeErrors]>) -> Vec<TypeErrors> {
    let mut out: Vec<TypeErrors> = Vec::new();
    for run in runs {
        for e in run {
            match out.iter_mut().find(|o| o.path_type == e.path_type) {
                Some(o) => {
                    o.windows += e.windows;
                    o.misclassified += e.misclassified;
                }
                None => out.push(e.clone()),
            }
        }
    }
    out
}

/// One row per model of several splits' rows (the same models in the same order): counts
/// summed, training time averaged, the first split's note.
fn pool_runs(mut runs: Vec<Vec<ModelRow>>) -> Vec<ModelRow> {
    if runs.len() == 1 {
        return runs.pop().unwrap_or_default();
    }
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    (0..first.len())
        .map(|i| {
            let of: Vec<&ModelRow> = runs.iter().map(|r| &r[i]).collect();
            let metrics: Vec<Metrics> = of.iter().map(|r| r.metrics.clone()).collect();
            let times: Vec<f64> = of.iter().map(|r| r.train_time_s).collect();
            ModelRow {
                model: of[0].model.clone(),
                metrics: Metrics::pooled(&metrics),
                train_time_s: times.iter().sum::<f64>() / times.len() as f64,
                note: of[0].note.clone(),
                f1_splits: of
                    .iter()
                    .flat_map(|r| r.f1_splits.iter().copied())
                    .collect(),
                by_path_type: pool_types(of.iter().map(|r| r.by_path_type.as_slice())),
            }
        })
        .collect()
}

/// F1 per model at one lead time.
#[derive(Clone, Debug, Serialize)]
pub struct LeadPoint {
    pub lead_s: f64,
    pub windows: usize,
    pub skipped: usize,
    pub rows: Vec<ModelRow>,
}

/// The lead-time experiment: one grouped split and one [`compare`] per lead time.
pub fn lead_time(
    base: &FeatureSpec,
    lineup: &Lineup,
    paths: &[PathMeta],
    sets: &[WindowSet],
) -> Result<Vec<LeadPoint>, ModelError> {
    let lineup = Lineup {
        linfa_backends: false,
        ..lineup.clone()
    };
    sets.iter()
        .map(|set| {
            let spec = base.with_lead(set.lead_s);
            let (train, test) = train_test(paths, set, lineup.forest.seed);
            Ok(LeadPoint {
                lead_s: set.lead_s,
                windows: set.len(),
                skipped: set.skipped,
                rows: compare(&spec, &lineup, paths, &train, &test)?,
            })
        })
        .collect()
}

/// Result of training on core pairs only and testing on other paths.
#[derive(Clone, Debug, Serialize)]
pub struct HeldOutTypes {
    pub trained_on: String,
    pub tested_on: String,
    pub train_windows: usize,
    pub test_windows: usize,
    pub misclassified: usize,
    pub metrics: Metrics,
    pub train_time_s: f64,
}

/// Trains the forest on the core (vanilla/perturbed) windows and tests on the windows of paths
/// for which `test_type` holds.
pub fn core_vs(
    spec: &FeatureSpec,
    lineup: &Lineup,
    paths: &[PathMeta],
    set: &WindowSet,
    tested_on: &str,
    test_type: impl Fn(&PathMeta) -> bool,
) -> Result<HeldOutTypes, ModelError> {
    let params = &lineup.forest;
    let (set, _) = lineup.learned(spec, set);
    let train = set.subset(|i| paths[set.path_index[i]].path_type.is_core());
    let test = set.subset(|i| test_type(&paths[set.path_index[i]]));
    if test.is_empty() {
        return Err(ModelError::Training(format!(
            "the data has no {tested_on} windows"
        )));
    }
    let (forest, t) = timed_fit(&train, params)?;
    let scores = forest.score_rows(&test.x);
    let metrics = Metrics::from_scores(&scores, &test.y, 0.5);
    Ok(HeldOutTypes {
        trained_on: "vanilla + perturbed (core pairs)".into(),
        tested_on: tested_on.into(),
        train_windows: train.len(),
        test_windows: test.len(),
        misclassified: metrics.fp + metrics.fn_,
        metrics,
        train_time_s: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_share_separates_the_classes_and_prefers_one_half_on_ties() {
        // Positives vote 0.3 and 0.4, negatives 0.1 and 0.2: any share in [0.2, 0.3) is perfect;
        // 0.29 is the perfect one nearest one half.
        let s = best_f1_share(&[0.3, 0.4, 0.1, 0.2], &[1, 1, 0, 0]);
        assert!((s - 0.29).abs() < 1e-12, "{s}");
        // Cleanly separated at one half: one half itself.
        let s = best_f1_share(&[0.9, 0.8, 0.1, 0.2], &[1, 1, 0, 0]);
        assert!((s - 0.5).abs() < 1e-12, "{s}");
    }

    #[test]
    fn pooled_rows_sum_the_splits() {
        let row = |pred: &[bool]| ModelRow {
            by_path_type: vec![TypeErrors {
                path_type: "vanilla".into(),
                windows: 2,
                misclassified: usize::from(pred[1]),
            }],
            ..ModelRow::new(
                "RF",
                Metrics::from_predictions(pred, &[1, 0], None),
                1.0,
                String::new(),
            )
        };
        let rows = pool_runs(vec![vec![row(&[true, false])], vec![row(&[true, true])]]);
        assert_eq!(rows.len(), 1);
        let m = &rows[0].metrics;
        assert_eq!((m.tp, m.fp, m.tn, m.fn_), (2, 1, 1, 0));
        assert_eq!(rows[0].f1_splits.len(), 2);
        assert_eq!(
            rows[0].by_path_type,
            [TypeErrors {
                path_type: "vanilla".into(),
                windows: 4,
                misclassified: 1
            }]
        );
    }
}
