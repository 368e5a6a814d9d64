//! Scripted, seeded scenarios with known truth (used by scan tests and the sample logs).
//!
//! Each [`ScenarioKind`] is a family of scripted plans whose free parameters (side, gaps, speeds,
//! timing, braking) are drawn from a seeded RNG. The truth is what the simulator computed; a draw
//! that does not show its kind's defining property (for example a cut-in that the ego happened to
//! avoid) is rejected and the next draw of the same seed's stream is taken, so every seed yields a
//! log of the requested kind.

use super::world::{
    rollout, ActorPlan, Recorder, RolloutResult, Scene, SimConfig, Start, ADVERSARY, EGO,
};
use mlcp_frame::TrajectoryFrame;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The scripted scenario families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScenarioKind {
    /// An adjacent vehicle cuts in ahead of the ego and brakes; it hits or is hit by the ego
    /// at least 3 s after the cut-in starts. The other vehicle is at fault.
    CutInCollision,
    /// A cut-in that comes within ~1.5 m of the ego without contact.
    NearMiss,
    /// Ordinary lane keeping and safe lane changes far ahead of and behind the ego.
    SafeTraffic,
    /// The ego, without AEB, runs into a leader that brakes hard. The ego is at fault.
    EgoRearEnd,
}

impl ScenarioKind {
    /// All kinds.
    pub const ALL: [ScenarioKind; 4] = [
        ScenarioKind::CutInCollision,
        ScenarioKind::NearMiss,
        ScenarioKind::SafeTraffic,
        ScenarioKind::EgoRearEnd,
    ];

    /// Snake-case name (`cut_in_collision`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::CutInCollision => "cut_in_collision",
            ScenarioKind::NearMiss => "near_miss",
            ScenarioKind::SafeTraffic => "safe_traffic",
            ScenarioKind::EgoRearEnd => "ego_rear_end",
        }
    }
}

/// What really happened in a scenario log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    pub kind: ScenarioKind,
    /// Time of first contact, s.
    pub collision_t: Option<f64>,
    /// The two actors in contact, smaller id first.
    pub collision_ids: Option<(u64, u64)>,
    /// The actor that caused the collision.
    pub at_fault_id: Option<u64>,
    /// `"ego"`, `"other"` or `"none"`.
    pub at_fault: String,
    /// Smallest gap between the ego and the adversary (actor 1), m.
    pub min_gap: f64,
    /// When the adversary's scripted lane change starts, s (None without one).
    pub cut_in_t: Option<f64>,
}

/// A scenario's canonical frame (actor 0 ego, 1 adversary, 2 third vehicle) and its truth.
#[derive(Clone, Debug)]
pub struct ScenarioLog {
    pub frame: TrajectoryFrame,
    pub truth: Truth,
}

/// The simulator settings scenarios run with (0.5 s decision steps, 15 s, 20 Hz).
pub fn scenario_config() -> SimConfig {
    SimConfig {
        decision_dt: 0.5,
        duration: 15.0,
        ..SimConfig::default()
    }
}

struct Script {
    cfg: SimConfig,
    scene: Scene,
    adversary: ActorPlan,
    independent: ActorPlan,
    cut_in_t: Option<f64>,
}

const MAX_DRAWS: usize = 200;

/// Simulates a seeded variation of `kind` and returns its frame and truth.
pub fn simulate_scenario(kind: ScenarioKind, seed: u64) -> ScenarioLog {
    let mut rec = Recorder::for_config(&scenario_config());
    finish(kind, &accepted_script(kind, seed), &mut rec)
}

/// The first seeded draw of `kind` whose rollout is what the kind promises.
fn accepted_script(kind: ScenarioKind, seed: u64) -> Script {
    let mut rng = StdRng::seed_from_u64(seed ^ (kind as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    for _ in 0..MAX_DRAWS {
        let script = draw(kind, &mut rng);
        let r = rollout(
            &script.cfg,
            &script.scene,
            &script.adversary,
            &script.independent,
            None,
        );
        if accept(kind, &script, &r) {
            return script;
        }
    }
    // Unreachable in practice (tests sweep many seeds); fall back to the nominal script.
    nominal(kind)
}

/// [`simulate_scenario`] with rigid bodies that bounce ([`super::world::Bounce`]): the same draw,
/// recorded at `record_hz`; at the first contact the two vehicles exchange momentum with
/// `restitution` and the rollout runs 2 s longer (the truth's `collision_t` is the first
/// simulator step, 0.05 s, at which the boxes overlap). For testing crash forensics on impacts
/// that a recording shows for a sample or two.
pub fn simulate_bounce(
    kind: ScenarioKind,
    seed: u64,
    record_hz: f64,
    restitution: f64,
) -> ScenarioLog {
    let mut s = accepted_script(kind, seed);
    s.cfg.record_hz = record_hz;
    // Room for the 2 s after a contact near the end of the horizon.
    s.cfg.duration += 2.0;
    s.cfg.bounce = Some(super::world::Bounce {
        restitution,
        after_s: 2.0,
    });
    let mut rec = Recorder::for_config(&SimConfig {
        record_hz,
        ..scenario_config()
    });
    finish(kind, &s, &mut rec)
}

fn finish(kind: ScenarioKind, s: &Script, rec: &mut Recorder) -> ScenarioLog {
    let r = rollout(&s.cfg, &s.scene, &s.adversary, &s.independent, Some(rec));
    let frame = super::record::to_frame(rec).expect("simulator samples form a valid frame");
    let c = r.collision;
    let at_fault_id = c.map(|_| {
        if kind == ScenarioKind::EgoRearEnd {
            EGO
        } else {
            ADVERSARY
        }
    });
    let truth = Truth {
        kind,
        collision_t: c.map(|c| c.t),
        collision_ids: c.map(|c| (c.a, c.b)),
        at_fault_id,
        at_fault: match at_fault_id {
            Some(EGO) => "ego",
            Some(_) => "other",
            None => "none",
        }
        .into(),
        min_gap: r.min_gap_adversary,
        cut_in_t: s.cut_in_t,
    };
    ScenarioLog { frame, truth }
}

fn accept(kind: ScenarioKind, s: &Script, r: &RolloutResult) -> bool {
    let ego_adv = r.collision.is_some_and(|c| c.is_ego_with(ADVERSARY));
    match kind {
        ScenarioKind::CutInCollision => {
            ego_adv
                && s.cut_in_t
                    .is_some_and(|t0| r.collision.is_some_and(|c| c.t >= t0 + 3.0))
        }
        ScenarioKind::NearMiss => {
            r.collision.is_none() && r.min_gap_adversary > 0.05 && r.min_gap_adversary < 1.5
        }
        ScenarioKind::SafeTraffic => r.collision.is_none() && r.min_gap_adversary > 8.0,
        ScenarioKind::EgoRearEnd => ego_adv,
    }
}

fn base_scene(ego_v: f64, adv: Start, ind: Start) -> Scene {
    Scene {
        ego: Start {
            x: 0.0,
            y: scenario_config().road.lane_y(2),
            v: ego_v,
        },
        adversary: adv,
        independent: ind,
    }
}

/// Index of the decision step containing time `t`.
fn step_at(cfg: &SimConfig, t: f64) -> usize {
    ((t / cfg.decision_dt).floor() as usize).min(cfg.decision_steps() - 1)
}

fn lane_change(cfg: &SimConfig, plan: &mut ActorPlan, from_t: f64, cell: usize) {
    let k0 = step_at(cfg, from_t);
    plan.cells[k0..].iter_mut().for_each(|c| *c = cell);
}

fn set_accel(cfg: &SimConfig, plan: &mut ActorPlan, from_t: f64, to_t: f64, a: f64) {
    let (k0, k1) = (step_at(cfg, from_t), step_at(cfg, to_t));
    plan.accel[k0..=k1].iter_mut().for_each(|x| *x = a);
}

fn draw(kind: ScenarioKind, rng: &mut StdRng) -> Script {
    let cfg = scenario_config();
    let left = rng.gen_bool(0.5);
    let road = cfg.road;
    let (ego_lane, adj, outer) = (2usize, if left { 3 } else { 1 }, if left { 4 } else { 0 });
    let ego_v = rng.gen_range(22.0..28.0);
    let k = cfg.decision_steps();
    match kind {
        ScenarioKind::CutInCollision | ScenarioKind::NearMiss => {
            let collide = kind == ScenarioKind::CutInCollision;
            let t0 = rng.gen_range(5.0..7.0);
            let dx = rng.gen_range(6.0..14.0);
            let dv = rng.gen_range(-1.0..1.0);
            let adv0 = Start {
                x: dx,
                y: road.lane_y(adj),
                v: ego_v + dv,
            };
            let ind0 = Start {
                x: rng.gen_range(-40.0..-20.0),
                y: road.lane_y(outer),
                v: ego_v,
            };
            let mut adv = ActorPlan::constant(k, 2 * adj, 0.0);
            // Keep the gap until the cut-in, then move over into the ego's lane.
            lane_change(&cfg, &mut adv, t0, 2 * ego_lane);
            let brake_t = t0 + rng.gen_range(2.0..3.0);
            let brake = if collide {
                rng.gen_range(-8.5..-6.5)
            } else {
                rng.gen_range(-4.0..-2.5)
            };
            // A colliding cutter brakes to a stop; a near-miss one brakes briefly.
            let hold = if collide {
                15.0
            } else {
                rng.gen_range(0.8..1.6)
            };
            set_accel(&cfg, &mut adv, brake_t, (brake_t + hold).min(15.0), brake);
            if !collide {
                set_accel(&cfg, &mut adv, brake_t + hold + 0.5, 15.0, 1.0);
            }
            Script {
                cfg: SimConfig {
                    ego: super::EgoParams {
                        aeb: !collide || rng.gen_bool(0.3),
                        ..cfg.ego
                    },
                    ..cfg
                },
                scene: base_scene(ego_v, adv0, ind0),
                adversary: adv,
                independent: ActorPlan::constant(k, 2 * outer, 0.0),
                cut_in_t: Some(step_at(&cfg, t0) as f64 * cfg.decision_dt),
            }
        }
        ScenarioKind::SafeTraffic => {
            let adv0 = Start {
                x: rng.gen_range(50.0..70.0),
                y: road.lane_y(adj),
                v: ego_v + 2.0,
            };
            let ind0 = Start {
                x: rng.gen_range(-60.0..-40.0),
                y: road.lane_y(outer),
                v: ego_v,
            };
            let mut adv = ActorPlan::constant(k, 2 * adj, 0.5);
            let t_change = rng.gen_range(3.0..6.0);
            lane_change(&cfg, &mut adv, t_change, 2 * ego_lane);
            let t_back = t_change + rng.gen_range(4.0..6.0);
            lane_change(&cfg, &mut adv, t_back, 2 * adj);
            let mut ind = ActorPlan::constant(k, 2 * outer, 0.0);
            lane_change(&cfg, &mut ind, rng.gen_range(2.0..8.0), 2 * adj);
            Script {
                cfg,
                scene: base_scene(ego_v, adv0, ind0),
                adversary: adv,
                independent: ind,
                cut_in_t: Some(step_at(&cfg, t_change) as f64 * cfg.decision_dt),
            }
        }
        ScenarioKind::EgoRearEnd => {
            let adv0 = Start {
                x: rng.gen_range(18.0..30.0),
                y: road.lane_y(ego_lane),
                v: ego_v,
            };
            let ind0 = Start {
                x: rng.gen_range(-30.0..30.0),
                y: road.lane_y(adj),
                v: ego_v,
            };
            let mut adv = ActorPlan::constant(k, 2 * ego_lane, 0.0);
            let t_brake = rng.gen_range(5.0..8.0);
            set_accel(&cfg, &mut adv, t_brake, 15.0, rng.gen_range(-9.0..-7.0));
            Script {
                cfg: SimConfig {
                    ego: super::EgoParams {
                        aeb: false,
                        headway: rng.gen_range(0.6..1.0),
                        ..cfg.ego
                    },
                    ..cfg
                },
                scene: base_scene(ego_v, adv0, ind0),
                adversary: adv,
                independent: ActorPlan::constant(k, 2 * adj, 0.0),
                cut_in_t: None,
            }
        }
    }
}

fn nominal(kind: ScenarioKind) -> Script {
    draw(kind, &mut StdRng::seed_from_u64(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_holds_its_truth_for_many_seeds() {
        for kind in ScenarioKind::ALL {
            for seed in 0..12 {
                let log = simulate_scenario(kind, seed);
                let t = &log.truth;
                match kind {
                    ScenarioKind::CutInCollision => {
                        assert_eq!(t.collision_ids, Some((0, 1)), "{kind:?} {seed}");
                        assert_eq!(t.at_fault, "other");
                        assert!(t.collision_t.unwrap() >= t.cut_in_t.unwrap() + 3.0);
                    }
                    ScenarioKind::EgoRearEnd => {
                        assert_eq!(t.collision_ids, Some((0, 1)));
                        assert_eq!(t.at_fault_id, Some(0));
                    }
                    ScenarioKind::NearMiss => {
                        assert!(t.collision_t.is_none() && t.min_gap < 1.5 && t.min_gap > 0.0)
                    }
                    ScenarioKind::SafeTraffic => {
                        assert!(t.collision_t.is_none() && t.min_gap > 8.0)
                    }
                }
                let (t0, t1) = log.frame.time_range();
                assert_eq!(t0, 0.0);
                assert!((8.0..=15.0 + 1e-9).contains(&t1), "{kind:?} {seed}: {t1}");
                assert_eq!(log.frame.ego_id(), Some(0));
                if let Some(tc) = t.collision_t {
                    assert!((t1 - tc).abs() < 1e-9);
                }
            }
        }
    }
}
