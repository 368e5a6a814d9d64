//! The paper's SVM with a dynamic-time-warping kernel, `K(a, b) = exp(−γ·DTW(a, b))` on the
//! per-step feature sequences of two windows ([`super::dtw`] defines the DTW), fitted by
//! smartcore's SVC ([`super::dtw_smo`]) and scored here in parallel.
//!
//! The kernel is not positive definite in general. [`FitReport`] says how far it is: the
//! eigenvalues (smartcore's symmetric eigen-decomposition) of the Gram matrix of a sample of
//! training windows. We do not repair it (no spectrum clipping or shifting): smartcore's SMO, like
//! LIBSVM's, floors a non-positive curvature `K_ii + K_jj − 2K_ij` at τ = 1e-12, so every step
//! still improves the dual and the solver stops; the result is a stationary point of a non-convex
//! dual, which the held-out metrics judge.

use super::baselines::{standardise, Decisions};
use super::dtw::dtw;
use super::dtw_smo::{self, DtwKernel, Fitted, SmoSettings};
use super::ModelError;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smartcore::linalg::basic::matrix::DenseMatrix;
use smartcore::linalg::traits::evd::EVDDecomposable;

/// Windows in the Gram sample (for γ and the eigenvalue check).
const GRAM_SAMPLE: usize = 200;

/// DTW-SVM settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DtwSvmParams {
    /// Soft margin.
    pub c: f64,
    /// Sakoe–Chiba band half-width in steps.
    pub band: usize,
    /// γ = `gamma_scale` / median DTW distance in the Gram sample.
    pub gamma_scale: f64,
    /// smartcore's stopping tolerance.
    pub tol: f64,
    /// smartcore's passes over the training windows.
    pub epochs: usize,
    /// Training windows used at most (a seeded random subset beyond this: smartcore's solver is
    /// single-threaded and calls the kernel per pair).
    pub max_train: usize,
    pub seed: u64,
}

impl Default for DtwSvmParams {
    fn default() -> Self {
        DtwSvmParams {
            c: 10.0,
            band: 2,
            gamma_scale: 1.0,
            tol: 1e-3,
            epochs: 2,
            max_train: 2_000,
            seed: 0,
        }
    }
}

/// What fitting found: support vectors, γ and the kernel's definiteness on the Gram sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    pub train_windows: usize,
    pub n_support: usize,
    pub gamma: f64,
    pub gram_sample: usize,
    pub min_eigenvalue: f64,
    pub max_eigenvalue: f64,
    /// Eigenvalues below −1e-9 · the largest.
    pub negative_eigenvalues: usize,
    /// Sum of the negative eigenvalues' magnitudes over the sum of the positive ones.
    pub negative_mass: f64,
}

/// A fitted DTW-kernel SVM: everything scoring needs, in our own serde form (the model file's
/// `dtw_svm` field), scored with our kernel rather than through smartcore.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DtwSvm {
    pub params: DtwSvmParams,
    pub n_features: usize,
    pub kernel: DtwKernel,
    /// Per step-feature mean and 1/std over all steps of the training windows.
    pub mean: Vec<f64>,
    pub scale: Vec<f64>,
    pub fitted: Fitted,
    pub report: FitReport,
}

impl DtwSvm {
    /// Fits on row-major windows `x` of `nf` values (`step_dim` per step), labels `y`.
    pub fn fit(
        x: &[f64],
        y: &[u8],
        nf: usize,
        step_dim: usize,
        p: &DtwSvmParams,
    ) -> Result<DtwSvm, ModelError> {
        check(x, y, nf, step_dim, p)?;
        let (x, y) = subsample(x, y, nf, p);
        let (mean, scale) = step_standardisation(&x, step_dim);
        let xs = standardise(&x, &mean, &scale);
        let m = y.len().min(GRAM_SAMPLE);
        let sample: Vec<f64> = (0..m)
            .flat_map(|i| xs[i * y.len() / m * nf..][..nf].iter().copied())
            .collect();
        let dist = distances(&sample, nf, step_dim, p.band);
        let gamma = p.gamma_scale / median_off_diagonal(&dist, m).max(1e-12);
        let kernel = DtwKernel {
            gamma,
            band: p.band,
            step_dim,
        };
        let gram: Vec<f64> = dist.iter().map(|d| (-gamma * d).exp()).collect();
        let (min_e, max_e, neg, neg_mass) = definiteness(gram, m)?;
        let s = SmoSettings {
            c: p.c,
            tol: p.tol,
            epochs: p.epochs,
            seed: p.seed,
        };
        let fitted = dtw_smo::fit(&xs, &y, nf, kernel, &s)?;
        let report = FitReport {
            train_windows: y.len(),
            n_support: fitted.coef.len(),
            gamma,
            gram_sample: m,
            min_eigenvalue: min_e,
            max_eigenvalue: max_e,
            negative_eigenvalues: neg,
            negative_mass: neg_mass,
        };
        Ok(DtwSvm {
            params: *p,
            n_features: nf,
            kernel,
            mean,
            scale,
            fitted,
            report,
        })
    }

    /// Checks a loaded SVM: shapes agree with each other and with `n_features`, values finite.
    pub fn validate(&self, n_features: usize, step_dim: usize) -> Result<(), String> {
        let f = &self.fitted;
        let (nf, d) = (self.n_features, self.kernel.step_dim);
        if nf != n_features || d != step_dim {
            return Err(format!(
                "DTW SVM windows are {nf} values in steps of {d}, the feature spec gives {n_features} in steps of {step_dim}"
            ));
        }
        if d == 0 || nf % d != 0 || self.mean.len() != d || self.scale.len() != d {
            return Err(format!(
                "DTW SVM standardisation has {} means and {} scales for steps of {d}",
                self.mean.len(),
                self.scale.len()
            ));
        }
        if f.coef.is_empty() || f.support.len() != f.coef.len() * nf {
            return Err(format!(
                "DTW SVM has {} support values for {} coefficients of {nf} features",
                f.support.len(),
                f.coef.len()
            ));
        }
        let finite = [&f.support, &f.coef, &self.mean, &self.scale]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
            && f.bias.is_finite()
            && self.kernel.gamma.is_finite()
            && self.kernel.gamma > 0.0;
        if !finite {
            return Err("DTW SVM has a non-finite value or a non-positive gamma".into());
        }
        Ok(())
    }

    /// Decision values (score) and alerts (decision > 0) for row-major windows, in parallel.
    pub fn decide(&self, x: &[f64]) -> Decisions {
        let nf = self.n_features;
        let scores: Vec<f64> = x
            .par_chunks_exact(nf)
            .map_init(
                || (self.kernel.buffer(nf), vec![0.0; nf]),
                |(buf, row), r| {
                    standardise_into(r, &self.mean, &self.scale, row);
                    dtw_smo::decision(&self.fitted, &self.kernel, row, nf, buf)
                },
            )
            .collect();
        let alerts = scores.iter().map(|&s| s > 0.0).collect();
        Decisions { scores, alerts }
    }
}

fn check(
    x: &[f64],
    y: &[u8],
    nf: usize,
    step_dim: usize,
    p: &DtwSvmParams,
) -> Result<(), ModelError> {
    let bad = |what: String| Err(ModelError::Training(format!("DTW SVM: {what}")));
    if step_dim == 0 || nf == 0 || nf % step_dim != 0 {
        return bad(format!("{nf} features are not whole steps of {step_dim}"));
    }
    if x.len() != y.len() * nf {
        return bad(format!(
            "{} values are not {} windows of {nf}",
            x.len(),
            y.len()
        ));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return bad(format!("window {} has a non-finite feature", i / nf));
    }
    if !y.contains(&0) || !y.contains(&1) {
        return bad("the training windows need both classes".into());
    }
    if y.len().min(p.max_train) <= nf {
        // smartcore 0.7's SVC then hands the kernel vectors of the wrong length (seen with 40
        // windows of 165 features).
        return bad(format!(
            "{} training windows are too few for windows of {nf} features (need more than {nf})",
            y.len().min(p.max_train)
        ));
    }
    if !(p.c > 0.0 && p.gamma_scale > 0.0 && p.tol > 0.0 && p.epochs > 0 && p.max_train > 1) {
        return bad(format!(
            "C, gamma scale, tolerance, epochs and max_train must be positive: {p:?}"
        ));
    }
    Ok(())
}

/// At most `p.max_train` windows: a seeded random subset, in their original order.
fn subsample(x: &[f64], y: &[u8], nf: usize, p: &DtwSvmParams) -> (Vec<f64>, Vec<u8>) {
    let mut idx: Vec<usize> = (0..y.len()).collect();
    if y.len() > p.max_train {
        idx.shuffle(&mut rand::rngs::StdRng::seed_from_u64(p.seed));
        idx.truncate(p.max_train);
        idx.sort_unstable();
    }
    let xs = idx
        .iter()
        .flat_map(|&i| x[i * nf..(i + 1) * nf].iter().copied())
        .collect();
    (xs, idx.iter().map(|&i| y[i]).collect())
}

/// Mean and 1/std of each step feature over every step of every window.
pub(crate) fn step_standardisation(x: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let n = (x.len() / d).max(1) as f64;
    let mut mean = vec![0.0; d];
    for (j, v) in x.iter().enumerate() {
        mean[j % d] += v / n;
    }
    let mut var = vec![0.0; d];
    for (j, v) in x.iter().enumerate() {
        var[j % d] += (v - mean[j % d]).powi(2) / n;
    }
    let scale = var
        .iter()
        .map(|&s| if s > 1e-12 { 1.0 / s.sqrt() } else { 0.0 })
        .collect();
    (mean, scale)
}

/// [`standardise`] of one window into `out` (no allocation: called per scored window).
fn standardise_into(x: &[f64], mean: &[f64], scale: &[f64], out: &mut [f64]) {
    let d = mean.len();
    for (j, (o, v)) in out.iter_mut().zip(x).enumerate() {
        *o = (v - mean[j % d]) * scale[j % d];
    }
}

/// The m × m matrix of DTW distances between the sample's windows, rows in parallel.
fn distances(xs: &[f64], nf: usize, d: usize, band: usize) -> Vec<f64> {
    let w = nf / d + 1;
    xs.par_chunks_exact(nf)
        .map_init(
            || vec![0.0; w * w],
            |buf, a| {
                xs.chunks_exact(nf)
                    .map(|b| dtw(a, b, d, band, buf))
                    .collect::<Vec<f64>>()
            },
        )
        .flatten()
        .collect()
}

fn median_off_diagonal(dist: &[f64], n: usize) -> f64 {
    let mut v: Vec<f64> = (0..n)
        .flat_map(|i| dist[i * n + i + 1..(i + 1) * n].iter().copied())
        .collect();
    if v.is_empty() {
        return 1.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Smallest and largest eigenvalue, the count of negative ones and their relative mass.
fn definiteness(gram: Vec<f64>, m: usize) -> Result<(f64, f64, usize, f64), ModelError> {
    let g = DenseMatrix::new(m, m, gram, false)
        .map_err(|e| ModelError::Training(format!("DTW SVM Gram sample: {e}")))?;
    let ev = g
        .evd(true)
        .map_err(|e| ModelError::Training(format!("DTW SVM Gram eigenvalues: {e}")))?
        .d;
    let lo = ev.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ev.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let neg: Vec<f64> = ev
        .iter()
        .copied()
        .filter(|&e| e < -1e-9 * hi.abs())
        .collect();
    let pos: f64 = ev.iter().filter(|&&e| e > 0.0).sum();
    let mass = -neg.iter().sum::<f64>() / pos.max(f64::MIN_POSITIVE);
    Ok((lo, hi, neg.len(), mass))
}

#[cfg(test)]
mod tests;
