//! The HybridPair weighted cost S = a1 C + a2 G + a3 D_vp + a4 V + R of a vanilla/perturbed
//! pair, and the per-path checks the helper paths use.
//!
//! The four soft terms are normalised to [0, 1]. R is `-(a1 + a2 + a3 + a4)` when every rigid
//! constraint holds, so that S < 0 exactly then (the paper's stopping signal gamma_t < 0), and
//! `rigid_penalty` per violated constraint plus a shaping term otherwise (see the deviations in
//! [`crate`]).

use super::config::CostParams;
use super::dist::WorldPlans;
use mlcp_sim::{ActorPlan, RolloutResult, ADVERSARY};
use serde::{Deserialize, Serialize};

/// Where the actors start on the grid, and which way is towards the ego.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridStart {
    pub adversary_cell: usize,
    pub independent_cell: usize,
    pub ego_cell: usize,
    /// Adversary start speed and independent adversary start speed, m/s.
    pub adversary_v: f64,
    pub independent_v: f64,
    /// Decision step length, s.
    pub decision_dt: f64,
}

impl GridStart {
    /// +1 when the ego's cell index is above the adversary's, else -1.
    pub fn toward_ego(&self) -> f64 {
        if self.ego_cell > self.adversary_cell {
            1.0
        } else {
            -1.0
        }
    }
}

/// The terms of one pair's cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    pub c: f64,
    pub g: f64,
    pub d: f64,
    pub v: f64,
    pub r: f64,
    pub total: f64,
    /// Number of violated rigid constraints.
    pub violations: u32,
    /// The unnormalised vanilla/perturbed distance.
    pub distance: f64,
}

/// Lateral cells travelled by a path from its start cell (its length on the grid).
pub fn path_length(plan: &ActorPlan, start_cell: usize) -> f64 {
    let mut prev = start_cell as i64;
    let mut len = 0;
    for &c in &plan.cells {
        len += (c as i64 - prev).abs();
        prev = c as i64;
    }
    len as f64
}

/// Distance between two paths: mean cell difference plus mean acceleration difference in units
/// of `accel_scale`, per decision step.
pub fn plan_distance(a: &ActorPlan, b: &ActorPlan, accel_scale: f64) -> f64 {
    let n = a.len().min(b.len()).max(1);
    let mut d = 0.0;
    for k in 0..a.len().min(b.len()) {
        d += (a.cells[k] as f64 - b.cells[k] as f64).abs()
            + (a.accel[k] - b.accel[k]).abs() / accel_scale;
    }
    d / n as f64
}

/// Distance between two worlds: the mean of the adversary's and independent adversary's path
/// distances.
pub fn world_distance(a: &WorldPlans, b: &WorldPlans, accel_scale: f64) -> f64 {
    0.5 * (plan_distance(&a.adversary, &b.adversary, accel_scale)
        + plan_distance(&a.independent, &b.independent, accel_scale))
}

/// Fraction-of-steps measure of planned speeds below `min_speed` (the Gaussian cost of one path).
fn low_speed(plan: &ActorPlan, v0: f64, dt: f64, min_speed: f64) -> f64 {
    let mut v = v0;
    let mut s = 0.0;
    for &a in &plan.accel {
        v += a * dt;
        s += ((min_speed - v) / min_speed).clamp(0.0, 1.0);
    }
    s / plan.accel.len().max(1) as f64
}

/// The scalar summaries chi_location (mean lateral offset towards the ego, cells) and
/// chi_acceleration (mean acceleration, m/s²) of an adversary path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub location: f64,
    pub accel: f64,
}

pub fn summarize(plan: &ActorPlan, g: &GridStart) -> Summary {
    let n = plan.len().max(1) as f64;
    let loc = plan
        .cells
        .iter()
        .map(|&c| (c as f64 - g.adversary_cell as f64) * g.toward_ego())
        .sum::<f64>();
    Summary {
        location: loc / n,
        accel: plan.accel.iter().sum::<f64>() / n,
    }
}

/// Summaries of the pairs found so far, for the variance term.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Archive {
    pub vanilla: Vec<Summary>,
    pub perturbed: Vec<Summary>,
}

fn mean_sd(xs: impl Iterator<Item = f64> + Clone, floor: f64) -> (f64, f64) {
    let n = xs.clone().count() as f64;
    let m = xs.clone().sum::<f64>() / n;
    let v = xs.map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, v.sqrt().max(floor))
}

/// 0 at mu +- 2 sigma, growing linearly (in units of 2 sigma) away from the nearer one, capped at 1.
fn two_sigma_closeness(x: f64, m: f64, sd: f64) -> f64 {
    let d = (x - (m + 2.0 * sd)).abs().min((x - (m - 2.0 * sd)).abs());
    (d / (2.0 * sd)).min(1.0)
}

impl Archive {
    pub fn push(&mut self, vanilla: Summary, perturbed: Summary) {
        self.vanilla.push(vanilla);
        self.perturbed.push(perturbed);
    }

    pub fn len(&self) -> usize {
        self.vanilla.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vanilla.is_empty()
    }

    /// The variance term V in [0, 1]: how far the candidate's four summaries are from
    /// mu +- 2 sigma of the archive (0 with fewer than two archived pairs).
    pub fn term(&self, vanilla: Summary, perturbed: Summary) -> f64 {
        if self.len() < 2 {
            return 0.0;
        }
        let mut t = 0.0;
        for (set, s) in [(&self.vanilla, vanilla), (&self.perturbed, perturbed)] {
            let (ml, sl) = mean_sd(set.iter().map(|x| x.location), 0.1);
            let (ma, sa) = mean_sd(set.iter().map(|x| x.accel), 0.05);
            t += two_sigma_closeness(s.location, ml, sl) + two_sigma_closeness(s.accel, ma, sa);
        }
        t / 4.0
    }
}

/// A world with no collision and no actor off the road (a valid label-0 path).
pub fn is_clean(r: &RolloutResult) -> bool {
    r.collision.is_none() && r.off_road.is_none()
}

/// A world whose first contact is the adversary hitting the ego at or after `min_t`, with
/// nobody off the road before (a valid label-1 path).
pub fn is_ego_collision(r: &RolloutResult, min_t: f64) -> bool {
    r.collision
        .is_some_and(|c| c.is_ego_with(ADVERSARY) && c.t >= min_t)
        && r.off_road
            .is_none_or(|(_, t)| r.collision.is_some_and(|c| t >= c.t))
}

/// The cost of a vanilla/perturbed pair given both rollouts.
pub fn pair_cost(
    p: &CostParams,
    g: &GridStart,
    vanilla: &WorldPlans,
    perturbed: &WorldPlans,
    rv: &RolloutResult,
    rp: &RolloutResult,
    archive: &Archive,
) -> Cost {
    let k = vanilla.adversary.len().max(1) as f64;
    let c = ((path_length(&vanilla.adversary, g.adversary_cell)
        + path_length(&perturbed.adversary, g.adversary_cell)
        + path_length(&vanilla.independent, g.independent_cell)
        + path_length(&perturbed.independent, g.independent_cell))
        / (4.0 * k))
        .min(1.0);
    let gs = |w: &WorldPlans| {
        low_speed(&w.adversary, g.adversary_v, g.decision_dt, p.min_speed)
            + low_speed(&w.independent, g.independent_v, g.decision_dt, p.min_speed)
    };
    let gterm = (0.25 * (gs(vanilla) + gs(perturbed))).min(1.0);
    let distance = world_distance(vanilla, perturbed, p.accel_scale);
    let d = (distance / p.max_distance).min(1.0);
    let v = archive.term(
        summarize(&vanilla.adversary, g),
        summarize(&perturbed.adversary, g),
    );
    let mut violations = 0;
    let mut shaping = 0.0;
    if !is_clean(rv) {
        violations += 1;
    }
    if !is_ego_collision(rp, p.min_collision_t) {
        violations += 1;
        shaping += p.gap_shaping * rp.min_proximity.min(50.0);
        if let Some(c) = rp.collision {
            if c.is_ego_with(ADVERSARY) {
                // Hit the ego, but too early: reward later contact.
                shaping += p.gap_shaping * (p.min_collision_t - c.t).max(0.0);
            } else {
                violations += 1;
            }
        }
    }
    if distance > p.max_distance {
        violations += 1;
        shaping += p.distance_shaping * (distance - p.max_distance);
    }
    let weighted = p.a1 * c + p.a2 * gterm + p.a3 * d + p.a4 * v;
    let r = if violations == 0 {
        -(p.a1 + p.a2 + p.a3 + p.a4)
    } else {
        p.rigid_penalty * violations as f64 + shaping
    };
    Cost {
        c,
        g: gterm,
        d,
        v,
        r,
        total: weighted + r,
        violations,
        distance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(cells: &[usize], a: f64) -> ActorPlan {
        ActorPlan {
            cells: cells.to_vec(),
            accel: vec![a; cells.len()],
        }
    }

    #[test]
    fn lengths_distances_and_summaries() {
        assert_eq!(path_length(&plan(&[2, 3, 4, 4], 0.0), 2), 2.0);
        assert_eq!(path_length(&plan(&[3, 2, 3], 0.0), 2), 3.0);
        let d = plan_distance(&plan(&[2, 2], 0.0), &plan(&[2, 4], 1.0), 1.0);
        assert!((d - 2.0).abs() < 1e-12);
        let g = GridStart {
            adversary_cell: 6,
            independent_cell: 8,
            ego_cell: 4,
            adversary_v: 25.0,
            independent_v: 25.0,
            decision_dt: 1.0,
        };
        let s = summarize(&plan(&[6, 5, 4, 4], 0.5), &g);
        assert!((s.location - 1.25).abs() < 1e-12 && (s.accel - 0.5).abs() < 1e-12);
    }

    #[test]
    fn variance_term_prefers_two_sigma_away() {
        let mut a = Archive::default();
        for x in [0.0, 1.0, 2.0] {
            let s = Summary {
                location: x,
                accel: x,
            };
            a.push(s, s);
        }
        let at_mean = Summary {
            location: 1.0,
            accel: 1.0,
        };
        let at_2sd = Summary {
            location: 3.0,
            accel: 3.0,
        };
        assert!(a.term(at_2sd, at_2sd) < 1e-12);
        assert!(a.term(at_mean, at_mean) > 0.9);
        assert_eq!(Archive::default().term(at_mean, at_mean), 0.0);
    }
}
