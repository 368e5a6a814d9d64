//! The `generate` configuration: serde structs whose defaults are the paper's settings (or,
//! where the paper gives none, ours, listed in the module docs of [`crate`]), and the one
//! place where values are checked.

use super::error::ConfigError;
use mlcp_sim::{BehaviourSpace, SimConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Everything `mlcp-audit generate` does; `configs/generate.toml` shows every default.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GenerateConfig {
    /// Master seed (overridden by `--seed`).
    pub seed: u64,
    pub sim: SimConfig,
    pub scene: SceneParams,
    pub initial: InitialParams,
    pub ce: CeParams,
    pub cost: CostParams,
    pub helpers: HelperParams,
    pub run: RunParams,
    pub estimate: EstimateParams,
    /// The wide behaviour space of the scripted training families (`--scenarios`).
    pub behaviour: BehaviourSpace,
}

/// Which adjacent lane the adversary starts in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sides {
    Both,
    Left,
    Right,
}

/// How each batch's initial scene is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneParams {
    /// The ego's lane (0 = rightmost).
    pub ego_lane: usize,
    /// Ego initial speed range, m/s.
    pub ego_speed: [f64; 2],
    /// Adversary start ahead of the ego (centre to centre), m.
    pub adversary_dx: [f64; 2],
    /// Adversary speed relative to the ego, m/s.
    pub adversary_dv: [f64; 2],
    /// Independent adversary start relative to the adversary, m.
    pub independent_dx: [f64; 2],
    /// Sides used; `both` alternates right (even batches) and left (odd batches).
    pub sides: Sides,
    /// Each batch also draws its lane width and the adversaries' sizes and lane-change lateral
    /// speeds from `[behaviour]` (issue 13); false: every batch uses `[sim]` as it is.
    pub wide: bool,
}

impl Default for SceneParams {
    fn default() -> Self {
        SceneParams {
            ego_lane: 2,
            ego_speed: [22.0, 28.0],
            adversary_dx: [-5.0, 20.0],
            adversary_dv: [-2.0, 2.0],
            independent_dx: [-15.0, 15.0],
            sides: Sides::Both,
            wide: true,
        }
    }
}

/// The naturalistic initial distribution `u` of each actor (see [`super::dist::HybridDist::initial`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitialParams {
    /// Per decision step: probability of a one-cell move (onto a lane line), each way.
    pub drift_prob: f64,
    /// Per decision step: probability of a two-cell move (a lane change), each way.
    pub lane_change_prob: f64,
    /// Mean acceleration, m/s².
    pub accel_mean: f64,
    /// Acceleration standard deviation, m/s².
    pub accel_sigma: f64,
}

impl Default for InitialParams {
    fn default() -> Self {
        InitialParams {
            drift_prob: 2e-4,
            lane_change_prob: 5e-4,
            accel_mean: 0.0,
            accel_sigma: 0.6,
        }
    }
}

/// Cross-entropy search settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CeParams {
    /// Samples (vanilla/perturbed pairs) per iteration, N.
    pub samples: usize,
    /// Elite fraction rho: the elite set is the lowest ceil(rho N) costs.
    pub rho: f64,
    /// Smoothing alpha (paper: 0.8).
    pub alpha: f64,
    /// A batch gives up after this many iterations without gamma_t < 0.
    pub max_iterations: usize,
    /// ...or when gamma_t has not improved by 0.5 for this many iterations (Algorithm 2's d; 0 = off).
    pub stall_iterations: usize,
    /// Smallest acceleration standard deviation after an update, m/s².
    pub sigma_floor: f64,
    /// Smallest cell probability after an update.
    pub prob_floor: f64,
}

impl Default for CeParams {
    fn default() -> Self {
        CeParams {
            samples: 200,
            rho: 0.1,
            alpha: 0.8,
            max_iterations: 25,
            stall_iterations: 5,
            sigma_floor: 0.05,
            prob_floor: 1e-3,
        }
    }
}

/// The weighted cost S = a1 C + a2 G + a3 D_vp + a4 V + R.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CostParams {
    /// Weights a1..a4 (paper: 3, 2, 2, 1).
    pub a1: f64,
    pub a2: f64,
    pub a3: f64,
    pub a4: f64,
    /// Penalty per violated rigid constraint.
    pub rigid_penalty: f64,
    /// Extra penalty per metre of smallest ego-adversary proximity (gap + 0.5 |dy|) in a
    /// perturbed world that missed.
    pub gap_shaping: f64,
    /// Extra penalty per unit of vanilla/perturbed distance above the threshold.
    pub distance_shaping: f64,
    /// Largest vanilla/perturbed distance (cells + accel/accel_scale, averaged per step).
    pub max_distance: f64,
    /// Acceleration difference that counts as one unit of distance, m/s².
    pub accel_scale: f64,
    /// Perturbed collisions must happen at or after this time, s (windows need history).
    pub min_collision_t: f64,
    /// Speeds below this count in the Gaussian cost G, m/s.
    pub min_speed: f64,
}

impl Default for CostParams {
    fn default() -> Self {
        CostParams {
            a1: 3.0,
            a2: 2.0,
            a3: 2.0,
            a4: 1.0,
            rigid_penalty: 1000.0,
            gap_shaping: 10.0,
            distance_shaping: 50.0,
            max_distance: 0.3,
            accel_scale: 2.0,
            min_collision_t: 3.5,
            min_speed: 5.0,
        }
    }
}

/// Helper paths drawn after each batch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HelperParams {
    pub variant_vanilla: usize,
    pub variant_perturbed: usize,
    pub rudimentary: usize,
    /// A variant must be at least this far (same metric as D_vp) from its core path.
    pub variant_min_distance: f64,
    /// Draws tried per helper type before giving up (in rounds that widen the distribution).
    pub max_draws: usize,
}

impl Default for HelperParams {
    fn default() -> Self {
        HelperParams {
            variant_vanilla: 2,
            variant_perturbed: 2,
            rudimentary: 8,
            variant_min_distance: 0.5,
            max_draws: 2000,
        }
    }
}

/// How many batches to run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunParams {
    /// Successful batches wanted (each yields one core pair).
    pub batches: usize,
    /// Keep running batches until this many label-1 paths exist...
    pub target_positive: usize,
    /// ...and this many label-0 paths.
    pub target_negative: usize,
    /// Hard cap on attempted batches.
    pub max_batches: usize,
    /// Compare with plain Monte Carlo from the initial distribution with the same rollout budget.
    pub monte_carlo_baseline: bool,
}

impl Default for RunParams {
    fn default() -> Self {
        RunParams {
            batches: 70,
            target_positive: 210,
            target_negative: 770,
            max_batches: 140,
            monte_carlo_baseline: true,
        }
    }
}

/// `--estimate`: importance-sampling estimate of P(collision) for one cut-in encounter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimateParams {
    /// Adversary start ahead of the ego, m; its side; ego speed, m/s; adversary speed offset.
    pub adversary_dx: f64,
    pub left: bool,
    pub ego_speed: f64,
    pub adversary_dv: f64,
    /// Independent adversary start relative to the adversary, m.
    pub independent_dx: f64,
    /// Samples per CE iteration and elite fraction of the multilevel rare-event CE.
    pub samples: usize,
    pub rho: f64,
    pub max_iterations: usize,
    /// Importance samples drawn from the final CE density.
    pub is_samples: usize,
}

impl Default for EstimateParams {
    fn default() -> Self {
        EstimateParams {
            adversary_dx: 8.0,
            left: false,
            ego_speed: 25.0,
            adversary_dv: 0.0,
            independent_dx: 0.0,
            samples: 1000,
            rho: 0.1,
            max_iterations: 20,
            is_samples: 20_000,
        }
    }
}

impl GenerateConfig {
    /// Reads and checks a TOML config.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })
    }

    /// Parses and checks TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let cfg: GenerateConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: "<text>".into(),
            message: e.to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// The defaults as TOML (what `configs/generate.toml` holds).
    pub fn default_toml() -> String {
        toml::to_string_pretty(&GenerateConfig::default()).unwrap_or_default()
    }

    /// Checks every value once; the search trusts a validated config. (Comparisons are written
    /// as `!(x > 0.0)` on purpose: NaN fails them.)
    #[allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.sim;
        if s.road.lanes < 3 {
            return Err(ConfigError::invalid(
                "sim.road.lanes",
                s.road.lanes,
                "need at least 3 lanes",
            ));
        }
        if !(s.road.lane_width > 2.0 && s.road.lane_width < 6.0) {
            return Err(ConfigError::invalid(
                "sim.road.lane_width",
                s.road.lane_width,
                "must be in (2, 6) m",
            ));
        }
        if !s.road.curve.is_valid() {
            return Err(ConfigError::invalid(
                "sim.road.curve",
                format!("{:?}", s.road.curve),
                "radius_m must be ordered and at least 100 m, straight_share in [0, 1]",
            ));
        }
        if !(s.road.cell_length > 0.5) {
            return Err(ConfigError::invalid(
                "sim.road.cell_length",
                s.road.cell_length,
                "must be > 0.5 m",
            ));
        }
        if !(s.dt > 0.0 && s.dt <= 0.05) {
            return Err(ConfigError::invalid(
                "sim.dt",
                s.dt,
                "must be in (0, 0.05] s so that no collision is skipped",
            ));
        }
        if !(s.duration >= 4.0 && s.duration <= 120.0) {
            return Err(ConfigError::invalid(
                "sim.duration",
                s.duration,
                "must be in [4, 120] s",
            ));
        }
        if !(s.decision_dt >= s.dt && s.decision_dt <= s.duration) {
            return Err(ConfigError::invalid(
                "sim.decision_dt",
                s.decision_dt,
                "must be in [dt, duration]",
            ));
        }
        if !(s.record_hz > 0.0 && s.record_hz * s.dt <= 1.0) {
            return Err(ConfigError::invalid(
                "sim.record_hz",
                s.record_hz,
                "must be in (0, 1/dt]",
            ));
        }
        let v = &s.vehicle;
        for (f, x) in [
            ("sim.vehicle.length", v.length),
            ("sim.vehicle.width", v.width),
            ("sim.vehicle.wheelbase", v.wheelbase),
            ("sim.vehicle.max_accel", v.max_accel),
            ("sim.vehicle.max_decel", v.max_decel),
            ("sim.vehicle.max_jerk", v.max_jerk),
            ("sim.vehicle.max_steer", v.max_steer),
            ("sim.vehicle.max_steer_rate", v.max_steer_rate),
            ("sim.vehicle.max_speed", v.max_speed),
            ("sim.ego.set_speed", s.ego.set_speed),
            ("sim.ego.headway", s.ego.headway),
            ("sim.ego.accel", s.ego.accel),
            ("sim.ego.comfort_decel", s.ego.comfort_decel),
            ("sim.ego.sensing_range", s.ego.sensing_range),
        ] {
            if !(x > 0.0 && x.is_finite()) {
                return Err(ConfigError::invalid(f, x, "must be positive"));
            }
        }
        if self.scene.ego_lane == 0 || self.scene.ego_lane + 1 >= s.road.lanes {
            return Err(ConfigError::invalid(
                "scene.ego_lane",
                self.scene.ego_lane,
                "needs a lane on both sides of the ego",
            ));
        }
        for (f, r) in [
            ("scene.ego_speed", self.scene.ego_speed),
            ("scene.adversary_dx", self.scene.adversary_dx),
            ("scene.adversary_dv", self.scene.adversary_dv),
            ("scene.independent_dx", self.scene.independent_dx),
        ] {
            if !(r[0] <= r[1] && r[0].is_finite() && r[1].is_finite()) {
                return Err(ConfigError::invalid(
                    f,
                    format!("{r:?}"),
                    "must be [low, high] with low <= high",
                ));
            }
        }
        let i = &self.initial;
        if !(i.drift_prob > 0.0
            && i.lane_change_prob > 0.0
            && 2.0 * (i.drift_prob + i.lane_change_prob) < 1.0)
        {
            return Err(ConfigError::invalid(
                "initial.lane_change_prob",
                i.lane_change_prob,
                "drift and lane-change probabilities must be positive with 2 (drift + change) < 1",
            ));
        }
        if !(i.accel_sigma > 0.0) {
            return Err(ConfigError::invalid(
                "initial.accel_sigma",
                i.accel_sigma,
                "must be positive",
            ));
        }
        let c = &self.ce;
        if c.samples < 10 {
            return Err(ConfigError::invalid(
                "ce.samples",
                c.samples,
                "need at least 10 samples per iteration",
            ));
        }
        if !(c.rho > 0.0 && c.rho < 1.0) {
            return Err(ConfigError::invalid("ce.rho", c.rho, "must be in (0, 1)"));
        }
        if !(c.alpha > 0.0 && c.alpha <= 1.0) {
            return Err(ConfigError::invalid(
                "ce.alpha",
                c.alpha,
                "must be in (0, 1]",
            ));
        }
        if c.max_iterations == 0 {
            return Err(ConfigError::invalid(
                "ce.max_iterations",
                0,
                "must be at least 1",
            ));
        }
        if !(c.sigma_floor > 0.0) || !(c.prob_floor >= 0.0 && c.prob_floor < 0.1) {
            return Err(ConfigError::invalid(
                "ce.sigma_floor",
                c.sigma_floor,
                "floors: sigma > 0, prob in [0, 0.1)",
            ));
        }
        let k = &self.cost;
        for (f, x) in [
            ("cost.a1", k.a1),
            ("cost.a2", k.a2),
            ("cost.a3", k.a3),
            ("cost.a4", k.a4),
        ] {
            if !(x >= 0.0 && x.is_finite()) {
                return Err(ConfigError::invalid(f, x, "weights must be non-negative"));
            }
        }
        if !(k.rigid_penalty > k.a1 + k.a2 + k.a3 + k.a4) {
            return Err(ConfigError::invalid(
                "cost.rigid_penalty",
                k.rigid_penalty,
                "must dwarf the weighted terms",
            ));
        }
        if !(k.max_distance > 0.0 && k.accel_scale > 0.0 && k.min_speed > 0.0) {
            return Err(ConfigError::invalid(
                "cost.max_distance",
                k.max_distance,
                "distance/scale/speed must be positive",
            ));
        }
        if !(k.min_collision_t >= 0.0 && k.min_collision_t < s.duration) {
            return Err(ConfigError::invalid(
                "cost.min_collision_t",
                k.min_collision_t,
                "must be in [0, duration)",
            ));
        }
        let r = &self.run;
        if r.max_batches < r.batches {
            return Err(ConfigError::invalid(
                "run.max_batches",
                r.max_batches,
                "must be at least run.batches",
            ));
        }
        let e = &self.estimate;
        if e.samples < 10
            || !(e.rho > 0.0 && e.rho < 1.0)
            || e.max_iterations == 0
            || e.is_samples < 10
        {
            return Err(ConfigError::invalid(
                "estimate.samples",
                e.samples,
                "samples >= 10, rho in (0,1), iterations >= 1, is_samples >= 10",
            ));
        }
        if let Some(problem) = self.behaviour.invalid() {
            return Err(ConfigError::invalid(
                "behaviour",
                problem,
                "a range or list of the behaviour space is out of bounds",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_are_valid() {
        let text = GenerateConfig::default_toml();
        let cfg = GenerateConfig::from_toml(&text).unwrap();
        assert_eq!(cfg, GenerateConfig::default());
        assert_eq!(
            (cfg.cost.a1, cfg.cost.a2, cfg.cost.a3, cfg.cost.a4),
            (3.0, 2.0, 2.0, 1.0)
        );
        assert_eq!(cfg.ce.alpha, 0.8);
    }

    const HEADER: &str = "\
# Default configuration of `mlcp-audit generate` (the values built into the binary).
# Weights, smoothing and path counts are the paper's (a = 3, 2, 2, 1; alpha = 0.8;
# 210 positive / 770 negative paths); the other values are ours where the paper gives none
# (see the deviations list in crates/ce/src/lib.rs). Regenerate with
#   cargo test --lib ce::config::tests::write_default_config -- --ignored
";

    #[test]
    fn shipped_config_is_the_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/generate.toml");
        let cfg = GenerateConfig::from_file(Path::new(path)).unwrap();
        assert_eq!(cfg, GenerateConfig::default());
    }

    #[test]
    #[ignore = "writes configs/generate.toml"]
    fn write_default_config() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/generate.toml");
        std::fs::write(
            path,
            format!("{HEADER}\n{}", GenerateConfig::default_toml()),
        )
        .unwrap();
    }

    #[test]
    fn bad_values_are_named() {
        for (text, field) in [
            ("[sim]\ndt = 0.1", "sim.dt"),
            ("[sim.road]\nlanes = 2", "sim.road.lanes"),
            ("[ce]\nrho = 1.5", "ce.rho"),
            ("[ce]\nalpha = 0.0", "ce.alpha"),
            ("[cost]\na1 = -1.0", "cost.a1"),
            ("[scene]\nego_lane = 0", "scene.ego_lane"),
            ("[scene]\nadversary_dx = [5.0, 1.0]", "scene.adversary_dx"),
        ] {
            match GenerateConfig::from_toml(text) {
                Err(ConfigError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{text}: {other:?}"),
            }
        }
        assert!(matches!(
            GenerateConfig::from_toml("[ce]\nsampels = 3"),
            Err(ConfigError::Parse { .. })
        ));
        assert!(matches!(
            GenerateConfig::from_toml("seed = \"x\""),
            Err(ConfigError::Parse { .. })
        ));
    }
}
