//! The statistics of the report: exact (Garwood) Poisson confidence intervals for event counts,
//! rates per exposure with those intervals, rate ratios against a known baseline, and
//! distribution summaries.
//!
//! Garwood (1936): for `k` events the central `1 − α` interval of the Poisson mean is
//! `[χ²(α/2; 2k) / 2, χ²(1 − α/2; 2k + 2) / 2]`, i.e. the `α/2` quantile of Gamma(k, 1) and the
//! `1 − α/2` quantile of Gamma(k + 1, 1); the lower end is 0 when `k = 0`, and the upper end is
//! then `−ln(α/2)`: 3.689 events at 95 %, the one-sided 97.5 % bound (the one-sided 95 % bound
//! would be 2.996). ln Γ and P(a, x) are `statrs`'s; the quantile is our safeguarded Newton
//! inversion of P; the published values in the tests below are the check.

use serde::Serialize;

/// ln Γ(x) for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

/// The regularised lower incomplete gamma function P(a, x), a > 0, x ≥ 0 (NaN outside).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    statrs::function::gamma::checked_gamma_lr(a, x).unwrap_or(f64::NAN)
}

/// The `p` quantile of Gamma(shape `a`, scale 1): x with P(a, x) = p, for a > 0, 0 < p < 1.
/// A bracket, then Newton steps on `statrs`'s P(a, x) kept inside it (bisection when a step
/// leaves it). Not `statrs::distribution::Gamma::inverse_cdf`: in 0.18 it returns NaN for small
/// shapes at small p (a = 0.5, p = 1e-6), which `gamma_quantile_inverts_gamma_p` catches.
pub fn gamma_quantile(p: f64, a: f64) -> f64 {
    // Bracket, then Newton steps kept inside the bracket (bisection when a step leaves it).
    let (mut lo, mut hi) = (0.0, a.max(1.0));
    while gamma_p(a, hi) < p {
        lo = hi;
        hi *= 2.0;
    }
    let mut x = 0.5 * (lo + hi);
    let ln_g = ln_gamma(a);
    for _ in 0..200 {
        let f = gamma_p(a, x) - p;
        if f.abs() < 1e-15 {
            break;
        }
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let density = ((a - 1.0) * x.ln() - x - ln_g).exp();
        let step = x - f / density;
        x = if density > 0.0 && step > lo && step < hi {
            step
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-14 * hi.max(1e-300) {
            break;
        }
    }
    x
}

/// The exact central `level` (e.g. 0.95) confidence interval of a Poisson mean after `k` events.
pub fn garwood(k: u64, level: f64) -> (f64, f64) {
    let alpha = 1.0 - level;
    let kf = k as f64;
    let lo = if k == 0 {
        0.0
    } else {
        gamma_quantile(alpha / 2.0, kf)
    };
    (lo, gamma_quantile(1.0 - alpha / 2.0, kf + 1.0))
}

/// A count per exposure, scaled (`per` units of exposure), with its Garwood interval. With no
/// exposure the rate is undefined: `value`, `lo` and `hi` are `None` (never NaN).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rate {
    pub count: u64,
    pub exposure: f64,
    pub per: f64,
    pub value: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    /// True when `count` is 0: `hi` is then the bound to read, the central interval's upper end,
    /// i.e. the one-sided `(1 + level) / 2` bound (97.5 % for 95 %: 3.689 events, not 2.996).
    pub upper_bound_only: bool,
}

impl Rate {
    /// `count` events over `exposure` (hours, km, …), per `per` units.
    pub fn new(count: u64, exposure: f64, per: f64, level: f64) -> Self {
        let defined = exposure.is_finite() && exposure > 0.0;
        let (lo, hi) = garwood(count, level);
        let scale = |v: f64| defined.then(|| v / exposure * per);
        Rate {
            count,
            exposure: if exposure.is_finite() { exposure } else { 0.0 },
            per,
            value: scale(count as f64),
            lo: scale(lo),
            hi: scale(hi),
            upper_bound_only: count == 0,
        }
    }

    /// This rate divided by a known `baseline` rate (same units): the ratio and its interval.
    pub fn ratio_to(&self, baseline: f64) -> Ratio {
        let ok = baseline.is_finite() && baseline > 0.0;
        let div = |v: Option<f64>| v.filter(|_| ok).map(|v| v / baseline);
        Ratio {
            baseline,
            value: div(self.value),
            lo: div(self.lo),
            hi: div(self.hi),
        }
    }
}

/// A rate ratio against a known baseline with its interval (`None` when undefined).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ratio {
    pub baseline: f64,
    pub value: Option<f64>,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

/// A distribution in a few numbers (`None` fields when there is no value).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    pub n: usize,
    pub min: Option<f64>,
    pub p25: Option<f64>,
    pub median: Option<f64>,
    pub p75: Option<f64>,
    pub max: Option<f64>,
    pub mean: Option<f64>,
}

/// The linearly interpolated `q` quantile of sorted values (R's type 7).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (i, w) = (h.floor() as usize, h - h.floor());
    match sorted.get(i + 1) {
        Some(&next) => sorted[i] + w * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Summarises the finite values (others are ignored).
pub fn summarize(values: impl IntoIterator<Item = f64>) -> Summary {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Summary::default();
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Summary {
        n,
        min: Some(v[0]),
        p25: Some(quantile(&v, 0.25)),
        median: Some(quantile(&v, 0.5)),
        p75: Some(quantile(&v, 0.75)),
        max: Some(v[n - 1]),
        mean: Some(v.iter().sum::<f64>() / n as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn garwood_matches_published_values() {
        // 95 %, checked against Poisson tail sums solved by bisection.
        let cases: [(u64, f64, f64); 6] = [
            (0, 0.0, 3.688879),
            (1, 0.025318, 5.571643),
            (2, 0.242209, 7.224688),
            (5, 1.623486, 11.668332),
            (10, 4.795389, 18.390356),
            (100, 81.363991, 121.626794),
        ];
        for (k, lo, hi) in cases {
            let (l, h) = garwood(k, 0.95);
            assert!(close(l, lo, 1e-5), "k={k}: lo {l} vs {lo}");
            assert!(close(h, hi, 1e-5), "k={k}: hi {h} vs {hi}");
        }
        // 90 %: k = 0 → −ln 0.05; k = 3 → [0.8177, 7.7537].
        assert!(close(garwood(0, 0.9).1, -(0.05f64).ln(), 1e-9));
        let (l, h) = garwood(3, 0.9);
        assert!(
            close(l, 0.817_691, 1e-5) && close(h, 7.753_657, 1e-5),
            "{l} {h}"
        );
    }

    #[test]
    fn gamma_quantile_inverts_gamma_p() {
        for a in [0.5, 1.0, 2.0, 7.5, 30.0, 1000.0, 20_000.0] {
            for p in [1e-6, 0.025, 0.5, 0.975, 1.0 - 1e-9] {
                let x = gamma_quantile(p, a);
                assert!(close(gamma_p(a, x), p, 1e-10), "a={a} p={p}: x={x}");
            }
        }
        // Exponential: P(1, x) = 1 − e^−x.
        assert!(close(gamma_p(1.0, 2.0), 1.0 - (-2.0f64).exp(), 1e-14));
        assert!(close(ln_gamma(10.0), (362_880.0f64).ln(), 1e-12));
    }

    #[test]
    fn rates_scale_and_never_nan() {
        let r = Rate::new(10, 2000.0, 1000.0, 0.95);
        assert_eq!(r.value, Some(5.0));
        assert!(close(r.lo.unwrap(), 4.795389 / 2.0, 1e-5));
        assert!(close(r.hi.unwrap(), 18.390356 / 2.0, 1e-5));
        let zero = Rate::new(0, 500.0, 1e6, 0.95);
        assert_eq!(zero.value, Some(0.0));
        assert!(zero.upper_bound_only && close(zero.hi.unwrap(), 3.688879 / 500.0 * 1e6, 1e-3));
        let none = Rate::new(3, 0.0, 1e6, 0.95);
        assert_eq!((none.value, none.lo, none.hi), (None, None, None));
        let nan = Rate::new(3, f64::NAN, 1e6, 0.95);
        assert_eq!((nan.value, nan.exposure), (None, 0.0));
        let ratio = r.ratio_to(2.5);
        assert_eq!(ratio.value, Some(2.0));
        assert!(close(ratio.hi.unwrap(), 18.390356 / 5.0, 1e-5));
        assert_eq!(r.ratio_to(0.0).value, None);
    }

    #[test]
    fn summaries_use_interpolated_quantiles() {
        let s = summarize([4.0, 1.0, 3.0, 2.0, f64::NAN]);
        assert_eq!(s.n, 4);
        assert_eq!((s.min, s.max, s.mean), (Some(1.0), Some(4.0), Some(2.5)));
        assert_eq!(
            (s.p25, s.median, s.p75),
            (Some(1.75), Some(2.5), Some(3.25))
        );
        assert_eq!(summarize([]), Summary::default());
        assert_eq!(summarize([7.0]).median, Some(7.0));
    }
}
