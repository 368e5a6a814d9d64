//! The hybrid distribution of the paper: per decision step a categorical distribution over the
//! next lateral grid cell and a Gaussian over the longitudinal acceleration, for one actor;
//! sampling, log-density and the cross-entropy parameter update (elite frequencies, elite
//! mean/variance, optional likelihood-ratio weights, smoothing).
//!
//! The categorical of step `k` is over the cell *moves* `-max_move..=max_move` from the previous
//! step's cell (the start cell for `k = 0`), clamped to the road: that is a categorical over the
//! reachable grid cells, and it lets a naturalistic distribution hold a lane and occasionally
//! change lanes (a lane change is one move of two cells, held afterwards).

use mlcp_sim::ActorPlan;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Hybrid distribution of one actor's path over `steps` decision steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HybridDist {
    pub steps: usize,
    /// Number of move categories (`2 * max_move + 1`).
    pub cells: usize,
    /// Lateral cells of the road (moves are clamped to `0..n_cells`).
    pub n_cells: usize,
    /// The cell the actor starts in.
    pub start_cell: usize,
    /// Row-major `steps x cells` move probabilities (each row sums to 1; column `max_move` is
    /// "stay").
    pub probs: Vec<f64>,
    /// Per-step acceleration mean, m/s².
    pub mu: Vec<f64>,
    /// Per-step acceleration standard deviation, m/s².
    pub sigma: Vec<f64>,
}

/// Floors that keep a fitted distribution proper (and its support full, for likelihood ratios).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floors {
    pub prob: f64,
    pub sigma: f64,
}

impl HybridDist {
    /// The naturalistic initial distribution: at every step a move of one cell (drifting onto a
    /// lane line) with probability `drift` each way, of two cells (a lane change) with `change`
    /// each way, else stay; accelerations N(`mu`, `sigma`²). Needs `2 * (drift + change) < 1`.
    pub fn initial(
        steps: usize,
        n_cells: usize,
        start_cell: usize,
        (drift, change): (f64, f64),
        mu: f64,
        sigma: f64,
    ) -> Self {
        let row = [change, drift, 1.0 - 2.0 * (drift + change), drift, change];
        let probs = (0..steps).flat_map(|_| row).collect();
        HybridDist {
            steps,
            cells: row.len(),
            n_cells,
            start_cell,
            probs,
            mu: vec![mu; steps],
            sigma: vec![sigma; steps],
        }
    }

    /// The probabilities of step `k`.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.probs[k * self.cells..(k + 1) * self.cells]
    }

    fn max_move(&self) -> i64 {
        (self.cells / 2) as i64
    }

    /// The cell reached from `prev` by move category `m`.
    #[inline]
    fn apply(&self, prev: usize, m: usize) -> usize {
        (prev as i64 + m as i64 - self.max_move()).clamp(0, self.n_cells as i64 - 1) as usize
    }

    /// Probability of going from `prev` to `cell` at step `k` (summing the moves that clamp to it).
    fn cell_prob(&self, k: usize, prev: usize, cell: usize) -> f64 {
        let row = self.row(k);
        (0..self.cells)
            .filter(|&m| self.apply(prev, m) == cell)
            .map(|m| row[m])
            .sum()
    }

    /// The move category that took `prev` to `cell` (clamped into range).
    fn move_of(&self, prev: usize, cell: usize) -> usize {
        (cell as i64 - prev as i64 + self.max_move()).clamp(0, self.cells as i64 - 1) as usize
    }

    /// Draws a path into `plan` (resized to `steps`).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, plan: &mut ActorPlan) {
        plan.cells.resize(self.steps, 0);
        plan.accel.resize(self.steps, 0.0);
        let mut prev = self.start_cell;
        for k in 0..self.steps {
            let u: f64 = rng.gen();
            let row = self.row(k);
            let mut acc = 0.0;
            let mut pick = self.cells - 1;
            for (j, p) in row.iter().enumerate() {
                acc += p;
                if u < acc {
                    pick = j;
                    break;
                }
            }
            prev = self.apply(prev, pick);
            plan.cells[k] = prev;
            let z: f64 = StandardNormal.sample(rng);
            plan.accel[k] = self.mu[k] + self.sigma[k] * z;
        }
    }

    /// Log-density of `plan` (categorical mass times Gaussian density, over all steps).
    pub fn log_pdf(&self, plan: &ActorPlan) -> f64 {
        const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;
        let mut lp = 0.0;
        let mut prev = self.start_cell;
        for k in 0..self.steps.min(plan.len()) {
            lp += self.cell_prob(k, prev, plan.cells[k]).ln();
            prev = plan.cells[k];
            let z = (plan.accel[k] - self.mu[k]) / self.sigma[k];
            lp += -0.5 * z * z - self.sigma[k].ln() - LN_SQRT_2PI;
        }
        lp
    }

    /// Cross-entropy update from elite paths with weights (all 1 for plain CE optimisation;
    /// likelihood ratios for rare-event estimation): weighted cell frequencies and weighted
    /// acceleration mean and variance per step, with floors. Returns `None` without elites.
    pub fn fit<'a>(
        &self,
        elites: impl Iterator<Item = (&'a ActorPlan, f64)> + Clone,
        floors: Floors,
    ) -> Option<HybridDist> {
        let total: f64 = elites.clone().map(|(_, w)| w).sum();
        if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let mut out = self.clone();
        out.probs.iter_mut().for_each(|p| *p = 0.0);
        out.mu.iter_mut().for_each(|m| *m = 0.0);
        out.sigma.iter_mut().for_each(|s| *s = 0.0);
        for (plan, w) in elites.clone() {
            let mut prev = self.start_cell;
            for k in 0..self.steps.min(plan.len()) {
                let m = self.move_of(prev, plan.cells[k]);
                prev = plan.cells[k];
                out.probs[k * self.cells + m] += w / total;
                out.mu[k] += w * plan.accel[k] / total;
            }
        }
        for (plan, w) in elites {
            for k in 0..self.steps.min(plan.len()) {
                let d = plan.accel[k] - out.mu[k];
                out.sigma[k] += w * d * d / total;
            }
        }
        out.sigma
            .iter_mut()
            .for_each(|s| *s = s.sqrt().max(floors.sigma));
        out.floor_probs(floors.prob);
        Some(out)
    }

    /// `self = alpha * new + (1 - alpha) * self` for every parameter (the paper's smoothing).
    pub fn smooth_towards(&mut self, new: &HybridDist, alpha: f64) {
        let mix = |a: &mut f64, b: f64| *a = alpha * b + (1.0 - alpha) * *a;
        self.probs
            .iter_mut()
            .zip(&new.probs)
            .for_each(|(a, &b)| mix(a, b));
        self.mu
            .iter_mut()
            .zip(&new.mu)
            .for_each(|(a, &b)| mix(a, b));
        self.sigma
            .iter_mut()
            .zip(&new.sigma)
            .for_each(|(a, &b)| mix(a, b));
    }

    /// A wider copy: standard deviations times `factor`, probabilities mixed with `base` by
    /// `mix` (used to draw variant paths away from a converged distribution).
    pub fn widened(&self, base: &HybridDist, factor: f64, mix: f64) -> HybridDist {
        let mut out = self.clone();
        out.sigma.iter_mut().for_each(|s| *s *= factor);
        out.probs
            .iter_mut()
            .zip(&base.probs)
            .for_each(|(p, &b)| *p = (1.0 - mix) * *p + mix * b);
        out
    }

    fn floor_probs(&mut self, floor: f64) {
        for k in 0..self.steps {
            let row = &mut self.probs[k * self.cells..(k + 1) * self.cells];
            row.iter_mut().for_each(|p| *p = p.max(floor));
            let s: f64 = row.iter().sum();
            row.iter_mut().for_each(|p| *p /= s);
        }
    }
}

/// The joint distribution of one world: the adversary's and the independent adversary's paths
/// (independent of each other).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneDist {
    pub adversary: HybridDist,
    pub independent: HybridDist,
}

/// The two plans of one world.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WorldPlans {
    pub adversary: ActorPlan,
    pub independent: ActorPlan,
}

impl SceneDist {
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut WorldPlans) {
        self.adversary.sample(rng, &mut out.adversary);
        self.independent.sample(rng, &mut out.independent);
    }

    pub fn log_pdf(&self, p: &WorldPlans) -> f64 {
        self.adversary.log_pdf(&p.adversary) + self.independent.log_pdf(&p.independent)
    }

    /// Cross-entropy update of both actors from weighted elite worlds.
    pub fn fit<'a>(
        &self,
        elites: impl Iterator<Item = (&'a WorldPlans, f64)> + Clone,
        floors: Floors,
    ) -> Option<SceneDist> {
        Some(SceneDist {
            adversary: self
                .adversary
                .fit(elites.clone().map(|(p, w)| (&p.adversary, w)), floors)?,
            independent: self
                .independent
                .fit(elites.map(|(p, w)| (&p.independent, w)), floors)?,
        })
    }

    pub fn smooth_towards(&mut self, new: &SceneDist, alpha: f64) {
        self.adversary.smooth_towards(&new.adversary, alpha);
        self.independent.smooth_towards(&new.independent, alpha);
    }

    pub fn widened(&self, base: &SceneDist, factor: f64, mix: f64) -> SceneDist {
        SceneDist {
            adversary: self.adversary.widened(&base.adversary, factor, mix),
            independent: self.independent.widened(&base.independent, factor, mix),
        }
    }
}

/// The pair of distributions HybridPair CE optimises: one for vanilla worlds, one for perturbed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairDist {
    pub vanilla: SceneDist,
    pub perturbed: SceneDist,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::SeedableRng;

    const FLOORS: Floors = Floors {
        prob: 1e-4,
        sigma: 0.05,
    };

    #[test]
    fn initial_rows_are_normalised_and_peaked() {
        let d = HybridDist::initial(10, 9, 2, (0.01, 0.02), 0.0, 0.5);
        for k in 0..10 {
            let r = d.row(k);
            assert!((r.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(r[2] > 0.9 && r[0] == 0.02 && r[3] == 0.01);
        }
        // At the road edge the clamped moves add up.
        let e = HybridDist::initial(1, 9, 0, (0.01, 0.02), 0.0, 0.5);
        assert!((e.cell_prob(0, 0, 0) - 0.97).abs() < 1e-12);
    }

    #[test]
    fn fit_recovers_elite_statistics_and_smoothing_mixes() {
        let d = HybridDist::initial(3, 9, 2, (0.1, 0.1), 0.0, 1.0);
        // Moves: a = -1, +2, +1; b = -1, +2, -2.
        let a = ActorPlan {
            cells: vec![1, 3, 4],
            accel: vec![1.0, 2.0, 0.0],
        };
        let b = ActorPlan {
            cells: vec![1, 3, 1],
            accel: vec![3.0, 2.0, 0.0],
        };
        let f = d.fit([(&a, 1.0), (&b, 1.0)].into_iter(), FLOORS).unwrap();
        assert!(f.row(0)[1] > 0.99 && f.row(1)[4] > 0.99);
        assert!((f.row(2)[3] - 0.5).abs() < 1e-3 && (f.row(2)[0] - 0.5).abs() < 1e-3);
        assert!((f.mu[0] - 2.0).abs() < 1e-12 && (f.sigma[0] - 1.0).abs() < 1e-12);
        assert_eq!(f.sigma[1], FLOORS.sigma);
        let mut s = d.clone();
        s.smooth_towards(&f, 0.8);
        assert!((s.mu[0] - 1.6).abs() < 1e-12);
        // Weighted: all weight on `a`.
        let w = d.fit([(&a, 1.0), (&b, 0.0)].into_iter(), FLOORS).unwrap();
        assert!((w.mu[0] - 1.0).abs() < 1e-12);
        assert!(d.fit([(&a, 0.0)].into_iter(), FLOORS).is_none());
    }

    #[test]
    fn sampling_matches_the_distribution_and_log_pdf_is_consistent() {
        let d = HybridDist::initial(4, 9, 2, (0.1, 0.15), 0.5, 0.8);
        let mut rng = StdRng::seed_from_u64(7);
        let mut plan = ActorPlan::default();
        let (mut hits, mut sum) = (0usize, 0.0);
        let n = 20_000;
        for _ in 0..n {
            d.sample(&mut rng, &mut plan);
            hits += (plan.cells[0] == 2) as usize;
            sum += plan.accel[1];
        }
        assert!((hits as f64 / n as f64 - d.row(0)[2]).abs() < 0.02);
        assert!(d.cell_prob(0, 2, 4) == 0.15);
        assert!((sum / n as f64 - 0.5).abs() < 0.03);
        let p = ActorPlan {
            cells: vec![2; 4],
            accel: vec![0.5; 4],
        };
        let expect =
            4.0 * (d.row(0)[2].ln() - 0.8f64.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln());
        assert!((d.log_pdf(&p) - expect).abs() < 1e-9);
    }
}
