//! The paper's SVM with a dynamic-time-warping kernel, `K(a, b) = exp(−γ·DTW(a, b))` on the
//! per-step feature sequences of two windows ([`super::dtw`] defines the DTW): the stored form
//! and its scoring, in parallel. It is fitted by smartcore's SVC in `mlcp-train`.
//!
//! The kernel is not positive definite in general. [`FitReport`] says how far it is: the
//! eigenvalues (smartcore's symmetric eigen-decomposition) of the Gram matrix of a sample of
//! training windows. We do not repair it (no spectrum clipping or shifting): smartcore's SMO, like
//! LIBSVM's, floors a non-positive curvature `K_ii + K_jj − 2K_ij` at τ = 1e-12, so every step
//! still improves the dual and the solver stops; the result is a stationary point of a non-convex
//! dual, which the held-out metrics judge.

use super::dtw::dtw;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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
                    decision(&self.fitted, &self.kernel, row, nf, buf)
                },
            )
            .collect();
        let alerts = scores.iter().map(|&s| s > 0.0).collect();
        Decisions { scores, alerts }
    }
}

/// Mean and 1/std of each step feature over every step of every window.
pub fn step_standardisation(x: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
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

/// The standardisation of one window into `out` (no allocation: called per scored window).
fn standardise_into(x: &[f64], mean: &[f64], scale: &[f64], out: &mut [f64]) {
    let d = mean.len();
    for (j, (o, v)) in out.iter_mut().zip(x).enumerate() {
        *o = (v - mean[j % d]) * scale[j % d];
    }
}

/// Scores and alert decisions of a rule or model on a set of windows.
pub struct Decisions {
    pub scores: Vec<f64>,
    pub alerts: Vec<bool>,
}

/// `exp(−γ·DTW(a, b))` over windows of `step_dim` values per step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DtwKernel {
    pub gamma: f64,
    pub band: usize,
    pub step_dim: usize,
}

impl DtwKernel {
    /// The kernel value; `buf` holds at least `(steps + 1)²` values.
    pub fn eval(&self, a: &[f64], b: &[f64], buf: &mut [f64]) -> f64 {
        (-self.gamma * dtw(a, b, self.step_dim, self.band, buf)).exp()
    }

    /// A scratch buffer for windows of `n_features` values.
    pub fn buffer(&self, n_features: usize) -> Vec<f64> {
        let w = n_features / self.step_dim.max(1) + 1;
        vec![0.0; w * w]
    }
}

/// A fitted decision function `bias + Σ coef_i K(x, support_i)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fitted {
    /// Support vectors, row-major.
    pub support: Vec<f64>,
    pub coef: Vec<f64>,
    pub bias: f64,
    /// Largest |ours − smartcore's| decision value over the checked training windows.
    pub readback_error: f64,
}

/// `bias + Σ coef_i K(row, support_i)`.
pub fn decision(f: &Fitted, k: &DtwKernel, row: &[f64], nf: usize, buf: &mut [f64]) -> f64 {
    f.support
        .chunks_exact(nf)
        .zip(&f.coef)
        .fold(f.bias, |acc, (sv, &c)| acc + c * k.eval(row, sv, buf))
}
