//! Unit tests of the DTW-kernel SVM on synthetic windows whose class is a time-shifted bump.

use super::*;
use rand::Rng;

/// Windows of 10 steps × 2 features: positives carry a bump in feature 0 at a random step,
/// negatives a dip; feature 1 is noise.
fn bumps(n: usize, seed: u64) -> (Vec<f64>, Vec<u8>) {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for i in 0..n {
        let pos = i % 2 == 0;
        let at = rng.gen_range(2..8);
        for s in 0..10 {
            let bump = if s == at { 3.0 } else { 0.0 };
            let signed = if pos { bump } else { -bump };
            x.push(signed + rng.gen_range(-0.3..0.3));
            x.push(rng.gen_range(-1.0..1.0));
        }
        y.push(pos as u8);
    }
    (x, y)
}

#[test]
fn separates_time_shifted_bumps_on_held_out_windows() {
    let (x, y) = bumps(120, 1);
    let m = fit(&x, &y, 20, 2, &DtwSvmParams::default()).unwrap();
    assert!(m.report.n_support > 0 && m.report.n_support <= 120);
    assert!(
        m.fitted.readback_error < 1e-9,
        "{}",
        m.fitted.readback_error
    );
    let (xt, yt) = bumps(100, 2);
    let d = m.decide(&xt);
    let right = d
        .alerts
        .iter()
        .zip(&yt)
        .filter(|(a, &y)| **a == (y == 1))
        .count();
    assert!(right >= 90, "{right}/100 right");
}

#[test]
fn band_zero_kernel_is_positive_definite_and_a_band_is_reported() {
    let (x, y) = bumps(60, 3);
    let p = DtwSvmParams {
        band: 0,
        ..Default::default()
    };
    let m = fit(&x, &y, 20, 2, &p).unwrap();
    assert_eq!(m.report.negative_eigenvalues, 0, "{:?}", m.report);
    assert!(m.report.min_eigenvalue > -1e-9);
    // Trace = 60 (unit diagonal), so the largest eigenvalue is at least 1.
    assert!(m.report.max_eigenvalue >= 1.0);
    let banded = fit(&x, &y, 20, 2, &DtwSvmParams::default()).unwrap();
    assert!(banded.report.min_eigenvalue <= banded.report.max_eigenvalue);
    assert_eq!(banded.report.gram_sample, 60);
}

#[test]
fn fit_is_deterministic_and_subsamples_by_seed() {
    let (x, y) = bumps(80, 4);
    let p = DtwSvmParams {
        max_train: 50,
        ..Default::default()
    };
    let a = fit(&x, &y, 20, 2, &p).unwrap();
    let b = fit(&x, &y, 20, 2, &p).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.report.train_windows, 50);
}

#[test]
fn bad_input_is_an_error() {
    let (x, y) = bumps(10, 5);
    assert!(fit(&x, &y, 20, 3, &DtwSvmParams::default()).is_err());
    let ones = vec![1u8; 10];
    let e = fit(&x, &ones, 20, 2, &DtwSvmParams::default()).unwrap_err();
    assert!(e.to_string().contains("both classes"), "{e}");
    let mut nan = x.clone();
    nan[45] = f64::NAN;
    let e = fit(&nan, &y, 20, 2, &DtwSvmParams::default()).unwrap_err();
    assert!(e.to_string().contains("window 2"), "{e}");
}
