//! HybridPair cross-entropy search (the paper's Algorithm 3) over the bundled simulator:
//! hybrid distributions, the weighted cost, the batch search, helper paths, the Monte Carlo
//! baseline and the importance-sampling estimate.
//!
//! - [`dist`]: the hybrid distribution (per decision step a categorical over the lateral grid
//!   cells and a Gaussian acceleration), for the adversary and the independent adversary; the
//!   pair of such distributions (vanilla, perturbed) that one batch optimises.
//! - [`cost`]: S = a1 C + a2 G + a3 D_vp + a4 V + R (defaults a = 3, 2, 2, 1).
//! - [`search`]: one batch: N pairs per iteration, elite = lowest ceil(rho N), refit, smoothing
//!   alpha = 0.8, stop at gamma_t < 0 (or `max_iterations`), yield the best pair.
//! - [`helpers`]: variant vanilla / variant perturbed and rudimentary paths.
//! - [`baseline`]: plain Monte Carlo from the initial distribution with the same budget.
//! - [`estimate`]: multilevel rare-event CE with likelihood ratios, and the importance-sampling
//!   estimate of P(collision) next to plain Monte Carlo.
//! - [`config`]: the TOML configuration (defaults = the paper's settings where it has them).
//!
//! # Deviations from the paper, and why
//!
//! 1. **Simulator.** Our own kinematic highway simulator (bicycle model, IDM ACC + AEB ego, 5
//!    lanes, ego in the middle lane) instead of CARLA, so that the pipeline runs on a laptop in
//!    minutes. Collisions are checked exactly (SAT) every 0.05 s.
//! 2. **Grid cell = lateral target, as a move.** The categorical part of each decision step is
//!    over the *moves* -2..=+2 lateral cells (half a lane each) from the previous step's cell,
//!    clamped to the road, i.e. a categorical over the reachable cells; the longitudinal cell
//!    follows from the Gaussian acceleration (drawing both would over-determine the motion).
//!    With independent absolute cells per step a naturalistic driver could not hold a lane
//!    change. Decision steps are 1 s over a 10 s horizon (the paper gives neither).
//! 3. **Initial distribution u** (the paper's comes from CA DMV reports; ours is chosen so that
//!    collisions are rare, about 1 in 600 rollouts): per step a lane change each way with
//!    p = 5e-4, a drift onto the lane line each way with 2e-4, accelerations N(0, 0.6²) m/s².
//!    Each batch draws its initial scene (ego speed 22–28 m/s, adversary 5 m behind to 20 m
//!    ahead in an adjacent lane, ±2 m/s, independent adversary one lane further out); sides
//!    alternate right/left.
//! 4. **Pair of distributions.** A sample is a (vanilla, perturbed) pair drawn from two hybrid
//!    distributions (one per member) that CE updates separately from the same elite pairs; the
//!    paper says variants come from "the same pair of distributions", which we read this way.
//!    Both adversaries' paths are part of each member; the independent adversary's distribution
//!    is independent of the adversary's and also optimised. The adversary reacts to the
//!    independent adversary squeezing it (moves one cell away when the lateral gap is < 0.6 m),
//!    which is how the independent adversary can "force it into the ego".
//! 5. **Normalised soft terms.** C (grid path length of both actors in both members / 4K),
//!    G (planned speeds below 5 m/s), D_vp (per-step mean |cell difference| + |acceleration
//!    difference| / 2 m/s², averaged over both actors, divided by the threshold 0.3) and V are
//!    each scaled to [0, 1] so the paper's weights 3, 2, 2, 1 compare like with like. The paper
//!    gives no formulas for them; the threshold 0.3 is ours ("slight variation": both members
//!    must make the same manoeuvre, about one step apart at most).
//! 6. **R is signed and graded.** R = -(a1 + a2 + a3 + a4) when every rigid constraint holds, so
//!    that S < 0 exactly for valid pairs (the stopping rule gamma_t < 0 needs negative scores,
//!    which all-positive terms cannot give). Otherwise R = 1000 per failed constraint plus
//!    shaping: 10 per metre of the perturbed world's smallest ego-adversary *proximity*
//!    (gap + 0.5 |dy|, which keeps falling as the adversary moves towards the ego), and 50 per
//!    unit of D_vp over the threshold, as falsification tools do; a flat penalty gives CE no
//!    direction towards the rare collision set.
//! 7. **Extra rigid constraints.** The perturbed collision must happen at or after 3.5 s, so that
//!    the training window (X + Y = 3 s before it) exists, and must be the world's *first*
//!    contact and be adversary-ego; any contact in the vanilla world, any contact involving the
//!    independent adversary, or leaving the road violates "avoid other obstacles".
//! 8. **Variance term.** chi_location = mean lateral offset towards the ego (cells) and
//!    chi_acceleration = mean acceleration of the adversary's path; V = mean over the four
//!    (vanilla/perturbed x location/acceleration) of the distance to the nearer of mu ± 2 sigma
//!    in units of 2 sigma, capped at 1; 0 until two pairs exist.
//! 9. **CE settings the paper does not give:** N = 200 pairs per iteration, rho = 0.1, at most 25
//!    iterations, and a batch gives up early when gamma_t has not improved by 0.5 for 5
//!    iterations (the "d" of the paper's Algorithm 2, used here to abandon hopeless scenes; such
//!    batches yield nothing and the run draws another scene). Floors after each update:
//!    sigma >= 0.05 m/s², move probabilities >= 1e-3 (keeps exploring moves u makes rare).
//! 10. **Update without likelihood ratios** in data generation (plain CE for optimisation,
//!     W = 1); the W-weighted update is used by `--estimate`, where it matters. The weighted
//!     variance is the usual sum W (X - mu)² / sum W, not the paper's (W X - mu)².
//! 11. **Helper paths.** Variants must be at least 0.5 (the D_vp metric) from their core path;
//!     when the converged distribution is too narrow to give such paths, each further round of
//!     64 draws widens it (sigma x (1 + 0.25 r), probabilities mixed 10 % r with u). Rudimentary
//!     paths are drawn from u with the batch's scene and must be collision-free. Per batch: 2
//!     variant vanilla, 2 variant perturbed, 8 rudimentary; the run continues until 70 pairs and
//!     210 positive / 770 negative paths exist (the paper's counts).
//! 12. **Vanilla frames are not truncated.** Perturbed frames end at the collision as in the
//!     paper; label-0 frames run the whole 10 s, and `ref_t` (the paired perturbed collision
//!     time) tells training where to window.
//! 13. **`--estimate`** (not in the paper, which only motivates CE by rare events): multilevel
//!     CE on a performance (smallest proximity + 0.05 x its time average, 0 on an adversary-ego
//!     contact) with W-weighted updates of the adversary's move probabilities and mean
//!     accelerations only, then importance sampling from the defensive mixture 0.7 v + 0.3 u.
//!     See [`estimate`].

pub mod baseline;
pub mod config;
pub mod cost;
pub mod dist;
pub mod error;
pub mod estimate;
pub mod families;
pub mod helpers;
pub mod output;
pub mod plot;
pub mod scenarios;
pub mod search;

pub use config::GenerateConfig;

/// The file in a generated-data directory that holds the settings `generate` ran with.
pub const CONFIG_FILE: &str = "generate.toml";

/// Whether the data in `dir` were made with settings other than the built-in defaults (its
/// [`CONFIG_FILE`], seed aside, differs from [`GenerateConfig::default`]); false when the file
/// is missing (data from before it was written) or unreadable.
pub fn made_with_custom_config(dir: &std::path::Path) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(CONFIG_FILE)) else {
        return false;
    };
    let Ok(mut used) = GenerateConfig::from_toml(&text) else {
        return false;
    };
    let default = GenerateConfig::default();
    used.seed = default.seed;
    used != default
}
pub use cost::{Archive, Cost, GridStart};
pub use dist::{HybridDist, PairDist, SceneDist, WorldPlans};
pub use error::{ConfigError, OutputError};
pub use helpers::{helper_paths, HelperPath, PathType};
pub use search::{draw_batch, search_pair, Batch, PairSample, SearchOutcome, Side};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_data_directory_says_whether_it_was_made_with_other_settings() {
        let dir = tempfile::tempdir().unwrap();
        assert!(!made_with_custom_config(dir.path()), "no file: old data");
        let mut cfg = GenerateConfig {
            seed: 9,
            ..GenerateConfig::default()
        };
        let write = |c: &GenerateConfig| {
            std::fs::write(
                dir.path().join(CONFIG_FILE),
                toml::to_string_pretty(c).unwrap(),
            )
            .unwrap()
        };
        write(&cfg);
        assert!(
            !made_with_custom_config(dir.path()),
            "only the seed differs"
        );
        cfg.behaviour.dense_scale = 0.0;
        write(&cfg);
        assert!(made_with_custom_config(dir.path()));
        std::fs::write(dir.path().join(CONFIG_FILE), "not toml [").unwrap();
        assert!(!made_with_custom_config(dir.path()));
    }

    #[test]
    fn a_default_batch_finds_a_valid_pair() {
        let cfg = GenerateConfig::default();
        let mut found = 0;
        for id in 0..4 {
            let batch = draw_batch(&cfg, id);
            let out = search_pair(&cfg, &batch, &Archive::default(), |_, _| {});
            eprintln!(
                "batch {id}: {} iters, gammas {:?}",
                out.iterations, out.gammas
            );
            if let Some(p) = out.pair {
                found += 1;
                assert!(p.cost.total < 0.0 && p.cost.violations == 0);
                assert!(cost::is_clean(&p.rv));
                assert!(cost::is_ego_collision(&p.rp, cfg.cost.min_collision_t));
                let (h, _) = helper_paths(&cfg, &batch, &p, &out.final_dist);
                eprintln!(
                    "helpers: {:?}",
                    h.iter().map(|x| x.path_type).collect::<Vec<_>>()
                );
            }
        }
        assert!(found >= 3);
    }
}
