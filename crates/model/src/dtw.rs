//! Dynamic time warping between two windows' per-step feature sequences (the distance inside the
//! DTW kernel of [`super::dtw_svm`]).
//!
//! The DTW: Sakoe–Chiba band of `band` steps (|i − j| ≤ band), step pattern *symmetric2*
//! (g(i,j) = min(g(i−1,j) + c, g(i−1,j−1) + 2c, g(i,j−1) + c), Sakoe and Chiba 1978), local cost
//! c(i,j) = mean squared difference of the standardised step vectors, and the total normalised by
//! n + m. With `band = 0` it is the mean squared difference of the flattened windows, so
//! `exp(−γ·DTW)` is then exactly a Gaussian kernel (positive definite); with a band it is not
//! guaranteed to be.

/// DTW distance between sequences `a` and `b` (`n` steps of `d` values each, step-major).
/// `buf` must hold `(n + 1)²` values; it is overwritten (no allocation here: the Gram matrix
/// calls this n² times).
pub fn dtw(a: &[f64], b: &[f64], d: usize, band: usize, buf: &mut [f64]) -> f64 {
    let n = a.len() / d.max(1);
    let w = n + 1;
    debug_assert_eq!(a.len(), b.len());
    debug_assert!(buf.len() >= w * w);
    buf[..w * w].fill(f64::INFINITY);
    buf[0] = 0.0;
    let inv_d = 1.0 / d.max(1) as f64;
    for i in 1..=n {
        let ai = &a[(i - 1) * d..i * d];
        let lo = i.saturating_sub(band).max(1);
        let hi = (i + band).min(n);
        for j in lo..=hi {
            let bj = &b[(j - 1) * d..j * d];
            let c = ai
                .iter()
                .zip(bj)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f64>()
                * inv_d;
            let up = buf[(i - 1) * w + j] + c;
            let left = buf[i * w + j - 1] + c;
            let diag = buf[(i - 1) * w + j - 1] + 2.0 * c;
            buf[i * w + j] = up.min(left).min(diag);
        }
    }
    buf[n * w + n] / (2 * n) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(vals: &[f64]) -> Vec<f64> {
        vals.to_vec()
    }

    #[test]
    fn dtw_is_zero_on_itself_and_symmetric() {
        let a = seq(&[0.0, 1.0, 2.0, 3.0, 2.0, 1.0]);
        let b = seq(&[1.0, 1.0, 0.5, 3.0, 2.5, 0.0]);
        let mut buf = vec![0.0; 49];
        assert_eq!(dtw(&a, &a, 1, 2, &mut buf), 0.0);
        assert_eq!(dtw(&a, &b, 1, 2, &mut buf), dtw(&b, &a, 1, 2, &mut buf));
    }

    #[test]
    fn band_zero_is_the_mean_squared_difference() {
        // Two steps of two features.
        let a = seq(&[0.0, 1.0, 2.0, 3.0]);
        let b = seq(&[1.0, 1.0, 2.0, 1.0]);
        let mut buf = vec![0.0; 9];
        let msd = (1.0 + 0.0 + 0.0 + 4.0) / 4.0;
        assert!((dtw(&a, &b, 2, 0, &mut buf) - msd).abs() < 1e-12);
    }

    #[test]
    fn warping_forgives_a_time_shift() {
        // The same bump one step later: cheap with a band, costly without.
        let a = seq(&[0.0, 0.0, 5.0, 0.0, 0.0, 0.0]);
        let b = seq(&[0.0, 0.0, 0.0, 5.0, 0.0, 0.0]);
        let mut buf = vec![0.0; 49];
        let rigid = dtw(&a, &b, 1, 0, &mut buf);
        let warped = dtw(&a, &b, 1, 1, &mut buf);
        assert!(rigid > 8.0, "{rigid}");
        assert!(warped < 1e-12, "{warped}");
    }

    proptest::proptest! {
        #[test]
        fn dtw_is_symmetric_nonnegative_and_at_most_the_rigid_distance(
            v in proptest::collection::vec(-5.0f64..5.0, 24),
            band in 0usize..4,
        ) {
            // Two windows of 6 steps of 2 features.
            let (a, b) = v.split_at(12);
            let mut buf = vec![0.0; 49];
            let d = dtw(a, b, 2, band, &mut buf);
            let rigid = dtw(a, b, 2, 0, &mut buf);
            proptest::prop_assert!(d >= 0.0);
            proptest::prop_assert!((d - dtw(b, a, 2, band, &mut buf)).abs() < 1e-12);
            // The diagonal path is inside every band and costs the rigid distance.
            proptest::prop_assert!(d <= rigid + 1e-12);
        }
    }
}
