//! One HybridPair CE batch (Algorithm 3): draw N vanilla/perturbed pairs from the pair of hybrid
//! distributions, score them, keep the lowest rho-quantile as the elite set, refit and smooth
//! (alpha), until gamma_t < 0; the batch yields its best pair.

use super::config::{GenerateConfig, Sides};
use super::cost::{pair_cost, Archive, Cost, GridStart};
use super::dist::{Floors, HybridDist, PairDist, SceneDist, WorldPlans};
use mlcp_sim::{rollout, RolloutResult, Scene, SimConfig, Start};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which adjacent lane the adversary starts in, seen from the ego.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn as_str(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// One batch's fixed setting: the initial scene and the initial distributions u.
#[derive(Clone, Debug)]
pub struct Batch {
    pub id: u64,
    pub seed: u64,
    pub scene: Scene,
    pub side: Side,
    pub grid: GridStart,
    pub initial: SceneDist,
    /// The batch's world: `[sim]` with, when `scene.wide`, its own lane width and the actors'
    /// sizes and lane-change speeds drawn from `[behaviour]`.
    pub sim: SimConfig,
}

/// A seeded RNG for one (seed, batch, stream, iteration, sample) tuple, independent of thread
/// scheduling.
pub fn rng_for(seed: u64, batch: u64, stream: u64, iter: u64, i: u64) -> StdRng {
    let mut h = seed ^ 0x243F_6A88_85A3_08D3;
    for x in [batch, stream, iter, i] {
        h = (h ^ x).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 31;
    }
    StdRng::seed_from_u64(h)
}

/// Builds the scene and initial distributions of batch `id`.
pub fn draw_batch(cfg: &GenerateConfig, id: u64) -> Batch {
    let mut rng = rng_for(cfg.seed, id, 0, 0, 0);
    let s = &cfg.scene;
    let side = match s.sides {
        Sides::Left => Side::Left,
        Sides::Right => Side::Right,
        Sides::Both if id % 2 == 0 => Side::Right,
        Sides::Both => Side::Left,
    };
    let pick = |rng: &mut StdRng, r: [f64; 2]| {
        if r[1] > r[0] {
            rng.gen_range(r[0]..r[1])
        } else {
            r[0]
        }
    };
    let ego_v = pick(&mut rng, s.ego_speed);
    let adv_dx = pick(&mut rng, s.adversary_dx);
    let adv_dv = pick(&mut rng, s.adversary_dv);
    let ind_dx = pick(&mut rng, s.independent_dx);
    let sim = batch_sim(cfg, &mut rng);
    encounter_batch(cfg, sim, id, side, ego_v, adv_dx, adv_dv, ind_dx)
}

/// The world of one batch: `[sim]`, widened by `[behaviour]` when `scene.wide` (lane width,
/// actor sizes, lane-change lateral speeds).
fn batch_sim(cfg: &GenerateConfig, rng: &mut StdRng) -> SimConfig {
    let mut sim = cfg.sim;
    if cfg.scene.wide {
        sim.road.lane_width = mlcp_sim::space::pick(rng, cfg.behaviour.lane_width);
        sim.actors = cfg.behaviour.actors(rng);
        // Lane changes keep the shared controller: with per-actor lateral speeds the search
        // stalled on its rigid constraints (γ ≈ 1030 after 15 iterations in 4 of 4 batches);
        // the scripted families cover the lateral speeds.
        sim.actors.iter_mut().for_each(|a| a.lat_speed = None);
    }
    sim
}

/// The batch of one encounter: the ego at x = 0 in its lane at `ego_v`, the adversary `adv_dx`
/// ahead in the adjacent lane on `side` at `ego_v + adv_dv`, the independent adversary one lane
/// further out (or, with no outer lane, in the adversary's lane further ahead) `ind_dx` from the
/// adversary at the adversary's speed; plus the grid start and the initial distributions.
#[allow(clippy::too_many_arguments)]
pub fn encounter_batch(
    cfg: &GenerateConfig,
    sim: SimConfig,
    id: u64,
    side: Side,
    ego_v: f64,
    adv_dx: f64,
    adv_dv: f64,
    ind_dx: f64,
) -> Batch {
    let road = sim.road;
    let ego_lane = cfg.scene.ego_lane;
    let (adv_lane, outer) = match side {
        Side::Left => (ego_lane + 1, (ego_lane + 2).min(road.lanes - 1)),
        Side::Right => (ego_lane - 1, ego_lane.saturating_sub(2)),
    };
    let adv_v = ego_v + adv_dv;
    let ind_x = if outer == adv_lane {
        adv_dx + sim.params(1).length + sim.params(2).length + ind_dx.abs()
    } else {
        adv_dx + ind_dx
    };
    let scene = Scene {
        ego: Start {
            x: 0.0,
            y: road.lane_y(ego_lane),
            v: ego_v,
        },
        adversary: Start {
            x: adv_dx,
            y: road.lane_y(adv_lane),
            v: adv_v,
        },
        independent: Start {
            x: ind_x,
            y: road.lane_y(outer),
            v: adv_v,
        },
    };
    let grid = GridStart {
        adversary_cell: 2 * adv_lane,
        independent_cell: 2 * outer,
        ego_cell: 2 * ego_lane,
        adversary_v: adv_v,
        independent_v: adv_v,
        decision_dt: cfg.sim.decision_dt,
    };
    Batch {
        id,
        seed: cfg.seed,
        scene,
        side,
        grid,
        initial: initial_dist(cfg, &grid),
        sim,
    }
}

/// The naturalistic initial distribution u of both actors for a grid start.
pub fn initial_dist(cfg: &GenerateConfig, g: &GridStart) -> SceneDist {
    let (k, m, i) = (
        cfg.sim.decision_steps(),
        cfg.sim.road.lateral_cells(),
        &cfg.initial,
    );
    let d = |cell| {
        HybridDist::initial(
            k,
            m,
            cell,
            (i.drift_prob, i.lane_change_prob),
            i.accel_mean,
            i.accel_sigma,
        )
    };
    SceneDist {
        adversary: d(g.adversary_cell),
        independent: d(g.independent_cell),
    }
}

/// One scored vanilla/perturbed pair.
#[derive(Clone, Debug)]
pub struct PairSample {
    pub vanilla: WorldPlans,
    pub perturbed: WorldPlans,
    pub rv: RolloutResult,
    pub rp: RolloutResult,
    pub cost: Cost,
}

/// Draws and scores the `i`-th pair of an iteration.
pub fn sample_pair(
    cfg: &GenerateConfig,
    batch: &Batch,
    dist: &PairDist,
    archive: &Archive,
    rng: &mut StdRng,
) -> PairSample {
    let mut vanilla = WorldPlans::default();
    let mut perturbed = WorldPlans::default();
    dist.vanilla.sample(rng, &mut vanilla);
    dist.perturbed.sample(rng, &mut perturbed);
    let rv = simulate(cfg, batch, &vanilla);
    let rp = simulate(cfg, batch, &perturbed);
    let cost = pair_cost(
        &cfg.cost,
        &batch.grid,
        &vanilla,
        &perturbed,
        &rv,
        &rp,
        archive,
    );
    PairSample {
        vanilla,
        perturbed,
        rv,
        rp,
        cost,
    }
}

/// One rollout of a world of the batch.
/// (`_cfg` is kept so that callers need not know where the world lives.)
pub fn simulate(_cfg: &GenerateConfig, batch: &Batch, w: &WorldPlans) -> RolloutResult {
    rollout(&batch.sim, &batch.scene, &w.adversary, &w.independent, None)
}

/// What a batch's search produced.
#[derive(Clone, Debug)]
pub struct SearchOutcome {
    /// The core pair (None when gamma_t never dropped below 0).
    pub pair: Option<PairSample>,
    /// gamma_t per iteration.
    pub gammas: Vec<f64>,
    pub iterations: usize,
    /// Rollouts simulated (two per pair sample).
    pub rollouts: u64,
    /// The distributions after the last update.
    pub final_dist: PairDist,
}

/// Runs Algorithm 3 for one batch; `on_iteration(t, gamma_t)` is called after each iteration.
pub fn search_pair(
    cfg: &GenerateConfig,
    batch: &Batch,
    archive: &Archive,
    mut on_iteration: impl FnMut(usize, f64),
) -> SearchOutcome {
    let ce = &cfg.ce;
    let floors = Floors {
        prob: ce.prob_floor,
        sigma: ce.sigma_floor,
    };
    let mut dist = PairDist {
        vanilla: batch.initial.clone(),
        perturbed: batch.initial.clone(),
    };
    let n_elite = ((ce.rho * ce.samples as f64).ceil() as usize).clamp(1, ce.samples);
    let mut gammas = Vec::new();
    let mut rollouts = 0;
    let (mut best, mut best_t) = (f64::INFINITY, 0);
    for t in 1..=ce.max_iterations {
        let mut samples: Vec<PairSample> = (0..ce.samples)
            .into_par_iter()
            .map(|i| {
                let mut rng = rng_for(batch.seed, batch.id, 1, t as u64, i as u64);
                sample_pair(cfg, batch, &dist, archive, &mut rng)
            })
            .collect();
        rollouts += 2 * ce.samples as u64;
        samples.sort_by(|a, b| a.cost.total.total_cmp(&b.cost.total));
        let gamma = samples[n_elite - 1].cost.total;
        gammas.push(gamma);
        on_iteration(t, gamma);
        if gamma < best - 0.5 {
            (best, best_t) = (gamma, t);
        }
        let elite = &samples[..n_elite];
        let fit_v = dist
            .vanilla
            .fit(elite.iter().map(|s| (&s.vanilla, 1.0)), floors);
        let fit_p = dist
            .perturbed
            .fit(elite.iter().map(|s| (&s.perturbed, 1.0)), floors);
        if let (Some(v), Some(p)) = (fit_v, fit_p) {
            dist.vanilla.smooth_towards(&v, ce.alpha);
            dist.perturbed.smooth_towards(&p, ce.alpha);
        }
        if gamma < 0.0 {
            let best = samples.swap_remove(0);
            return SearchOutcome {
                pair: Some(best),
                gammas,
                iterations: t,
                rollouts,
                final_dist: dist,
            };
        }
        if ce.stall_iterations > 0 && t - best_t >= ce.stall_iterations {
            break;
        }
    }
    SearchOutcome {
        pair: None,
        iterations: gammas.len(),
        gammas,
        rollouts,
        final_dist: dist,
    }
}
