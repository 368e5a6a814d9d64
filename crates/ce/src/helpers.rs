//! Helper paths of a batch: variant vanilla / variant perturbed paths drawn from the batch's
//! final CE distributions but sufficiently far from the core pair, and rudimentary paths drawn
//! from the initial (naturalistic) distributions, collision-free.

use super::config::GenerateConfig;
use super::cost::{is_clean, is_ego_collision, world_distance};
use super::dist::{PairDist, SceneDist, WorldPlans};
use super::search::{rng_for, simulate, Batch, PairSample};
use mlcp_sim::RolloutResult;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The kinds of generated paths: the paper's five, and scripted scenarios
/// (`generate --scenarios N`). This is the vocabulary of the path table's `path_type` column,
/// shared by the generator and the trainer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PathType {
    Vanilla,
    Perturbed,
    VariantVanilla,
    VariantPerturbed,
    Rudimentary,
    /// A scripted simulator scenario: cut-in collisions and ego rear-ends (label 1), near misses
    /// and safe traffic (label 0). Neither core nor variant.
    Scenario,
}

impl PathType {
    /// The paper's five path types (those the CE search produces).
    pub const ALL: [PathType; 5] = [
        PathType::Vanilla,
        PathType::Perturbed,
        PathType::VariantVanilla,
        PathType::VariantPerturbed,
        PathType::Rudimentary,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            PathType::Vanilla => "vanilla",
            PathType::Perturbed => "perturbed",
            PathType::VariantVanilla => "variant_vanilla",
            PathType::VariantPerturbed => "variant_perturbed",
            PathType::Rudimentary => "rudimentary",
            PathType::Scenario => "scenario",
        }
    }

    /// The type named by `s` (as in the path table).
    pub fn parse(s: &str) -> Option<PathType> {
        [PathType::Scenario]
            .into_iter()
            .chain(PathType::ALL)
            .find(|t| t.as_str() == s)
    }

    /// 1 for the paper's collision paths (perturbed, variant perturbed), 0 for its other three.
    /// A scenario's label comes from its truth, not its type: 0 here.
    pub fn label(self) -> i64 {
        matches!(self, PathType::Perturbed | PathType::VariantPerturbed) as i64
    }

    /// A vanilla/perturbed core path.
    pub fn is_core(self) -> bool {
        matches!(self, PathType::Vanilla | PathType::Perturbed)
    }

    /// A variant vanilla/perturbed path.
    pub fn is_variant(self) -> bool {
        matches!(self, PathType::VariantVanilla | PathType::VariantPerturbed)
    }
}

/// One accepted helper path.
#[derive(Clone, Debug)]
pub struct HelperPath {
    pub path_type: PathType,
    pub plans: WorldPlans,
    pub result: RolloutResult,
    /// Distance to the core path it was checked against (rudimentary: to the core vanilla).
    pub distance: f64,
}

/// Draws per parallel round.
const CHUNK: usize = 64;

/// Draws up to `want` paths from `dist` (widened towards `base` round by round) that `accept`.
#[allow(clippy::too_many_arguments)]
fn draw_until(
    cfg: &GenerateConfig,
    batch: &Batch,
    stream: u64,
    dist: &SceneDist,
    base: &SceneDist,
    want: usize,
    widen: bool,
    accept: impl Fn(&WorldPlans, &RolloutResult) -> Option<f64> + Sync,
    path_type: PathType,
    rollouts: &mut u64,
) -> Vec<HelperPath> {
    let mut out = Vec::with_capacity(want);
    let rounds = cfg.helpers.max_draws.div_ceil(CHUNK);
    for round in 0..rounds {
        if out.len() >= want {
            break;
        }
        let d = if widen {
            let r = round as f64;
            dist.widened(base, 1.0 + 0.25 * r, (0.1 * r).min(1.0))
        } else {
            dist.clone()
        };
        let found: Vec<Option<HelperPath>> = (0..CHUNK)
            .into_par_iter()
            .map(|i| {
                let mut rng = rng_for(batch.seed, batch.id, stream, round as u64, i as u64);
                let mut plans = WorldPlans::default();
                d.sample(&mut rng, &mut plans);
                let result = simulate(cfg, batch, &plans);
                accept(&plans, &result).map(|distance| HelperPath {
                    path_type,
                    plans,
                    result,
                    distance,
                })
            })
            .collect();
        *rollouts += CHUNK as u64;
        out.extend(found.into_iter().flatten().take(want - out.len()));
    }
    out
}

/// Variant vanilla, variant perturbed and rudimentary paths of a batch, in that order, and the
/// rollouts spent.
pub fn helper_paths(
    cfg: &GenerateConfig,
    batch: &Batch,
    core: &PairSample,
    final_dist: &PairDist,
) -> (Vec<HelperPath>, u64) {
    let h = &cfg.helpers;
    let (scale, min_d, min_t) = (
        cfg.cost.accel_scale,
        h.variant_min_distance,
        cfg.cost.min_collision_t,
    );
    let mut rollouts = 0;
    let mut paths = draw_until(
        cfg,
        batch,
        2,
        &final_dist.vanilla,
        &batch.initial,
        h.variant_vanilla,
        true,
        |p, r| {
            let d = world_distance(p, &core.vanilla, scale);
            (is_clean(r) && d >= min_d).then_some(d)
        },
        PathType::VariantVanilla,
        &mut rollouts,
    );
    paths.extend(draw_until(
        cfg,
        batch,
        3,
        &final_dist.perturbed,
        &batch.initial,
        h.variant_perturbed,
        true,
        |p, r| {
            let d = world_distance(p, &core.perturbed, scale);
            (is_ego_collision(r, min_t) && d >= min_d).then_some(d)
        },
        PathType::VariantPerturbed,
        &mut rollouts,
    ));
    paths.extend(draw_until(
        cfg,
        batch,
        4,
        &batch.initial,
        &batch.initial,
        h.rudimentary,
        false,
        |p, r| is_clean(r).then(|| world_distance(p, &core.vanilla, scale)),
        PathType::Rudimentary,
        &mut rollouts,
    ));
    (paths, rollouts)
}
