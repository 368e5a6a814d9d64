//! The DTW kernel `exp(−γ·DTW)` as a smartcore [`Kernel`], the fit through smartcore's SVC, and
//! the read-back of the fitted support vectors, coefficients and bias.
//!
//! smartcore's `SVC` keeps its support vectors private and borrows its parameters, so it can be
//! neither stored in our model file nor moved out of the fitting function. Its public
//! `decision_function` computes `b + Σ w_i K(x, sv_i)` in support-vector order, so we read the
//! fit back through the kernel: a probe that records each `sv_i` and returns 0 gives `b`; a probe
//! that returns 1 only on the i-th call gives `b + w_i`. The read-back is then checked against
//! smartcore's own decision values on training windows, and fitting fails if they differ.

use mlcp_model::dtw_svm::{decision, DtwKernel, Fitted};
use mlcp_model::ModelError;
use smartcore::error::Failed;
use smartcore::linalg::basic::matrix::DenseMatrix;
use smartcore::svm::svc::{SVCParameters, SVC};
use smartcore::svm::Kernel;
use std::cell::RefCell;
use std::rc::Rc;

/// What the kernel answers: the DTW kernel while fitting, probes while reading the fit back.
#[derive(Debug, Default)]
enum Probe {
    #[default]
    Dtw,
    Record(Vec<Vec<f64>>),
    Pick {
        target: usize,
        seen: usize,
    },
}

#[derive(Debug)]
struct SmoKernel {
    k: DtwKernel,
    buf: RefCell<Vec<f64>>,
    probe: Rc<RefCell<Probe>>,
}

impl Kernel for SmoKernel {
    fn apply(&self, x_i: &Vec<f64>, x_j: &Vec<f64>) -> Result<f64, Failed> {
        let mut p = self.probe.borrow_mut();
        Ok(match &mut *p {
            Probe::Dtw => self.k.eval(x_i, x_j, &mut self.buf.borrow_mut()),
            Probe::Record(v) => {
                v.push(x_j.clone());
                0.0
            }
            Probe::Pick { target, seen } => {
                *seen += 1;
                f64::from(*seen - 1 == *target)
            }
        })
    }
}

/// SMO settings passed to smartcore.
#[derive(Clone, Copy, Debug)]
pub struct SmoSettings {
    pub c: f64,
    pub tol: f64,
    pub epochs: usize,
    pub seed: u64,
}

fn smartcore_err(e: Failed) -> ModelError {
    ModelError::Training(format!("DTW SVM (smartcore SVC): {e}"))
}

/// smartcore's SVC settings with our kernel behind `probe`.
fn svc_params(
    k: DtwKernel,
    s: &SmoSettings,
    nf: usize,
    probe: Rc<RefCell<Probe>>,
) -> SVCParameters<f64, i32, DenseMatrix<f64>, Vec<i32>> {
    SVCParameters::default()
        .with_c(s.c)
        .with_tol(s.tol)
        .with_epoch(s.epochs)
        .with_seed(Some(s.seed))
        .with_kernel(SmoKernel {
            k,
            buf: RefCell::new(k.buffer(nf)),
            probe,
        })
}

/// Fits smartcore's SVC with the DTW kernel on standardised windows `x` (`nf` values each).
pub fn fit(
    x: &[f64],
    y: &[u8],
    nf: usize,
    k: DtwKernel,
    s: &SmoSettings,
) -> Result<Fitted, ModelError> {
    let n = y.len();
    let xm = DenseMatrix::new(n, nf, x.to_vec(), false).map_err(smartcore_err)?;
    let yv: Vec<i32> = y.iter().map(|&v| i32::from(v)).collect();
    let probe = Rc::new(RefCell::new(Probe::Dtw));
    let check_rows = n.min(8);
    let checked = DenseMatrix::new(check_rows, nf, x[..check_rows * nf].to_vec(), false)
        .map_err(smartcore_err)?;
    let probe_row = DenseMatrix::new(1, nf, x[..nf].to_vec(), false).map_err(smartcore_err)?;
    let params = svc_params(k, s, nf, Rc::clone(&probe));
    let svc = SVC::fit(&xm, &yv, &params).map_err(smartcore_err)?;
    let want = svc.decision_function(&checked).map_err(smartcore_err)?;
    *probe.borrow_mut() = Probe::Record(Vec::new());
    let bias = svc.decision_function(&probe_row).map_err(smartcore_err)?[0];
    let rows = match std::mem::take(&mut *probe.borrow_mut()) {
        Probe::Record(v) => v,
        _ => unreachable!("the probe was set to Record above"),
    };
    let mut coef = Vec::with_capacity(rows.len());
    for target in 0..rows.len() {
        *probe.borrow_mut() = Probe::Pick { target, seen: 0 };
        coef.push(svc.decision_function(&probe_row).map_err(smartcore_err)?[0] - bias);
    }
    let support: Vec<f64> = rows.concat();
    let mut f = Fitted {
        support,
        coef,
        bias,
        readback_error: 0.0,
    };
    f.readback_error = readback_error(&f, &k, &x[..check_rows * nf], nf, &want);
    let tolerance = 1e-9 * (1.0 + f.coef.iter().map(|c| c.abs()).sum::<f64>());
    // A NaN read-back error fails too.
    if f.readback_error.is_nan() || f.readback_error > tolerance {
        return Err(ModelError::Training(format!(
            "DTW SVM: the support vectors read back from smartcore give decision values {:.3e} away from smartcore's own",
            f.readback_error
        )));
    }
    Ok(f)
}

fn readback_error(f: &Fitted, k: &DtwKernel, x: &[f64], nf: usize, want: &[f64]) -> f64 {
    let mut buf = k.buffer(nf);
    x.chunks_exact(nf)
        .zip(want)
        .map(|(row, &w)| (decision(f, k, row, nf, &mut buf) - w).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Standardised-looking windows of 6 steps × 2: positives rise late in feature 0.
    fn windows(n: usize, seed: u64) -> (Vec<f64>, Vec<u8>) {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..n {
            let pos = i % 2 == 0;
            let at = rng.gen_range(2..5);
            for s in 0..6 {
                let rise = if pos && s >= at { 1.5 } else { 0.0 };
                x.push(rise + rng.gen_range(-0.5..0.5));
                x.push(rng.gen_range(-1.0..1.0));
            }
            y.push(pos as u8);
        }
        (x, y)
    }

    /// Our stored form, after a JSON round trip, scores fresh windows as smartcore's own
    /// `decision_function` of the same fit does.
    #[test]
    fn stored_form_matches_smartcores_decision_function_on_new_windows() {
        let (x, y) = windows(60, 1);
        let k = DtwKernel {
            gamma: 0.7,
            band: 2,
            step_dim: 2,
        };
        let s = SmoSettings {
            c: 10.0,
            tol: 1e-3,
            epochs: 2,
            seed: 5,
        };
        let fitted = fit(&x, &y, 12, k, &s).unwrap();
        let stored: Fitted =
            serde_json::from_str(&serde_json::to_string(&fitted).unwrap()).unwrap();
        // smartcore's SVC fitted alike (same data, settings and seed), asked directly.
        let xm = DenseMatrix::new(60, 12, x.clone(), false).unwrap();
        let yv: Vec<i32> = y.iter().map(|&v| i32::from(v)).collect();
        let params = svc_params(k, &s, 12, Rc::new(RefCell::new(Probe::Dtw)));
        let svc = SVC::fit(&xm, &yv, &params).unwrap();
        let (xt, _) = windows(40, 2);
        let want = svc
            .decision_function(&DenseMatrix::new(40, 12, xt.clone(), false).unwrap())
            .unwrap();
        let mut buf = k.buffer(12);
        let mut spread = 0.0f64;
        for (row, w) in xt.chunks_exact(12).zip(&want) {
            let ours = decision(&stored, &k, row, 12, &mut buf);
            assert!((ours - w).abs() < 1e-9, "ours {ours} vs smartcore {w}");
            spread = spread.max(w.abs());
        }
        // The comparison is not between zeros.
        assert!(spread > 0.1, "{spread}");
        assert!(!stored.coef.is_empty());
    }
}
