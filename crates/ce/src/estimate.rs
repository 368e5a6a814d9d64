//! `--estimate`: the CE method as it was born, for rare-event probability estimation. A
//! multilevel CE (performance = smallest ego-adversary proximity, levels gamma_t = rho-quantile down to
//! 0, likelihood-ratio weighted updates W = f(X;u)/f(X;v_{t-1})) finds an importance-sampling
//! density v for one cut-in encounter; then P(collision) = E_u[I] is estimated as the mean of
//! I(X) W(X) over draws from v, with its standard error and 95 % interval, next to plain Monte
//! Carlo from u with the same total number of rollouts.
//!
//! To keep the likelihood ratios well behaved, CE tilts only the adversary's move probabilities
//! and mean accelerations (the independent adversary and the standard deviations stay at u), and
//! the final draws come from the defensive mixture 0.7 v + 0.3 u (so W <= 1 / 0.3): a converged
//! v covers one or a few collision modes, and the u share keeps the others represented.

use super::config::GenerateConfig;
use super::dist::{Floors, SceneDist, WorldPlans};
use super::search::{encounter_batch, rng_for, simulate, Batch, Side};
use mlcp_sim::{RolloutResult, ADVERSARY};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The estimate and its Monte Carlo comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Importance-sampling estimate of P(first contact is adversary-ego) under u.
    pub p_is: f64,
    pub se_is: f64,
    pub ci95_is: [f64; 2],
    /// Draws from the final CE density.
    pub is_samples: u64,
    /// Draws from v that hit the event.
    pub is_hits: u64,
    /// Levels gamma_t of the multilevel CE, m.
    pub levels: Vec<f64>,
    pub ce_iterations: usize,
    pub ce_rollouts: u64,
    /// Plain Monte Carlo from u with ce_rollouts + is_samples rollouts.
    pub p_mc: f64,
    pub se_mc: f64,
    /// Wilson 95 % interval.
    pub ci95_mc: [f64; 2],
    pub mc_samples: u64,
    pub mc_hits: u64,
    /// se / p (None when p = 0).
    pub relative_error_is: Option<f64>,
    pub relative_error_mc: Option<f64>,
}

/// The fixed encounter `--estimate` asks about.
pub fn estimate_batch(cfg: &GenerateConfig) -> Batch {
    let e = &cfg.estimate;
    let side = if e.left { Side::Left } else { Side::Right };
    encounter_batch(
        cfg,
        cfg.sim,
        u64::MAX,
        side,
        e.ego_speed,
        e.adversary_dx,
        e.adversary_dv,
        e.independent_dx,
    )
}

fn hit(r: &RolloutResult) -> bool {
    r.collision.is_some_and(|c| c.is_ego_with(ADVERSARY))
}

/// Performance: 0 on the event, else the smallest ego-adversary proximity plus a small share
/// of its time average (which breaks the many ties of worlds that merely pass alongside, so
/// that the levels keep falling) plus a margin.
fn score(r: &RolloutResult) -> f64 {
    if hit(r) {
        0.0
    } else {
        r.min_proximity + 0.05 * r.mean_proximity + 0.01
    }
}

struct Draw {
    plans: WorldPlans,
    score: f64,
    log_w: f64,
}

/// Share of the defensive mixture drawn from u in the final importance sampling.
const DEFENSIVE: f64 = 0.3;

/// `n` draws from `(1 - defensive) v + defensive u` with their log likelihood ratios u / mixture.
fn draws(
    cfg: &GenerateConfig,
    b: &Batch,
    v: &SceneDist,
    defensive: f64,
    (stream, iter): (u64, u64),
    n: usize,
) -> Vec<Draw> {
    (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng = rng_for(cfg.seed, b.id, stream, iter, i as u64);
            let mut plans = WorldPlans::default();
            if defensive > 0.0 && rng.gen_bool(defensive) {
                b.initial.sample(&mut rng, &mut plans);
            } else {
                v.sample(&mut rng, &mut plans);
            }
            let r = simulate(cfg, b, &plans);
            let (lu, lv) = (b.initial.log_pdf(&plans), v.log_pdf(&plans));
            let log_mix = if defensive > 0.0 {
                log_add((1.0 - defensive).ln() + lv, defensive.ln() + lu)
            } else {
                lv
            };
            Draw {
                plans,
                score: score(&r),
                log_w: lu - log_mix,
            }
        })
        .collect()
}

fn log_add(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// Multilevel CE for the IS density, then the IS and plain MC estimates.
pub fn estimate(cfg: &GenerateConfig) -> Estimate {
    let e = &cfg.estimate;
    let b = estimate_batch(cfg);
    let floors = Floors {
        prob: cfg.ce.prob_floor.max(1e-4),
        sigma: cfg.ce.sigma_floor,
    };
    let mut v = b.initial.clone();
    let mut levels = Vec::new();
    let mut rollouts = 0u64;
    let n_elite = ((e.rho * e.samples as f64).ceil() as usize).clamp(1, e.samples);
    for t in 1..=e.max_iterations {
        let mut d = draws(cfg, &b, &v, 0.0, (20, t as u64), e.samples);
        rollouts += e.samples as u64;
        d.sort_by(|a, b| a.score.total_cmp(&b.score));
        let gamma = d[n_elite - 1].score.max(0.0);
        levels.push(gamma);
        // The lowest ceil(rho N) draws (ties at the level do not flood the elite set), or every
        // hit once the level reaches the event.
        let n_fit = if gamma == 0.0 {
            d.iter().filter(|x| x.score == 0.0).count()
        } else {
            n_elite
        };
        let elite = d[..n_fit].iter();
        if let Some(new) = v.fit(elite.map(|x| (&x.plans, x.log_w.exp())), floors) {
            v.smooth_towards(&new, cfg.ce.alpha);
            // Only the adversary's move probabilities and mean accelerations are tilted:
            // keeping the independent adversary and the standard deviations at u keeps the
            // likelihood ratios from degenerating in 2 x 10 x 6 dimensions.
            v.independent = b.initial.independent.clone();
            v.adversary.sigma.clone_from(&b.initial.adversary.sigma);
        }
        if gamma == 0.0 {
            break;
        }
    }
    let d = draws(cfg, &b, &v, DEFENSIVE, (21, 0), e.is_samples);
    let zs: Vec<f64> = d
        .iter()
        .map(|x| if x.score == 0.0 { x.log_w.exp() } else { 0.0 })
        .collect();
    let n = zs.len() as f64;
    let p_is = zs.iter().sum::<f64>() / n;
    let var = zs.iter().map(|z| (z - p_is) * (z - p_is)).sum::<f64>() / (n - 1.0);
    let se_is = (var / n).sqrt();
    let mc_n = rollouts + e.is_samples as u64;
    let mc = draws(cfg, &b, &b.initial, 0.0, (22, 0), mc_n as usize);
    let k = mc.iter().filter(|x| x.score == 0.0).count() as u64;
    let p_mc = k as f64 / mc_n as f64;
    let se_mc = (p_mc * (1.0 - p_mc) / mc_n as f64).sqrt();
    Estimate {
        p_is,
        se_is,
        ci95_is: [(p_is - 1.96 * se_is).max(0.0), p_is + 1.96 * se_is],
        is_samples: e.is_samples as u64,
        is_hits: d.iter().filter(|x| x.score == 0.0).count() as u64,
        ce_iterations: levels.len(),
        levels,
        ce_rollouts: rollouts,
        p_mc,
        se_mc,
        ci95_mc: wilson(k, mc_n),
        mc_samples: mc_n,
        mc_hits: k,
        relative_error_is: (p_is > 0.0).then(|| se_is / p_is),
        relative_error_mc: (p_mc > 0.0).then(|| se_mc / p_mc),
    }
}

/// Wilson score 95 % interval for k successes in n trials.
pub fn wilson(k: u64, n: u64) -> [f64; 2] {
    let (k, n, z) = (k as f64, n as f64, 1.96f64);
    let p = k / n;
    let den = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / den;
    let h = z * ((p * (1.0 - p) + z * z / (4.0 * n)) / n).sqrt() / den;
    [(c - h).max(0.0), (c + h).min(1.0)]
}

/// Plain Monte Carlo from u for the estimate's encounter: hits in `n` rollouts (RNG stream
/// `stream`, so that a reference run is independent of the estimate's own draws).
pub fn plain_monte_carlo(cfg: &GenerateConfig, n: usize, stream: u64) -> u64 {
    let b = estimate_batch(cfg);
    draws(cfg, &b, &b.initial, 0.0, (stream, 0), n)
        .iter()
        .filter(|x| x.score == 0.0)
        .count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_brackets_the_rate() {
        let [lo, hi] = wilson(10, 1000);
        assert!(lo < 0.01 && hi > 0.01 && lo > 0.004 && hi < 0.02);
        let [lo0, hi0] = wilson(0, 1000);
        assert!(lo0 == 0.0 && hi0 < 0.005);
    }
}
