//! Baselines for the MLCP on the same windows: an SVM (linfa-svm, Gaussian kernel, on the
//! standardised flattened window), a time-to-collision threshold rule, and the RSS minimum safe
//! distance check (Shalev-Shwartz, Shammah, Shashua 2017). Each yields a score per window
//! (higher = more dangerous) and an alert decision.

use linfa::prelude::*;
use linfa_svm::Svm;
use mlcp_features::FeatureSpec;
use ndarray::{Array1, Array2, ArrayView1};
use serde::{Deserialize, Serialize};

pub use mlcp_model::dtw_svm::Decisions;

/// Index of per-step feature `name` at step `k` in a window row.
fn idx(spec: &FeatureSpec, k: usize, name: &str) -> usize {
    let j = spec
        .step_features
        .iter()
        .position(|f| f == name)
        .unwrap_or(0);
    k * spec.step_features.len() + j
}

/// Time-to-collision rule: alert when the window's last-step TTC (both gaps closing at constant
/// relative velocity, the `ttc` feature) is below `threshold_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TtcRule {
    pub threshold_s: f64,
}

impl TtcRule {
    pub fn decide(&self, spec: &FeatureSpec, x: &[f64]) -> Decisions {
        let nf = spec.n_features();
        let i = idx(spec, spec.n_steps() - 1, "ttc");
        let ttc: Vec<f64> = x.chunks_exact(nf).map(|r| r[i]).collect();
        Decisions {
            alerts: ttc.iter().map(|&t| t < self.threshold_s).collect(),
            scores: ttc.iter().map(|&t| spec.ttc_cap_s - t).collect(),
        }
    }

    /// The threshold (0.1 s grid up to the cap) with the best F1 on the training windows.
    pub fn fit(spec: &FeatureSpec, x: &[f64], y: &[u8]) -> TtcRule {
        let mut best = (f64::NEG_INFINITY, 1.5);
        let steps = (spec.ttc_cap_s * 10.0).round() as usize;
        for s in 1..=steps {
            let rule = TtcRule {
                threshold_s: s as f64 / 10.0,
            };
            let d = rule.decide(spec, x);
            let f1 = mlcp_model::Metrics::from_predictions(&d.alerts, y, None).f1;
            if f1 > best.0 + 1e-12 {
                best = (f1, rule.threshold_s);
            }
        }
        TtcRule {
            threshold_s: best.1,
        }
    }
}

/// RSS parameters (SI units). Defaults: response time ρ = 0.5 s, longitudinal a_accel,max = 3,
/// a_brake,min = 4, a_brake,max = 8 m/s²; lateral a_accel,max = 0.2, a_brake,min = 0.8 m/s²,
/// fluctuation margin μ = 0.1 m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RssParams {
    pub rho_s: f64,
    pub a_accel_max: f64,
    pub a_brake_min: f64,
    pub a_brake_max: f64,
    pub a_lat_accel_max: f64,
    pub a_lat_brake_min: f64,
    pub mu_m: f64,
}

impl Default for RssParams {
    fn default() -> Self {
        RssParams {
            rho_s: 0.5,
            a_accel_max: 3.0,
            a_brake_min: 4.0,
            a_brake_max: 8.0,
            a_lat_accel_max: 0.2,
            a_lat_brake_min: 0.8,
            mu_m: 0.1,
        }
    }
}

impl RssParams {
    /// RSS safe longitudinal distance for a rear car at `v_r` behind a front car at `v_f` (m/s).
    pub fn d_lon_min(&self, v_r: f64, v_f: f64) -> f64 {
        let p = self.rho_s;
        let v_rho = v_r + p * self.a_accel_max;
        (v_r * p + 0.5 * self.a_accel_max * p * p + v_rho * v_rho / (2.0 * self.a_brake_min)
            - v_f * v_f / (2.0 * self.a_brake_max))
            .max(0.0)
    }

    /// RSS safe lateral distance between a left car moving right at `v1` and a right car moving
    /// right at `v2` (m/s; velocities squared keep their sign). Both terms are the worst-case
    /// rightward displacement of each car: accelerate towards the other for ρ, then brake the
    /// lateral motion at `a_lat_brake_min`; a braking phase from lateral velocity `u` moves the
    /// car by `u·|u| / (2b)` in the direction of `u`, for the right car as for the left one
    /// (issue 12: the right car's braking term had its sign flipped).
    pub fn d_lat_min(&self, v1: f64, v2: f64) -> f64 {
        let p = self.rho_s;
        let a = self.a_lat_accel_max;
        let b = self.a_lat_brake_min;
        let (v1r, v2r) = (v1 + p * a, v2 - p * a);
        let left = 0.5 * (2.0 * v1 + p * a) * p + v1r * v1r.abs() / (2.0 * b);
        let right = 0.5 * (2.0 * v2 - p * a) * p + v2r * v2r.abs() / (2.0 * b);
        self.mu_m + (left - right).max(0.0)
    }

    /// Alert when the last step is RSS-dangerous: both the longitudinal and the lateral gap are
    /// below their safe distances. Score: the smaller of the two shortfalls (m; > 0 dangerous).
    pub fn decide(&self, spec: &FeatureSpec, x: &[f64]) -> Decisions {
        let nf = spec.n_features();
        let k = spec.n_steps() - 1;
        let g = |r: &[f64], name: &str| r[idx(spec, k, name)];
        let mut scores = Vec::with_capacity(x.len() / nf);
        for r in x.chunks_exact(nf) {
            let v_e = g(r, "ego_speed");
            let v_o = v_e + g(r, "rel_vx");
            let (v_r, v_f) = if g(r, "rel_x") >= 0.0 {
                (v_e, v_o)
            } else {
                (v_o, v_e)
            };
            let lon_short = self.d_lon_min(v_r, v_f) - g(r, "gap_long");
            // Rightward lateral velocities; the ego's own lateral velocity is ~0 in its frame.
            let v_other_right = -g(r, "rel_vy");
            let (v1, v2) = if g(r, "rel_y") >= 0.0 {
                (v_other_right, 0.0)
            } else {
                (0.0, v_other_right)
            };
            let lat_short = self.d_lat_min(v1, v2) - g(r, "gap_lat");
            scores.push(lon_short.min(lat_short));
        }
        Decisions {
            alerts: scores.iter().map(|&s| s > 0.0).collect(),
            scores,
        }
    }
}

/// SVM settings: Gaussian kernel `exp(-|x - x'|² / eps)` on standardised features with
/// `eps = eps_per_feature × n_features`, soft margin `c`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SvmParams {
    pub c: f64,
    pub eps_per_feature: f64,
}

impl Default for SvmParams {
    fn default() -> Self {
        SvmParams {
            c: 10.0,
            eps_per_feature: 1.0,
        }
    }
}

/// A fitted SVM with its standardisation.
pub struct SvmModel {
    mean: Vec<f64>,
    scale: Vec<f64>,
    svm: Svm<f64, bool>,
}

impl SvmModel {
    pub fn fit(
        x: &[f64],
        y: &[u8],
        n_features: usize,
        p: &SvmParams,
    ) -> Result<SvmModel, mlcp_model::ModelError> {
        let n = y.len();
        let mut mean = vec![0.0; n_features];
        let mut scale = vec![0.0; n_features];
        for r in x.chunks_exact(n_features) {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v / n as f64;
            }
        }
        for r in x.chunks_exact(n_features) {
            for ((s, v), m) in scale.iter_mut().zip(r).zip(&mean) {
                *s += (v - m) * (v - m) / n as f64;
            }
        }
        scale
            .iter_mut()
            .for_each(|s| *s = if *s > 1e-12 { 1.0 / s.sqrt() } else { 0.0 });
        let xs = standardise(x, &mean, &scale);
        let xs = Array2::from_shape_vec((n, n_features), xs)
            .map_err(|e| mlcp_model::ModelError::Training(e.to_string()))?;
        let ys: Array1<bool> = y.iter().map(|&v| v == 1).collect();
        let svm = Svm::<f64, bool>::params()
            .pos_neg_weights(p.c, p.c)
            .gaussian_kernel(p.eps_per_feature * n_features as f64)
            .fit(&Dataset::new(xs, ys))
            .map_err(|e| mlcp_model::ModelError::Training(format!("linfa-svm: {e}")))?;
        Ok(SvmModel { mean, scale, svm })
    }

    /// Decision values (distance to the separating surface; > 0 = collision side).
    pub fn decide(&self, x: &[f64]) -> Decisions {
        let nf = self.mean.len();
        let xs = standardise(x, &self.mean, &self.scale);
        let scores: Vec<f64> = xs
            .chunks_exact(nf)
            .map(|r| self.svm.weighted_sum(&ArrayView1::from(r)) - self.svm.rho)
            .collect();
        Decisions {
            alerts: scores.iter().map(|&s| s > 0.0).collect(),
            scores,
        }
    }
}

/// Rows of `x` standardised per column; with `mean.len()` a step's width, per step feature.
pub(crate) fn standardise(x: &[f64], mean: &[f64], scale: &[f64]) -> Vec<f64> {
    let nf = mean.len();
    let mut out = x.to_vec();
    for r in out.chunks_exact_mut(nf) {
        for ((v, m), s) in r.iter_mut().zip(mean).zip(scale) {
            *v = (*v - m) * s;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rss_distances_match_hand_computation() {
        let p = RssParams::default();
        // Rear 20 m/s, front 20 m/s: 20*0.5 + 0.5*3*0.25 + 21.5²/8 - 400/16 = 10 + 0.375 + 57.78125 - 25.
        assert!((p.d_lon_min(20.0, 20.0) - 43.15625).abs() < 1e-9);
        // A fast front car needs no gap.
        assert_eq!(p.d_lon_min(5.0, 40.0), 0.0);
        // Both still laterally: each drifts 0.025 + 0.1²/1.6 m towards the other.
        let d = p.d_lat_min(0.0, 0.0);
        let expect = 0.1 + 2.0 * (0.025 + 0.01 / 1.6);
        assert!((d - expect).abs() < 1e-12, "{d} vs {expect}");
        // Approaching laterally needs more room.
        assert!(p.d_lat_min(1.0, 0.0) > d);
    }

    /// The worst-case displacement (m) towards the other car of a car approaching it laterally
    /// at `v` that accelerates towards it at `a` for `rho`, then brakes its lateral motion at
    /// `b` until it stops: integrated numerically, independent of the closed form.
    fn integrate_reach(v: f64, rho: f64, a: f64, b: f64) -> f64 {
        let dt = 1e-6;
        let (mut t, mut u, mut x) = (0.0, v, 0.0);
        while t < rho {
            u += a * dt;
            x += u * dt;
            t += dt;
        }
        while u.abs() > b * dt {
            u -= b * dt * u.signum();
            x += u * dt;
        }
        x
    }

    #[test]
    fn rss_lateral_distance_of_a_closing_right_car_matches_integration() {
        // Issue 12: a right-side car closing at 1 m/s (moving left, v2 = -1) next to a left car
        // at rest. Independent value: both cars' worst-case paths integrated with 1 µs steps
        // (left car pushed right, right car pushed left): mu + 0.03125 + 1.28125 = 1.4125 m.
        let p = RssParams::default();
        let (rho, a, b) = (p.rho_s, p.a_lat_accel_max, p.a_lat_brake_min);
        let reach = integrate_reach(0.0, rho, a, b) + integrate_reach(1.0, rho, a, b);
        let expect = p.mu_m + reach;
        assert!((expect - 1.4125).abs() < 1e-4, "integrated {expect}");
        let d = p.d_lat_min(0.0, -1.0);
        assert!((d - expect).abs() < 1e-4, "{d} vs integrated {expect}");
        // The same situation mirrored (left car closing at 1 m/s) needs the same distance, and
        // the fault rules' formula agrees.
        assert!((p.d_lat_min(1.0, 0.0) - d).abs() < 1e-12);
        let f = mlcp_fault::FaultConfig::default();
        let rss = mlcp_fault::rss::safe_lateral_distance(0.0, 1.0, &f);
        assert!((rss - d).abs() < 1e-12, "{rss} vs {d}");
    }

    #[test]
    fn svm_separates_a_linear_rule() {
        let n = 200;
        let nf = 4;
        let x: Vec<f64> = (0..n * nf)
            .map(|i| ((i * 7919) % 1000) as f64 / 1000.0)
            .collect();
        let y: Vec<u8> = (0..n).map(|i| (x[i * nf] > 0.5) as u8).collect();
        let m = SvmModel::fit(&x, &y, nf, &SvmParams::default()).unwrap();
        let d = m.decide(&x);
        let acc = d
            .alerts
            .iter()
            .zip(&y)
            .filter(|(a, &y)| **a == (y == 1))
            .count();
        assert!(acc as f64 / n as f64 > 0.9, "accuracy {acc}/{n}");
    }
}
