//! Fitting the DTW-kernel SVM ([`mlcp_model::dtw_svm::DtwSvm`]) through smartcore's SVC
//! ([`crate::dtw_smo`]), and the definiteness check of its kernel on a Gram sample.

use crate::baselines::standardise;
use crate::dtw_smo::{self, SmoSettings};
use mlcp_model::dtw::dtw;
use mlcp_model::dtw_svm::{step_standardisation, DtwKernel, DtwSvm, DtwSvmParams, FitReport};
use mlcp_model::ModelError;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rayon::prelude::*;
use smartcore::linalg::basic::matrix::DenseMatrix;
use smartcore::linalg::traits::evd::EVDDecomposable;

/// Windows in the Gram sample (for γ and the eigenvalue check).
const GRAM_SAMPLE: usize = 200;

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
