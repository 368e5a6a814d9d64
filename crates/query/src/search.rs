//! Counterfactual (b), a kinematic estimate: the smallest change to an actor's recorded motion
//! that avoids the collision — the paper's vanilla/perturbed idea turned around (the recording is
//! the perturbed path; the search looks for the nearest vanilla one).
//!
//! A small seeded cross-entropy search per family of changes (lane-change timing, lateral
//! offset, speed, longitudinal position, and all four combined). The distribution is the
//! generator's [`HybridDist`] with one Gaussian "step" per perturbation dimension and a single
//! lateral cell (so only its Gaussian part is used): the same sampling, elite mean/variance
//! update with a σ floor, and smoothing α. Cost = size + penalty, size = Σ |pᵢ| / scaleᵢ,
//! penalty = 10 + 10 (clearance − separation) when the smallest gap to any actor is below
//! [`CLEARANCE_M`]. The best avoiding change is then shrunk towards zero by bisection.

use super::kin::OwnedTrack;
use super::perturb::{PerturbScene, Perturbation};
use mlcp_ce::dist::{Floors, HybridDist};
use mlcp_ce::search::rng_for;
use mlcp_sim::ActorPlan;
use rayon::prelude::*;
use serde::Serialize;

/// A change avoids the collision when every gap stays at least this (m).
pub const CLEARANCE_M: f64 = 0.2;
/// What one unit of "size" is in each dimension: 1 s of delay, 0.5 m across, 2 m/s, 5 m along.
pub const SCALES: [f64; 4] = [1.0, 0.5, 2.0, 5.0];
/// Largest change considered in each dimension.
pub const BOUNDS: [f64; 4] = [3.0, 3.5, 10.0, 30.0];
const SAMPLES: usize = 32;
/// The search needs exact gaps only near the clearance (m).
const SEARCH_EXACT_WITHIN_M: f64 = 1.0;
const ELITES: usize = 4;
const MAX_ITERATIONS: usize = 15;
const ALPHA: f64 = 0.8;
const SIGMA_FLOOR: f64 = 0.01;
const SHRINK_STEPS: usize = 12;
/// A family stops when its best avoiding change has not shrunk by 1 % for this many iterations.
const PATIENCE: usize = 4;

/// The families of changes searched, with the dimensions each may use.
pub const FAMILIES: [(&str, &[usize]); 5] = [
    ("lane-change timing", &[0]),
    ("lateral offset", &[1]),
    ("speed", &[2]),
    ("longitudinal position", &[3]),
    ("combined", &[0, 1, 2, 3]),
];

/// The smallest avoiding change one family found.
#[derive(Clone, Debug, Serialize)]
pub struct FoundChange {
    pub perturbation: Perturbation,
    /// Σ |pᵢ| / scaleᵢ.
    pub size: f64,
    /// Smallest gap then (m), when, to whom.
    pub min_gap_m: f64,
    pub min_gap_t: f64,
    pub min_gap_with: u64,
    /// Readable: "starting its lane change 0.80 s later".
    pub description: String,
}

/// One family's search.
#[derive(Clone, Debug, Serialize)]
pub struct FamilyResult {
    pub family: String,
    pub found: Option<FoundChange>,
    pub iterations: usize,
    pub rollouts: usize,
}

/// The counterfactual: the actor changed, and every family's answer.
#[derive(Clone, Debug, Serialize)]
pub struct PerturbationCounterfactual {
    pub actor_id: u64,
    /// Why this actor (at fault by rule …, or the collision partner when fault is unclear).
    pub why: String,
    pub seed: u64,
    pub clearance_m: f64,
    pub horizon_end_t: f64,
    /// The recorded motion's smallest separation (m, negative = overlap).
    pub recorded_separation_m: f64,
    pub families: Vec<FamilyResult>,
    /// The family whose answer is smallest.
    pub smallest: Option<String>,
    pub rollouts: usize,
}

fn size(p: &[f64; 4]) -> f64 {
    p.iter().zip(SCALES).map(|(v, s)| v.abs() / s).sum()
}

fn to_vector(z: &[f64], dims: &[usize]) -> [f64; 4] {
    let mut v = [0.0; 4];
    for (&d, &zi) in dims.iter().zip(z) {
        v[d] = (zi * SCALES[d]).clamp(-BOUNDS[d], BOUNDS[d]);
    }
    v
}

/// Cost of a change and its clearance.
fn cost(
    scene: &PerturbScene,
    v: [f64; 4],
    buf: &mut OwnedTrack,
) -> (f64, super::perturb::Clearance) {
    let c = scene.clearance_within(&Perturbation::from_array(v), buf, SEARCH_EXACT_WITHIN_M);
    let short = CLEARANCE_M - c.separation_m;
    let penalty = if short > 0.0 {
        10.0 + 10.0 * short
    } else {
        0.0
    };
    (size(&v) + penalty, c)
}

/// One family's CE search; the best avoiding change, shrunk.
pub fn search_family(
    scene: &PerturbScene,
    family: usize,
    dims: &[usize],
    seed: u64,
) -> FamilyResult {
    let k = dims.len();
    let mut dist = HybridDist {
        steps: k,
        cells: 1,
        n_cells: 1,
        start_cell: 0,
        probs: vec![1.0; k],
        mu: vec![0.0; k],
        sigma: vec![1.0; k],
    };
    let floors = Floors {
        prob: 0.0,
        sigma: SIGMA_FLOOR,
    };
    let mut best: Option<(f64, [f64; 4])> = None;
    let (mut iterations, mut rollouts) = (0, 0);
    let (mut last_best, mut stale): (Option<f64>, usize) = (None, 0);
    for it in 0..MAX_ITERATIONS {
        iterations = it + 1;
        let scored: Vec<(f64, bool, ActorPlan)> = (0..SAMPLES)
            .into_par_iter()
            .map_init(
                || scene.buffer(),
                |buf, i| {
                    let mut rng = rng_for(seed, family as u64, 1, it as u64, i as u64);
                    let mut plan = ActorPlan::default();
                    dist.sample(&mut rng, &mut plan);
                    let v = to_vector(&plan.accel, dims);
                    let (c, cl) = cost(scene, v, buf);
                    (c, cl.separation_m >= CLEARANCE_M, plan)
                },
            )
            .collect();
        rollouts += scored.len();
        for (c, ok, plan) in &scored {
            let v = to_vector(&plan.accel, dims);
            if *ok && best.is_none_or(|(b, _)| *c < b) {
                best = Some((*c, v));
            }
        }
        let mut order: Vec<usize> = (0..scored.len()).collect();
        order.sort_by(|&a, &b| scored[a].0.total_cmp(&scored[b].0));
        let elites = order[..ELITES].iter().map(|&i| (&scored[i].2, 1.0));
        if let Some(new) = dist.fit(elites, floors) {
            dist.smooth_towards(&new, ALPHA);
        }
        let now = best.map(|b| b.0);
        match (now, last_best) {
            (Some(b), Some(l)) if b > l * 0.99 => stale += 1,
            _ => stale = 0,
        }
        if now.is_some() {
            last_best = now;
        }
        if stale >= PATIENCE || dist.sigma.iter().all(|&s| s <= 2.0 * SIGMA_FLOOR) {
            break;
        }
    }
    let mut buf = scene.buffer();
    let found = best.map(|(_, v)| {
        let (v, shrink_rollouts) = shrink(scene, v, &mut buf);
        rollouts += shrink_rollouts;
        let p = Perturbation::from_array(v);
        let c = scene.clearance(&p, &mut buf);
        FoundChange {
            perturbation: p,
            size: size(&v),
            min_gap_m: c.separation_m.max(0.0),
            min_gap_t: c.t,
            min_gap_with: c.with,
            description: describe(&p, scene.t0),
        }
    });
    FamilyResult {
        family: FAMILIES[family].0.to_string(),
        found,
        iterations,
        rollouts,
    }
}

/// The smallest `λ ∈ (0, 1]` with `λ v` still avoiding (bisection; avoidance assumed monotone
/// along the ray), and the rollouts it took.
fn shrink(scene: &PerturbScene, v: [f64; 4], buf: &mut OwnedTrack) -> ([f64; 4], usize) {
    let ok = |k: f64, buf: &mut OwnedTrack| {
        scene
            .clearance_within(
                &Perturbation::from_array(v).scaled(k),
                buf,
                SEARCH_EXACT_WITHIN_M,
            )
            .separation_m
            >= CLEARANCE_M
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..SHRINK_STEPS {
        let mid = 0.5 * (lo + hi);
        if ok(mid, buf) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (v.map(|x| x * hi), SHRINK_STEPS)
}

/// "starting its lane change 0.80 s later and keeping 0.40 m further right".
pub fn describe(p: &Perturbation, t0: f64) -> String {
    let mut parts = Vec::new();
    let v = p.to_array();
    let big = |i: usize| v[i].abs() >= 0.02 * SCALES[i];
    if big(0) {
        let when = if p.delay_s > 0.0 { "later" } else { "earlier" };
        parts.push(format!(
            "starting its lateral move (lane change) {:.2} s {when}",
            p.delay_s.abs()
        ));
    }
    if big(1) {
        let side = if p.lateral_m > 0.0 { "left" } else { "right" };
        parts.push(format!("keeping {:.2} m further {side}", p.lateral_m.abs()));
    }
    if big(2) {
        let how = if p.speed_mps > 0.0 {
            "faster"
        } else {
            "slower"
        };
        parts.push(format!(
            "driving {:.2} m/s {how} from {t0:.2} s",
            p.speed_mps.abs()
        ));
    }
    if big(3) {
        let how = if p.offset_m > 0.0 { "ahead" } else { "back" };
        parts.push(format!("being {:.2} m further {how}", p.offset_m.abs()));
    }
    if parts.is_empty() {
        "no change".into()
    } else {
        parts.join(" and ")
    }
}

/// Every family's search (in parallel) and the summary.
pub fn perturbation_counterfactual(
    scene: &PerturbScene,
    why: String,
    seed: u64,
) -> PerturbationCounterfactual {
    let mut buf = scene.buffer();
    let recorded = scene.clearance(&Perturbation::default(), &mut buf);
    let families: Vec<FamilyResult> = FAMILIES
        .par_iter()
        .enumerate()
        .map(|(i, (_, dims))| search_family(scene, i, dims, seed))
        .collect();
    let smallest = families
        .iter()
        .filter_map(|f| f.found.as_ref().map(|x| (x.size, &f.family)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, f)| f.clone());
    PerturbationCounterfactual {
        actor_id: scene.actor_id,
        why,
        seed,
        clearance_m: CLEARANCE_M,
        horizon_end_t: scene.t1,
        recorded_separation_m: recorded.separation_m,
        rollouts: families.iter().map(|f| f.rollouts).sum(),
        families,
        smallest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_scan::collision::first_contact;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn ce_finds_a_change_that_avoids_a_simple_cut_in() {
        // The other, 8 m ahead and 2 m/s slower in the left lane, cuts in over 2 s from 1 s:
        // it side-swipes the ego. A later lane change, a faster other or one further ahead
        // would avoid it; staying left (lateral offset) too.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 8.0, 3.5, 23.0).lane_change(1.0, 2.0, -3.5),
            ],
            0.05,
            6.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = first_contact(&e, &o, 0.05).expect("scripted contact");
        let road = mlcp_features::road::RoadFrame::straight(0.0, 0.0, 0.0, 3.5);
        let scene = PerturbScene::new((o, tc), &road, (1.0, 0.0), (0.0, tc + 3.0), &[(e, tc)]);
        let r = perturbation_counterfactual(&scene, "test".into(), 7);
        assert!(r.recorded_separation_m <= 0.0);
        let lateral = r.families[1]
            .found
            .as_ref()
            .expect("a lateral offset avoids");
        assert!(lateral.perturbation.lateral_m > 0.0, "{lateral:?}");
        assert!(lateral.min_gap_m >= CLEARANCE_M - 1e-9);
        let combined = r.families[4].found.as_ref().expect("combined");
        let smallest = r
            .families
            .iter()
            .filter_map(|f| f.found.as_ref().map(|x| x.size))
            .fold(f64::INFINITY, f64::min);
        assert!(r.smallest.is_some() && smallest <= combined.size + 1e-9);
        // The answer is near-minimal: 10 % smaller no longer avoids.
        let mut buf = OwnedTrack::new(1, mlcp_frame::Role::Other);
        let c = scene.clearance(&lateral.perturbation.scaled(0.9), &mut buf);
        assert!(c.separation_m < CLEARANCE_M, "{c:?}");
        // Same seed, same answer.
        let again = perturbation_counterfactual(&scene, "test".into(), 7);
        assert_eq!(
            again.families[4].found.as_ref().map(|f| f.perturbation),
            Some(combined.perturbation)
        );
    }
}
