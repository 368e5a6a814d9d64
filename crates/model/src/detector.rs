//! [`Detector`]: the trained form of each model family — a forest, an SVM with a DTW kernel, or
//! an LSTM — with its family tag, its scoring of row-major windows in [0, 1], and the checks a
//! loaded one must pass against the model's feature spec.

use super::compiled::CompiledForest;
use super::dtw_svm::DtwSvm;
use super::forest::FlatForest;
use super::lstm_net::LstmNet;
use super::ModelError;
use mlcp_features::FeatureSpec;

/// The family tags a model file's `family` field takes.
pub const FAMILIES: [&str; 3] = ["forest", "dtw-svm", "lstm"];

/// A trained detector of one family.
#[derive(Clone, Debug)]
pub enum Detector {
    /// Random forest over the flattened window; score = vote share.
    Forest {
        forest: FlatForest,
        compiled: CompiledForest,
    },
    /// SVM with the kernel exp(−γ·DTW); score = logistic of the decision value (0.5 at the
    /// margin's centre).
    DtwSvm(DtwSvm),
    /// LSTM over the step sequence; score = sigmoid of its logit.
    Lstm(LstmNet),
}

impl PartialEq for Detector {
    fn eq(&self, o: &Self) -> bool {
        match (self, o) {
            (Detector::Forest { forest: a, .. }, Detector::Forest { forest: b, .. }) => a == b,
            (Detector::DtwSvm(a), Detector::DtwSvm(b)) => a == b,
            (Detector::Lstm(a), Detector::Lstm(b)) => a == b,
            _ => false,
        }
    }
}

fn logistic(v: f64) -> f64 {
    1.0 / (1.0 + (-v).exp())
}

impl Detector {
    /// A forest detector (compiled for scoring).
    pub fn forest(forest: FlatForest) -> Detector {
        let compiled = CompiledForest::new(&forest);
        Detector::Forest { forest, compiled }
    }

    /// The family tag: `forest`, `dtw-svm` or `lstm`.
    pub fn family(&self) -> &'static str {
        match self {
            Detector::Forest { .. } => FAMILIES[0],
            Detector::DtwSvm(_) => FAMILIES[1],
            Detector::Lstm(_) => FAMILIES[2],
        }
    }

    /// What the detector is, in one sentence (the card's `family_note`).
    pub fn describe(&self) -> String {
        match self {
            Detector::Forest { forest, .. } => format!(
                "Random forest: {} trees, {} nodes; score = share of trees voting collision",
                forest.n_trees(),
                forest.n_nodes()
            ),
            Detector::DtwSvm(s) => {
                let (p, r) = (&s.params, &s.report);
                format!(
                    "SVM (smartcore SVC) with kernel exp(-gamma DTW): Sakoe-Chiba band {} steps, symmetric2, normalised by n + m, step features standardised on the train part; C = {}, gamma = {:.4} (1 / median DTW); {} of the train windows used, {} support vectors stored and scored with our kernel; Gram sample of {}: eigenvalues {:.3}..{:.3}, {} negative, not repaired; score = logistic of the decision value",
                    p.band, p.c, r.gamma, r.train_windows, r.n_support, r.gram_sample,
                    r.min_eigenvalue, r.max_eigenvalue, r.negative_eigenvalues
                )
            }
            Detector::Lstm(n) => n.describe(),
        }
    }

    /// Checks the detector against the feature spec of its model.
    pub fn validate(&self, spec: &FeatureSpec) -> Result<(), ModelError> {
        let (nf, d) = (spec.n_features(), spec.step_features.len());
        match self {
            Detector::Forest { forest, .. } => {
                forest.validate()?;
                if forest.n_features != nf {
                    return Err(ModelError::FeatureCount {
                        model: forest.n_features,
                        spec: nf,
                    });
                }
                Ok(())
            }
            Detector::DtwSvm(s) => s.validate(nf, d).map_err(ModelError::NotAModel),
            Detector::Lstm(n) => {
                n.validate().map_err(ModelError::NotAModel)?;
                if n.input != d {
                    return Err(ModelError::FeatureCount {
                        model: n.input * spec.n_steps(),
                        spec: nf,
                    });
                }
                Ok(())
            }
        }
    }

    /// Scores in [0, 1] of row-major windows of `n_features` values, in parallel.
    pub fn score_rows(&self, rows: &[f64], n_features: usize) -> Vec<f64> {
        match self {
            Detector::Forest { compiled, .. } => compiled.score_rows(rows),
            Detector::DtwSvm(s) => s.decide(rows).scores.into_iter().map(logistic).collect(),
            Detector::Lstm(n) => n.score_rows(rows, n_features),
        }
    }

    /// [`score_rows`](Self::score_rows) where a score is at least `level`; below `level`
    /// (not necessarily the score) elsewhere: a forest stops walking its trees once they cannot
    /// reach `level`. Other detectors score exactly.
    pub fn score_rows_above(&self, rows: &[f64], n_features: usize, level: f64) -> Vec<f64> {
        match self {
            Detector::Forest { compiled, .. } => compiled.score_rows_above(rows, level),
            _ => self.score_rows(rows, n_features),
        }
    }

    /// The score of one window.
    pub fn score(&self, window: &[f64]) -> f64 {
        match self {
            Detector::Forest { forest, .. } => forest.score(window),
            _ => self
                .score_rows(window, window.len())
                .first()
                .copied()
                .unwrap_or(f64::NAN),
        }
    }
}
