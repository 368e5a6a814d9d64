//! Plain Monte Carlo from the initial distribution with the CE search's rollout budget: how many
//! valid vanilla/perturbed pairs (and single collision paths) it finds.

use super::config::GenerateConfig;
use super::cost::{is_ego_collision, pair_cost, Archive};
use super::dist::WorldPlans;
use super::search::{rng_for, simulate, Batch};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What plain Monte Carlo found with a given budget.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MonteCarloBaseline {
    /// Rollouts simulated (two per pair).
    pub rollouts: u64,
    /// Pairs drawn (both members from the initial distribution u).
    pub pairs_sampled: u64,
    /// Pairs meeting every rigid constraint (what one CE batch must produce).
    pub valid_pairs: u64,
    /// rollouts / valid_pairs (None when none was found).
    pub rollouts_per_pair: Option<f64>,
    /// Single rollouts whose first contact is the adversary hitting the ego late enough.
    pub collision_paths: u64,
    /// rollouts / collision_paths (None when none was found).
    pub rollouts_per_collision: Option<f64>,
}

/// Runs about `budget` rollouts of pairs from u, cycling over the batches' scenes.
pub fn monte_carlo(cfg: &GenerateConfig, batches: &[Batch], budget: u64) -> MonteCarloBaseline {
    if batches.is_empty() || budget < 2 {
        return MonteCarloBaseline::default();
    }
    let pairs = budget / 2;
    let archive = Archive::default();
    let (valid, hits) = (0..pairs)
        .into_par_iter()
        .map(|i| {
            let b = &batches[(i % batches.len() as u64) as usize];
            let mut rng = rng_for(cfg.seed, b.id, 9, 0, i);
            let (mut v, mut p) = (WorldPlans::default(), WorldPlans::default());
            b.initial.sample(&mut rng, &mut v);
            b.initial.sample(&mut rng, &mut p);
            let (rv, rp) = (simulate(cfg, b, &v), simulate(cfg, b, &p));
            let c = pair_cost(&cfg.cost, &b.grid, &v, &p, &rv, &rp, &archive);
            let t = cfg.cost.min_collision_t;
            (
                (c.violations == 0) as u64,
                is_ego_collision(&rv, t) as u64 + is_ego_collision(&rp, t) as u64,
            )
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let rollouts = 2 * pairs;
    let per = |k: u64| (k > 0).then(|| rollouts as f64 / k as f64);
    MonteCarloBaseline {
        rollouts,
        pairs_sampled: pairs,
        valid_pairs: valid,
        rollouts_per_pair: per(valid),
        collision_paths: hits,
        rollouts_per_collision: per(hits),
    }
}
