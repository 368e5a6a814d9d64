//! Classification metrics: confusion matrix, recall, precision, F1, balanced accuracy, ROC-AUC,
//! and the conformal alert threshold that bounds the false-alert rate on negative windows.

use serde::{Deserialize, Serialize};

/// Confusion counts and the metrics derived from them (positive = collision).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub tp: usize,
    pub fp: usize,
    pub tn: usize,
    #[serde(rename = "fn")]
    pub fn_: usize,
    pub recall: f64,
    pub precision: f64,
    pub f1: f64,
    pub specificity: f64,
    pub balanced_accuracy: f64,
    /// Area under the ROC curve of the scores (NaN when a class is missing or no scores).
    pub roc_auc: f64,
}

impl Metrics {
    /// Metrics of predictions `pred` (true = alert) against labels `y` (1 = collision); the
    /// ROC-AUC is computed from `scores` when given.
    pub fn from_predictions(pred: &[bool], y: &[u8], scores: Option<&[f64]>) -> Metrics {
        let mut m = Metrics::default();
        for (&p, &t) in pred.iter().zip(y) {
            match (p, t == 1) {
                (true, true) => m.tp += 1,
                (true, false) => m.fp += 1,
                (false, false) => m.tn += 1,
                (false, true) => m.fn_ += 1,
            }
        }
        m.roc_auc = scores.map_or(f64::NAN, |s| roc_auc(s, y));
        m.with_rates()
    }

    /// The same counts with the rates recomputed from them.
    fn with_rates(mut self) -> Metrics {
        let m = &mut self;
        let div = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        m.recall = div(m.tp, m.tp + m.fn_);
        m.precision = div(m.tp, m.tp + m.fp);
        m.specificity = div(m.tn, m.tn + m.fp);
        m.f1 = if m.recall + m.precision > 0.0 {
            2.0 * m.recall * m.precision / (m.recall + m.precision)
        } else {
            0.0
        };
        m.balanced_accuracy = 0.5 * (m.recall + m.specificity);
        self
    }

    /// Metrics of several test splits together: the counts summed and the rates computed from
    /// the sums; the ROC-AUC is the mean of the splits' (NaN if any is NaN).
    pub fn pooled(runs: &[Metrics]) -> Metrics {
        let mut m = Metrics::default();
        for r in runs {
            m.tp += r.tp;
            m.fp += r.fp;
            m.tn += r.tn;
            m.fn_ += r.fn_;
        }
        m.roc_auc = if runs.is_empty() {
            f64::NAN
        } else {
            runs.iter().map(|r| r.roc_auc).sum::<f64>() / runs.len() as f64
        };
        m.with_rates()
    }

    /// Metrics of thresholded scores: alert when `score > threshold`.
    pub fn from_scores(scores: &[f64], y: &[u8], threshold: f64) -> Metrics {
        let pred: Vec<bool> = scores.iter().map(|&s| s > threshold).collect();
        Metrics::from_predictions(&pred, y, Some(scores))
    }

    /// Share of negatives alerted on.
    pub fn false_alert_rate(&self) -> f64 {
        if self.tn + self.fp == 0 {
            0.0
        } else {
            self.fp as f64 / (self.tn + self.fp) as f64
        }
    }
}

/// ROC-AUC as the Mann–Whitney statistic (ties count one half). NaN without both classes.
pub fn roc_auc(scores: &[f64], y: &[u8]) -> f64 {
    let mut v: Vec<(f64, u8)> = scores.iter().copied().zip(y.iter().copied()).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n_pos = v.iter().filter(|p| p.1 == 1).count() as f64;
    let n_neg = v.len() as f64 - n_pos;
    if n_pos == 0.0 || n_neg == 0.0 {
        return f64::NAN;
    }
    // Sum of positive ranks with average ranks for ties.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1].0 == v[i].0 {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        rank_sum += avg * v[i..=j].iter().filter(|p| p.1 == 1).count() as f64;
        i = j + 1;
    }
    (rank_sum - n_pos * (n_pos + 1.0) / 2.0) / (n_pos * n_neg)
}

/// The split-conformal threshold on calibration negatives' scores: with `n` negatives, the
/// ⌈(n+1)(1-α)⌉-th smallest score. Alerting when `score > threshold` then raises a false alert on
/// a new negative window (exchangeable with the calibration ones) with probability ≤ α.
/// `None` when there are too few negatives to guarantee α (need n ≥ 1/α - 1).
pub fn conformal_threshold(neg_scores: &[f64], alpha: f64) -> Option<f64> {
    let n = neg_scores.len();
    if n == 0 || !(alpha > 0.0 && alpha < 1.0) {
        return None;
    }
    let k = ((n as f64 + 1.0) * (1.0 - alpha)).ceil() as usize;
    if k > n {
        return None;
    }
    let mut v = neg_scores.to_vec();
    v.sort_by(f64::total_cmp);
    Some(v[k.max(1) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn pooled_splits_sum_counts() {
        let a = Metrics::from_predictions(&[true, false, true], &[1, 1, 0], Some(&[0.9, 0.2, 0.8]));
        let b = Metrics::from_predictions(&[true, true], &[1, 0], Some(&[0.9, 0.1]));
        let p = Metrics::pooled(&[a.clone(), b.clone()]);
        assert_eq!((p.tp, p.fp, p.tn, p.fn_), (2, 2, 0, 1));
        assert!((p.recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((p.precision - 0.5).abs() < 1e-12);
        assert!((p.f1 - 2.0 * (2.0 / 3.0) * 0.5 / (2.0 / 3.0 + 0.5)).abs() < 1e-12);
        assert!((p.roc_auc - 0.5 * (a.roc_auc + b.roc_auc)).abs() < 1e-12);
        assert!(Metrics::pooled(&[]).roc_auc.is_nan());
    }

    #[test]
    fn confusion_and_scores() {
        let y = [1, 1, 1, 0, 0, 0, 0, 1];
        let pred = [true, true, false, false, false, true, false, true];
        let m = Metrics::from_predictions(&pred, &y, None);
        assert_eq!((m.tp, m.fp, m.tn, m.fn_), (3, 1, 3, 1));
        assert!((m.recall - 0.75).abs() < 1e-12);
        assert!((m.precision - 0.75).abs() < 1e-12);
        assert!((m.f1 - 0.75).abs() < 1e-12);
        assert!((m.balanced_accuracy - 0.75).abs() < 1e-12);
        assert!(m.roc_auc.is_nan());
    }

    #[test]
    fn auc_of_perfect_random_and_tied_scores() {
        assert_eq!(roc_auc(&[0.1, 0.2, 0.8, 0.9], &[0, 0, 1, 1]), 1.0);
        assert_eq!(roc_auc(&[0.9, 0.8, 0.2, 0.1], &[0, 0, 1, 1]), 0.0);
        assert_eq!(roc_auc(&[0.5; 4], &[0, 1, 0, 1]), 0.5);
        assert!(roc_auc(&[0.5; 3], &[1, 1, 1]).is_nan());
    }

    #[test]
    fn conformal_needs_enough_negatives() {
        assert_eq!(conformal_threshold(&[0.1; 50], 0.01), None);
        let s: Vec<f64> = (0..199).map(|i| i as f64 / 199.0).collect();
        // n = 199, k = ceil(200 * 0.99) = 198 → the 198th smallest.
        assert_eq!(conformal_threshold(&s, 0.01), Some(197.0 / 199.0));
        assert_eq!(conformal_threshold(&s, 0.0), None);
    }

    proptest! {
        /// On the calibration set itself the false-alert rate never exceeds α.
        #[test]
        fn conformal_bounds_the_calibration_rate(scores in prop::collection::vec(0.0f64..1.0, 100..400), alpha in 0.01f64..0.3) {
            if let Some(t) = conformal_threshold(&scores, alpha) {
                let fa = scores.iter().filter(|&&s| s > t).count() as f64 / scores.len() as f64;
                prop_assert!(fa <= alpha + 1e-12);
            }
        }
    }
}
