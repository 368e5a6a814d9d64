//! Scripted training families over the wide behaviour space ([`BehaviourSpace`]): abrupt
//! cut-ins, cut-ins then braking, "pushed" cut-ins (the adversary's own leader brakes and it
//! escapes into the ego's lane), inattentive-ego rear-ends (free flow and congestion), and the
//! negatives that look like them — near misses of each, close passes, and ordinary traffic with
//! ego lane changes and stop-and-go following. Sizes, lateral speeds, ego speeds, lane widths and
//! sample rates are drawn per log. The classic [`super::scenario`] kinds (sample logs, scan
//! evaluation) are untouched.
//!
//! Like the classic kinds, a draw that does not show its family's defining property is rejected
//! and the next draw of the seed's stream is taken; after [`MAX_DRAWS`] a seed yields nothing.

use super::control::EgoParams;
use super::space::{pick, BehaviourSpace};
use super::tune::ActorTune;
use super::world::{
    rollout_in_traffic, ActorPlan, Ambient, Recorder, RolloutResult, Scene, SimConfig, Start,
    ADVERSARY,
};
use mlcp_frame::TrajectoryFrame;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

impl BehaviourSpace {
    /// Scripted paths of `family` for `generate --scenarios N`.
    pub fn paths_of(&self, family: Family, scenarios: usize) -> usize {
        let scale = match family {
            Family::LateralSafe => self.lateral_safe_scale,
            Family::Dense => self.dense_scale,
            Family::SeveralAdversaries | Family::NearMissSeveral => self.several_scale,
            _ => self.scale,
        };
        (scale * scenarios as f64).round() as usize
    }
}

/// The wide training families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    CutIn,
    CutInBrake,
    PushedCutIn,
    EgoRearEnd,
    NearMissCutIn,
    NearMissRearEnd,
    ClosePass,
    Ordinary,
    LateralSafe,
    Dense,
    SeveralAdversaries,
    NearMissSeveral,
}

impl Family {
    /// Every family, in seed order: a new family goes at the end, so that the others keep
    /// their seeds (`ce::families::FAMILY_SEED_BASE`).
    pub const ALL: [Family; 12] = [
        Family::CutIn,
        Family::CutInBrake,
        Family::PushedCutIn,
        Family::EgoRearEnd,
        Family::NearMissCutIn,
        Family::NearMissRearEnd,
        Family::ClosePass,
        Family::Ordinary,
        Family::LateralSafe,
        Family::Dense,
        Family::SeveralAdversaries,
        Family::NearMissSeveral,
    ];

    /// Snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            Family::CutIn => "cut_in",
            Family::CutInBrake => "cut_in_brake",
            Family::PushedCutIn => "pushed_cut_in",
            Family::EgoRearEnd => "ego_rear_end",
            Family::NearMissCutIn => "near_miss_cut_in",
            Family::NearMissRearEnd => "near_miss_rear_end",
            Family::ClosePass => "close_pass",
            Family::Ordinary => "ordinary",
            Family::LateralSafe => "lateral_safe",
            Family::Dense => "dense",
            Family::SeveralAdversaries => "several_adversaries",
            Family::NearMissSeveral => "near_miss_several",
        }
    }

    /// True for the families that end in an ego–adversary collision.
    pub fn collides(self) -> bool {
        matches!(
            self,
            Family::CutIn
                | Family::CutInBrake
                | Family::PushedCutIn
                | Family::EgoRearEnd
                | Family::SeveralAdversaries
        )
    }
}

/// One simulated family log: the frame (actor 0 ego, 1 adversary, 2 third vehicle), the
/// ego–adversary contact time, and the smallest ego–adversary gap with its time.
#[derive(Clone, Debug)]
pub struct FamilyLog {
    pub family: Family,
    pub frame: TrajectoryFrame,
    pub collision_t: Option<f64>,
    pub min_gap: f64,
    pub min_gap_t: f64,
}

/// Draws per seed before a seed gives up.
pub const MAX_DRAWS: usize = 400;

/// The earliest accepted contact, s: a 2 s window ending 1 s before it must exist, with margin.
const MIN_CONTACT_T: f64 = 3.5;

struct Script {
    cfg: SimConfig,
    scene: Scene,
    adversary: ActorPlan,
    independent: ActorPlan,
    /// When the defining manoeuvre starts (a contact or closest approach must come after).
    start_t: f64,
    /// The smallest ego–adversary gap, m, a negative of the ordinary kinds may come to.
    min_clear: f64,
    /// The surrounding traffic (dense scenes and background traffic; empty otherwise).
    traffic: Vec<Ambient>,
}

/// Simulates a seeded draw of `family` from `space`; None when no draw of the seed's stream
/// shows the family's property within [`MAX_DRAWS`].
pub fn simulate_family(family: Family, seed: u64, space: &BehaviourSpace) -> Option<FamilyLog> {
    let salt = (family as u64 + 1).wrapping_mul(0xA076_1D64_78BD_642F);
    let mut rng = StdRng::seed_from_u64(seed ^ salt);
    for _ in 0..MAX_DRAWS {
        let s = draw(family, space, &mut rng);
        let (cfg, scene, traffic) = (&s.cfg, &s.scene, &s.traffic[..]);
        let r = rollout_in_traffic(cfg, scene, &s.adversary, &s.independent, traffic, None);
        if accept(family, space, &s, &r) {
            let mut rec = Recorder::for_config(cfg);
            let plans = (&s.adversary, &s.independent);
            rollout_in_traffic(cfg, scene, plans.0, plans.1, traffic, Some(&mut rec));
            let frame = super::record::to_frame(&rec).ok()?;
            return Some(FamilyLog {
                family,
                frame,
                collision_t: r.collision.map(|c| c.t),
                min_gap: r.min_gap_adversary,
                min_gap_t: r.min_gap_t,
            });
        }
    }
    None
}

fn accept(family: Family, space: &BehaviourSpace, s: &Script, r: &RolloutResult) -> bool {
    let hit = r
        .collision
        .is_some_and(|c| c.is_ego_with(ADVERSARY) && c.t >= MIN_CONTACT_T.max(s.start_t + 0.2));
    let near = r.collision.is_none()
        && r.min_gap_t > s.start_t
        && (space.near_miss_gap[0]..=space.near_miss_gap[1]).contains(&r.min_gap_adversary);
    match family {
        f if f.collides() => hit,
        Family::NearMissCutIn | Family::NearMissRearEnd | Family::NearMissSeveral => near,
        Family::ClosePass => {
            r.collision.is_none()
                && r.min_gap_t > s.start_t
                && (0.1..1.0).contains(&r.min_gap_adversary)
        }
        _ => {
            r.collision.is_none()
                && r.off_road.is_none()
                && r.min_gap_adversary > s.min_clear
                && r.min_gap_traffic > s.min_clear.min(DENSE_CLEAR)
        }
    }
}

/// The smallest gap, m, ordinary traffic comes to (a close pass's is below 1 m).
const ORDINARY_CLEAR: f64 = 1.5;

/// Lanes: the ego in lane 2 of 5; the adversary's adjacent lane and the one beyond it.
fn lanes(rng: &mut StdRng) -> (usize, usize, usize) {
    if rng.gen_bool(0.5) {
        (2, 3, 4)
    } else {
        (2, 1, 0)
    }
}

/// The simulator settings of one draw: 15 s at 0.5 s decision steps, a drawn lane width, sample
/// rate (integration step 0.05 s, finer for rates above 20 Hz) and actors.
fn base_cfg(space: &BehaviourSpace, rng: &mut StdRng, ego_v: f64) -> SimConfig {
    let hz = space.rate(rng);
    let mut cfg = SimConfig {
        decision_dt: 0.5,
        duration: 15.0,
        record_hz: hz,
        dt: (1.0 / hz).min(0.05),
        actors: space.actors(rng),
        ..SimConfig::default()
    };
    cfg.road.lane_width = pick(rng, space.lane_width);
    cfg.ego.set_speed = ego_v.max(1.0);
    cfg.ego.aeb = rng.gen_bool(0.5);
    cfg
}

/// With probability `leader_share` (no draw at 0), makes the third vehicle (`scene.independent`
/// and its `plan`) the adversary's leader: 8–40 m ahead of it in its lane `lane`, at its speed
/// −1…+2 m/s, holding its speed or easing off and on at under 1.5 m/s² (never the hard braking
/// of a pushed cut-in).
fn maybe_leader(
    space: &BehaviourSpace,
    rng: &mut StdRng,
    cfg: &SimConfig,
    lane: usize,
    scene: &mut Scene,
    plan: &mut ActorPlan,
) {
    if !(space.leader_share > 0.0 && rng.gen_bool(space.leader_share)) {
        return;
    }
    let adversary = scene.adversary;
    let gap = pick(rng, [8.0, 40.0]);
    let x = adversary.x + 0.5 * (len(cfg, 1) + len(cfg, 2)) + gap;
    let v = (adversary.v + pick(rng, [-1.0, 2.0])).max(0.0);
    *plan = ActorPlan::constant(cfg.decision_steps(), 2 * lane, 0.0);
    if rng.gen_bool(0.5) {
        let t = pick(rng, [1.0, 10.0]);
        let d = pick(rng, [1.0, 3.0]);
        from(cfg, plan, t, None, Some(-pick(rng, [0.3, 1.5])));
        from(cfg, plan, t + d, None, Some(pick(rng, [0.0, 1.0])));
        from(cfg, plan, t + 2.0 * d, None, Some(0.0));
    }
    scene.independent = start(cfg, lane, x, v);
}

fn len(cfg: &SimConfig, i: usize) -> f64 {
    cfg.params(i).length
}

fn start(cfg: &SimConfig, lane: usize, x: f64, v: f64) -> Start {
    Start {
        x,
        y: cfg.road.lane_y(lane),
        v: v.max(0.0),
    }
}

fn step_at(cfg: &SimConfig, t: f64) -> usize {
    ((t / cfg.decision_dt).floor() as usize).min(cfg.decision_steps() - 1)
}

fn from(cfg: &SimConfig, plan: &mut ActorPlan, t: f64, cell: Option<usize>, accel: Option<f64>) {
    let k0 = step_at(cfg, t);
    for k in k0..plan.len() {
        if let Some(c) = cell {
            plan.cells[k] = c;
        }
        if let Some(a) = accel {
            plan.accel[k] = a;
        }
    }
}

fn draw(family: Family, space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let mut s = draw_script(family, space, rng);
    // Background traffic on a share of the logs (no draw at a share of 0).
    if family != Family::Dense && space.traffic_share > 0.0 && rng.gen_bool(space.traffic_share) {
        let placed = scripted_spots(&s);
        let ego_lane = s.cfg.road.lane_of_y(s.scene.ego.y);
        let ego_v = s.scene.ego.v;
        let lane_v = lane_speeds(space, rng, &s.cfg, ego_lane, ego_v, &s.scene);
        s.traffic = fill_traffic(space, rng, &s.cfg, placed, &lane_v, BACKGROUND_ROOM);
    }
    s
}

fn draw_script(family: Family, space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    match family {
        Family::CutIn | Family::CutInBrake | Family::PushedCutIn => cut_in(family, space, rng),
        Family::NearMissCutIn => {
            let f = [Family::CutIn, Family::CutInBrake, Family::PushedCutIn][rng.gen_range(0..3)];
            let mut s = cut_in(f, space, rng);
            s.cfg.ego.aeb = rng.gen_bool(0.7);
            s
        }
        Family::EgoRearEnd => rear_end(space, rng, false),
        Family::NearMissRearEnd => rear_end(space, rng, true),
        Family::ClosePass => close_pass(space, rng),
        Family::Ordinary => ordinary(space, rng),
        Family::LateralSafe => lateral_safe(space, rng),
        Family::Dense => dense(space, rng),
        Family::SeveralAdversaries => several(space, rng),
        Family::NearMissSeveral => {
            let mut s = several(space, rng);
            s.cfg.ego.aeb = rng.gen_bool(0.7);
            s
        }
    }
}

/// Several adversaries: the third vehicle acts too, and the adversary's cut-in decides the
/// outcome (a collision, or a near miss in [`Family::NearMissSeveral`]). Three kinds, drawn
/// evenly:
/// - **two cut-ins from both sides**: the third vehicle cuts in from the ego's other side
///   1–4 s before the adversary (at 1 m/s or more sideways), 8–25 m ahead of the ego, and
///   the ego slows for it;
/// - **a line of cut-ins**: the same from the adversary's own lane, ahead of it (two cars
///   merging one after the other);
/// - **a braking leader and a cut-in into the gap**: the third vehicle leads the ego and
///   brakes at 1–4 m/s² for 1–4 s around the time the adversary cuts in between them; the
///   adversary brakes behind it.
///
/// The adversary's gap, speed, timing and lateral speed come from the cut-in ranges.
fn several(space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = pick(rng, space.ego_speed);
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, _) = lanes(rng);
    let other = if adj > ego_lane {
        ego_lane - 1
    } else {
        ego_lane + 1
    };
    let k = cfg.decision_steps();
    let (l0, l1, l2) = (len(&cfg, 0), len(&cfg, 1), len(&cfg, 2));
    let adv_v = (ego_v + pick(rng, space.cut_in_dv)).max(1.0);
    let t0 = pick(rng, space.start_t);
    let gap = pick(rng, space.cut_in_gap);
    let centre = 0.5 * (l0 + l1) + gap;
    let adv_x = centre - (adv_v - ego_v) * t0;
    let mut adv = ActorPlan::constant(k, 2 * adj, 0.0);
    from(&cfg, &mut adv, t0, Some(2 * ego_lane), None);
    let kind = rng.gen_range(0..3);
    let (independent, ind) = if kind < 2 {
        // The first cut-in, 8–25 m (bumper gap) ahead of the ego when it starts.
        let lane = if kind == 0 { other } else { adj };
        let t1 = (t0 - pick(rng, [1.0, 4.0])).max(0.5);
        // At 1 m/s or more, so that the first lane change is well under way at the second.
        cfg.actors[2].lat_speed = Some(pick(rng, [1.0, space.lat_speed[1].max(1.0)]));
        let mut v = (ego_v + pick(rng, [-2.0, 3.0])).max(1.0);
        let room = pick(rng, [8.0, 25.0]);
        let mut x = 0.5 * (l0 + l2) + room - (v - ego_v) * t1;
        if kind == 1 {
            // Ahead of the adversary in its lane and pulling away from it.
            v = v.max(adv_v + pick(rng, [0.0, 2.0]));
            x = x.max(adv_x + 0.5 * (l1 + l2) + pick(rng, [4.0, 15.0]));
        }
        let mut plan = ActorPlan::constant(k, 2 * lane, 0.0);
        from(&cfg, &mut plan, t1, Some(2 * ego_lane), None);
        (start(&cfg, lane, x, v), plan)
    } else {
        // The leader, far enough ahead for the adversary to fit into the gap.
        let h = pick(rng, space.headway).max(1.0);
        cfg.ego.headway = h;
        let x = (0.5 * (l0 + l2) + h * ego_v + cfg.ego.min_gap)
            .max(centre + 0.5 * (l1 + l2) + pick(rng, [3.0, 15.0]));
        let mut plan = ActorPlan::constant(k, 2 * ego_lane, 0.0);
        let tb = (t0 + pick(rng, [-1.0, 1.0])).max(0.5);
        let hold = pick(rng, [1.0, 4.0]);
        from(&cfg, &mut plan, tb, None, Some(-pick(rng, [1.0, 4.0])));
        from(&cfg, &mut plan, tb + hold, None, Some(0.0));
        let ta = t0 + pick(rng, space.reaction).min(1.5);
        from(&cfg, &mut adv, ta, None, Some(-pick(rng, space.brake)));
        (start(&cfg, ego_lane, x, ego_v), plan)
    };
    let scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: start(&cfg, adj, adv_x, adv_v),
        independent,
    };
    Script {
        cfg,
        scene,
        adversary: adv,
        independent: ind,
        start_t: step_at(&cfg, t0) as f64 * cfg.decision_dt,
        min_clear: ORDINARY_CLEAR,
        traffic: Vec::new(),
    }
}

/// A cut-in from the adjacent lane with a drawn gap, relative speed and lateral speed; with
/// braking after it (`CutInBrake`), or forced by its own leader braking (`PushedCutIn`).
fn cut_in(family: Family, space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = pick(rng, space.ego_speed);
    let cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, _) = lanes(rng);
    let k = cfg.decision_steps();
    let adv_v = (ego_v + pick(rng, space.cut_in_dv)).max(1.0);
    let mut t0 = pick(rng, space.start_t);
    let gap = pick(rng, space.cut_in_gap);
    let mut adv = ActorPlan::constant(k, 2 * adj, 0.0);
    let mut ind = ActorPlan::constant(k, 2 * adj, 0.0);
    // The third vehicle: the adversary's leader (pushed cut-ins) or far behind in its lane.
    let mut ind_x = -60.0;
    if family == Family::PushedCutIn {
        let tb = t0;
        t0 = tb + pick(rng, space.reaction).min(1.5);
        from(
            &cfg,
            &mut ind,
            tb,
            None,
            Some(-pick(rng, [5.0, space.brake[1].max(5.0)])),
        );
        ind_x = f64::NAN;
    }
    let centre = 0.5 * (len(&cfg, 0) + len(&cfg, 1)) + gap;
    let adv_x = centre - (adv_v - ego_v) * t0;
    if ind_x.is_nan() {
        ind_x = adv_x + 0.5 * (len(&cfg, 1) + len(&cfg, 2)) + pick(rng, [4.0, 25.0]);
    }
    from(&cfg, &mut adv, t0, Some(2 * ego_lane), None);
    if family == Family::CutInBrake {
        let tb = t0 + pick(rng, space.reaction);
        from(&cfg, &mut adv, tb, None, Some(-pick(rng, space.brake)));
    }
    let mut scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: start(&cfg, adj, adv_x, adv_v),
        independent: start(&cfg, adj, ind_x, adv_v),
    };
    if family != Family::PushedCutIn {
        maybe_leader(space, rng, &cfg, adj, &mut scene, &mut ind);
    }
    Script {
        cfg,
        scene,
        adversary: adv,
        independent: ind,
        start_t: step_at(&cfg, t0) as f64 * cfg.decision_dt,
        min_clear: ORDINARY_CLEAR,
        traffic: Vec::new(),
    }
}

/// An ego behind a leader that brakes; the ego looks away (`inattentive`) around the braking and
/// either never looks back (collisions) or reacts late (near misses, AEB on or off).
fn rear_end(space: &BehaviourSpace, rng: &mut StdRng, near_miss: bool) -> Script {
    let congested = rng.gen_bool(space.congestion_share);
    let ego_v = pick(
        rng,
        if congested {
            [
                space.congestion_speed[0].max(3.0),
                space.congestion_speed[1],
            ]
        } else {
            space.ego_speed
        },
    );
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, _) = lanes(rng);
    let k = cfg.decision_steps();
    let h = pick(rng, space.headway);
    cfg.ego.headway = h;
    let tb = pick(rng, space.start_t);
    let look_away = tb - pick(rng, [0.0, 2.0]);
    let back = if near_miss || rng.gen_bool(0.4) {
        tb + pick(rng, [0.3, 4.0])
    } else {
        f64::INFINITY
    };
    cfg.ego_script.inattentive = Some((look_away, back));
    cfg.ego.aeb = near_miss && rng.gen_bool(0.6);
    let gap = h * ego_v + cfg.ego.min_gap;
    let lead_x = 0.5 * (len(&cfg, 0) + len(&cfg, 1)) + gap;
    let mut adv = ActorPlan::constant(k, 2 * ego_lane, 0.0);
    let hold = pick(rng, [1.0, 8.0]);
    from(&cfg, &mut adv, tb, None, Some(-pick(rng, space.brake)));
    from(&cfg, &mut adv, tb + hold, None, Some(0.0));
    let ind_x = pick(rng, [-30.0, 30.0]);
    let scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: start(&cfg, ego_lane, lead_x, ego_v),
        independent: start(&cfg, adj, ind_x, ego_v),
    };
    Script {
        cfg,
        scene,
        adversary: adv,
        independent: ActorPlan::constant(k, 2 * adj, 0.0),
        start_t: tb,
        min_clear: ORDINARY_CLEAR,
        traffic: Vec::new(),
    }
}

/// A vehicle in the next lane drifts slowly towards the ego and is passed (or passes) with a
/// small side clearance.
fn close_pass(space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = pick(rng, space.ego_speed);
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, _) = lanes(rng);
    let k = cfg.decision_steps();
    let dv = pick(rng, [1.5, 6.0]) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let t_side = pick(rng, [6.0, 12.0]);
    let adv_x = -dv * t_side;
    let (we, wa) = (cfg.params(0).width, cfg.params(1).width);
    let clearance = pick(rng, space.close_pass_clearance);
    let toward = if adj > ego_lane { 1.0 } else { -1.0 };
    let y = cfg.road.lane_y(ego_lane) + toward * (0.5 * (we + wa) + clearance);
    let t_drift = pick(rng, [1.0, (t_side - 2.0).max(1.5)]);
    cfg.actors[1].lat_speed = Some(pick(rng, space.close_pass_speed));
    cfg.actors[1].drift = Some((t_drift, y));
    let mut scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: start(&cfg, adj, adv_x, (ego_v + dv).max(0.0)),
        independent: start(&cfg, adj, adv_x - 40.0, ego_v + dv),
    };
    let mut ind = ActorPlan::constant(k, 2 * adj, 0.0);
    maybe_leader(space, rng, &cfg, adj, &mut scene, &mut ind);
    Script {
        cfg,
        scene,
        adversary: ActorPlan::constant(k, 2 * adj, 0.0),
        independent: ind,
        start_t: t_drift,
        min_clear: ORDINARY_CLEAR,
        traffic: Vec::new(),
    }
}

/// An ego speed: from `congestion_speed` with probability `congestion_share`, else from
/// `ego_speed`.
fn free_or_congested_speed(space: &BehaviourSpace, rng: &mut StdRng) -> f64 {
    let congested = rng.gen_bool(space.congestion_share);
    let range = if congested {
        space.congestion_speed
    } else {
        space.ego_speed
    };
    pick(rng, range)
}

/// Ordinary traffic: lane changes into the ego's lane with room to spare, the ego's own lane
/// change into a free lane, or stop-and-go following in congestion.
fn ordinary(space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = free_or_congested_speed(space, rng);
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, outer) = lanes(rng);
    let k = cfg.decision_steps();
    let t0 = pick(rng, space.start_t);
    let mut adv = ActorPlan::constant(k, 2 * adj, 0.0);
    let mut adv0 = start(
        &cfg,
        adj,
        pick(rng, [15.0, 60.0]),
        ego_v + pick(rng, space.ordinary_dv),
    );
    let kind = rng.gen_range(0..3);
    match kind {
        // A slower vehicle (never in the recipe) stays in its lane half the time: overtaken.
        0 if adv0.v < ego_v && rng.gen_bool(0.5) => {}
        0 => from(&cfg, &mut adv, t0, Some(2 * ego_lane), None),
        1 => {
            adv0.x = pick(rng, [-60.0, -25.0]);
            adv0.v = ego_v + pick(rng, [-3.0, 0.0]);
            cfg.ego_script.lane_change = Some((t0, adj));
        }
        _ => {
            // Stop-and-go: the ego follows a leader that slows and speeds up again.
            adv = ActorPlan::constant(k, 2 * ego_lane, 0.0);
            cfg.ego.headway = pick(rng, space.headway).max(1.0);
            adv0 = start(
                &cfg,
                ego_lane,
                0.5 * (len(&cfg, 0) + len(&cfg, 1)) + cfg.ego.headway * ego_v + 3.0,
                ego_v,
            );
            let mut t = t0;
            while t < 15.0 {
                let d = pick(rng, [1.5, 4.0]);
                from(&cfg, &mut adv, t, None, Some(-pick(rng, [1.0, 3.0])));
                from(&cfg, &mut adv, t + d, None, Some(pick(rng, [0.5, 1.5])));
                t += d + pick(rng, [1.5, 4.0]);
            }
        }
    }
    let mut scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: adv0,
        independent: start(&cfg, outer, pick(rng, [-40.0, 40.0]), ego_v),
    };
    let mut ind = ActorPlan::constant(k, 2 * outer, 0.0);
    // Not in stop-and-go, where the adversary leads the ego on a fixed plan.
    if kind < 2 {
        maybe_leader(space, rng, &cfg, adj, &mut scene, &mut ind);
    }
    Script {
        cfg,
        scene,
        adversary: adv,
        independent: ind,
        start_t: 0.0,
        min_clear: ORDINARY_CLEAR,
        traffic: Vec::new(),
    }
}

/// Ordinary traffic with lateral motion at a safe distance, the SUMO-like situations the other
/// negatives lack: the ego drifting sideways inside its lane towards a car beside it (to a side
/// gap of 1–2 m, more than a close pass's), a car changing into the ego's lane well behind it,
/// and the ego changing lanes while a car ahead in the target lane moves on out of it.
fn lateral_safe(space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = pick(rng, space.ego_speed);
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, outer) = lanes(rng);
    let k = cfg.decision_steps();
    let t0 = pick(rng, space.start_t);
    let toward = if adj > ego_lane { 1.0 } else { -1.0 };
    let mut adv = ActorPlan::constant(k, 2 * adj, 0.0);
    let mut adv0 = start(&cfg, adj, 0.0, ego_v);
    let mut min_clear = ORDINARY_CLEAR;
    match rng.gen_range(0..3) {
        0 => {
            // The ego drifts (0.3–1 m/s) towards a car beside it, to a side gap of 1–2 m.
            let (we, wa) = (cfg.params(0).width, cfg.params(1).width);
            let clearance = pick(rng, [1.0, 2.0]);
            let y_adv = cfg.road.lane_y(adj);
            let y = y_adv - toward * (0.5 * (we + wa) + clearance);
            let dv = pick(rng, [-1.0, 1.0]);
            adv0.x = pick(rng, [-6.0, 6.0]) - dv * t0;
            adv0.v = (ego_v + dv).max(0.0);
            cfg.actors[0].lat_speed = Some(pick(rng, [0.3, 1.0]));
            cfg.actors[0].drift = Some((t0, y));
            min_clear = 0.8 * clearance;
        }
        1 => {
            // A car 12–40 m behind in the next lane changes into the ego's lane.
            adv0.x = -pick(rng, [12.0, 40.0]);
            adv0.v = (ego_v + pick(rng, [-2.0, 1.5])).max(0.0);
            from(&cfg, &mut adv, t0, Some(2 * ego_lane), None);
        }
        _ => {
            // The ego changes into the next lane while a car 15–45 m ahead in it moves on out
            // of it, at about the same time.
            adv0.x = pick(rng, [15.0, 45.0]);
            adv0.v = ego_v + pick(rng, [-1.0, 3.0]);
            cfg.ego_script.lane_change = Some((t0, adj));
            from(
                &cfg,
                &mut adv,
                t0 + pick(rng, [-1.0, 1.0]),
                Some(2 * outer),
                None,
            );
        }
    }
    // The third vehicle keeps to the far side of the ego, out of the way.
    let far = if adj > ego_lane {
        ego_lane - 1
    } else {
        ego_lane + 1
    };
    let scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary: adv0,
        independent: start(&cfg, far, pick(rng, [-40.0, 40.0]), ego_v),
    };
    Script {
        cfg,
        scene,
        adversary: adv,
        independent: ActorPlan::constant(k, 2 * far, 0.0),
        start_t: t0,
        min_clear,
        traffic: Vec::new(),
    }
}

/// The smallest gap, m, between the ego and any vehicle of a dense scene: side by side in a
/// narrow lane with a wide neighbour leaves little more than a metre (a close pass's is below 1).
const DENSE_CLEAR: f64 = 1.0;

/// A wander inside the lane for a vehicle of width `w` on lanes of width `lane_w`, with
/// probability one half: amplitude from `space.dense_wander` (at most the room beside it less
/// 0.15 m), period 6–20 s, any phase.
fn wander(
    space: &BehaviourSpace,
    rng: &mut StdRng,
    lane_w: f64,
    w: f64,
) -> Option<(f64, f64, f64)> {
    let room = (0.5 * (lane_w - w) - 0.15).max(0.0);
    let amp = pick(rng, space.dense_wander).min(room);
    let period = pick(rng, [6.0, 20.0]);
    let phase = pick(rng, [0.0, std::f64::consts::TAU]);
    (rng.gen_bool(0.5) && amp > 0.0).then_some((amp, period, phase))
}

/// Extra room, m, background traffic keeps from the scripted actors' starting places (beyond
/// a second of headway), so that it rarely gets in the way of the family's manoeuvre.
const BACKGROUND_ROOM: f64 = 10.0;

/// Lane, starting x and length of the three scripted actors.
fn scripted_spots(s: &Script) -> Vec<(usize, f64, f64)> {
    let starts = [s.scene.ego, s.scene.adversary, s.scene.independent];
    (0..3)
        .map(|i| {
            let lane = s.cfg.road.lane_of_y(starts[i].y);
            (lane, starts[i].x, s.cfg.params(i).length)
        })
        .collect()
}

/// A speed per lane for background traffic: the ego's lane at the ego's speed, the lanes the
/// adversary and the third vehicle start in at theirs, the others `dense_dv` off the ego's.
fn lane_speeds(
    space: &BehaviourSpace,
    rng: &mut StdRng,
    cfg: &SimConfig,
    ego_lane: usize,
    ego_v: f64,
    scene: &Scene,
) -> Vec<f64> {
    let mut v: Vec<f64> = (0..cfg.road.lanes)
        .map(|_| (ego_v + pick(rng, space.dense_dv)).max(0.0))
        .collect();
    for a in [scene.independent, scene.adversary] {
        v[cfg.road.lane_of_y(a.y)] = a.v;
    }
    v[ego_lane] = ego_v;
    v
}

/// `dense_vehicles` vehicles of every class in free spots of the five lanes (90 m behind to
/// 110 m ahead of the ego's start): each has a second of headway (at least 8 m) plus `room` to
/// the scripted actors, and a second to the others, in its lane; a few tries, else it is left
/// out. Each drives near its lane's speed (`lane_v` ± 1 m/s) with the ego's car following, a
/// share (`dense_lane_change`) change lanes when there is room, and half wander in the lane.
fn fill_traffic(
    space: &BehaviourSpace,
    rng: &mut StdRng,
    cfg: &SimConfig,
    mut placed: Vec<(usize, f64, f64)>,
    lane_v: &[f64],
    room: f64,
) -> Vec<Ambient> {
    let n_lanes = cfg.road.lanes;
    let lane_w = cfg.road.lane_width;
    let scripted = placed.len();
    let [lo, hi] = space.dense_vehicles;
    let n = rng.gen_range(lo..=hi.max(lo));
    let mut traffic = Vec::with_capacity(n);
    for _ in 0..n {
        let (length, width) = space.size(rng, false);
        let spot = (0..20).find_map(|_| {
            let lane = rng.gen_range(0..n_lanes);
            let x = pick(rng, [-90.0, 110.0]);
            let headway = lane_v[lane].max(8.0);
            let free = placed.iter().enumerate().all(|(i, &(l, px, pl))| {
                let need = headway + if i < scripted { room } else { 0.0 };
                l != lane || (x - px).abs() - 0.5 * (length + pl) > need
            });
            free.then_some((lane, x))
        });
        let Some((lane, x)) = spot else {
            continue;
        };
        placed.push((lane, x, length));
        let v = (lane_v[lane] + pick(rng, [-1.0, 1.0])).max(0.0);
        let lane_change = if rng.gen_bool(space.dense_lane_change) {
            let to = match lane {
                0 => 1,
                l if l + 1 == n_lanes => l - 1,
                l if rng.gen_bool(0.5) => l - 1,
                l => l + 1,
            };
            Some((pick(rng, [1.0, 12.0]), to))
        } else {
            None
        };
        traffic.push(Ambient {
            start: start(cfg, lane, x, v),
            tune: ActorTune {
                size: Some((length, width)),
                lat_speed: Some(pick(rng, space.lat_speed)),
                drift: None,
                wander: wander(space, rng, lane_w, width),
            },
            follow: EgoParams {
                set_speed: v.max(1.0),
                headway: pick(rng, space.headway).max(0.8),
                aeb: true,
                ..EgoParams::default()
            },
            lane,
            lane_change,
        });
    }
    traffic
}

/// Dense ordinary traffic: every lane has its own speed (the ego's at the ego's, the others
/// `dense_dv` off it) and vehicles that follow one another; the adversary drives beside the ego
/// in the next lane and the third vehicle in the lane on the other side (half the time beside
/// the ego too, else far ahead or behind), passing or being passed; `dense_vehicles` more vehicles of every class fill the five lanes 90 m
/// behind to 110 m ahead, a share of them (`dense_lane_change`) changing lanes when there is
/// room, into the ego's lane too. Vehicles wander sideways inside their lanes, the ego too.
/// The SUMO-like scene the three-actor families lack: many vehicles near the ego, none of
/// them dangerous.
fn dense(space: &BehaviourSpace, rng: &mut StdRng) -> Script {
    let ego_v = free_or_congested_speed(space, rng);
    let mut cfg = base_cfg(space, rng, ego_v);
    let (ego_lane, adj, _) = lanes(rng);
    let far = if adj > ego_lane {
        ego_lane - 1
    } else {
        ego_lane + 1
    };
    let n_lanes = cfg.road.lanes;
    let lane_w = cfg.road.lane_width;
    let lane_v: Vec<f64> = (0..n_lanes)
        .map(|l| {
            if l == ego_lane {
                ego_v
            } else {
                (ego_v + pick(rng, space.dense_dv)).max(0.0)
            }
        })
        .collect();
    for i in 0..3 {
        let w = cfg.params(i).width;
        cfg.actors[i].wander = wander(space, rng, lane_w, w);
    }
    cfg.ego.headway = pick(rng, space.headway).max(0.8);
    let k = cfg.decision_steps();
    // The adversary beside the ego, the third vehicle on the far side: at their lanes' speed,
    // so alongside the ego some time in the log.
    let side = |rng: &mut StdRng, lane: usize| {
        let v = lane_v[lane];
        let t_side = pick(rng, [2.0, 13.0]);
        start(
            &cfg,
            lane,
            -(v - ego_v) * t_side + pick(rng, [-4.0, 4.0]),
            v,
        )
    };
    let adversary = side(rng, adj);
    // A share `dense_far_free` of the scenes (0.5 in the recipe) leave the far side free near
    // the ego (the third vehicle 40–90 m ahead or behind), as in light traffic: otherwise only
    // the positives, whose scripts leave it free, would show a free side. No draw at 0, as in
    // the first dense trials.
    let free = space.dense_far_free;
    let independent = if free <= 0.0 || rng.gen_bool(1.0 - free) {
        side(rng, far)
    } else {
        let ahead = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        start(&cfg, far, ahead * pick(rng, [40.0, 90.0]), lane_v[far])
    };
    let scene = Scene {
        ego: start(&cfg, ego_lane, 0.0, ego_v),
        adversary,
        independent,
    };
    let placed = vec![
        (ego_lane, 0.0, cfg.params(0).length),
        (adj, scene.adversary.x, cfg.params(1).length),
        (far, scene.independent.x, cfg.params(2).length),
    ];
    let traffic = fill_traffic(space, rng, &cfg, placed, &lane_v, 0.0);
    Script {
        cfg,
        scene,
        adversary: ActorPlan::constant(k, 2 * adj, 0.0),
        independent: ActorPlan::constant(k, 2 * far, 0.0),
        start_t: 0.0,
        min_clear: DENSE_CLEAR,
        traffic,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_family_yields_logs_that_show_its_property() {
        let space = BehaviourSpace::default();
        for family in Family::ALL {
            let mut got = 0;
            for seed in 0..8 {
                let Some(log) = simulate_family(family, seed, &space) else {
                    continue;
                };
                got += 1;
                if family.collides() {
                    let t = log.collision_t.expect("a collision");
                    assert!(t >= MIN_CONTACT_T, "{family:?} {seed}: {t}");
                    assert!((log.frame.time_range().1 - t).abs() < 1e-9);
                } else {
                    assert!(log.collision_t.is_none(), "{family:?} {seed}");
                    assert!(log.min_gap > 0.0);
                }
                assert_eq!(log.frame.ego_id(), Some(0));
            }
            assert!(got >= 6, "{family:?}: only {got} of 8 seeds gave a log");
        }
    }

    #[test]
    fn cut_ins_cover_the_lateral_speeds_and_sizes() {
        let space = BehaviourSpace::default();
        let (mut fast, mut long) = (0, 0);
        for seed in 0..16 {
            let log = simulate_family(Family::CutIn, seed, &space).unwrap();
            let adv = log.frame.track(1).unwrap();
            let peak = adv.vy.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            fast += (peak > 1.5) as usize;
            long += (adv.length[0] > 8.0) as usize;
        }
        assert!(fast >= 4 && long >= 2, "fast {fast}, long {long}");
    }

    #[test]
    fn lateral_safe_covers_ego_drift_merges_behind_and_parallel_lane_changes() {
        let space = BehaviourSpace::default();
        let (mut drift, mut behind, mut parallel) = (0, 0, 0);
        for seed in 0..24 {
            let Some(log) = simulate_family(Family::LateralSafe, seed, &space) else {
                continue;
            };
            let (c, g) = (log.collision_t, log.min_gap);
            assert!(
                c.is_none() && g > 0.8,
                "{seed}: contact {c:?}, smallest gap {g}"
            );
            let (ego, adv) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            let n = ego.y.len() - 1;
            let ego_dy = (ego.y[n] - ego.y[0]).abs();
            let adv_dy = (adv.y[n] - adv.y[0]).abs();
            drift += (ego_dy > 0.1 && ego_dy < 1.5 && adv_dy < 0.5) as usize;
            behind += (adv.x[0] < ego.x[0] - 10.0 && adv_dy > 2.5 && ego_dy < 0.5) as usize;
            parallel += (ego_dy > 2.5 && adv_dy > 2.5 && adv.x[0] > ego.x[0]) as usize;
        }
        assert!(
            drift >= 3 && behind >= 3 && parallel >= 3,
            "drift {drift}, behind {behind}, parallel {parallel}"
        );
    }

    #[test]
    fn dense_scenes_have_traffic_side_by_side_lane_changes_and_wander_without_contact() {
        let space = BehaviourSpace::default();
        let (mut logs, mut beside, mut changes, mut wandering, mut many) = (0, 0, 0, 0, 0);
        for seed in 0..24 {
            let Some(log) = simulate_family(Family::Dense, seed, &space) else {
                continue;
            };
            logs += 1;
            assert!(
                log.collision_t.is_none() && log.min_gap > DENSE_CLEAR,
                "{seed}"
            );
            let tracks = log.frame.tracks();
            many += (tracks.len() >= 6) as usize;
            let ego = log.frame.track(0).unwrap();
            let lane_w = 3.0; // the narrowest drawn lane: a bigger |dy| change is a lane change
            for tr in tracks.iter().skip(1) {
                let n = tr.y.len() - 1;
                changes += ((tr.y[n] - tr.y[0]).abs() > 0.8 * lane_w) as usize;
                // Beside the ego (overlapping along the road, one lane over) at some sample.
                let alongside = (0..=n.min(ego.x.len() - 1)).any(|i| {
                    (tr.x[i] - ego.x[i]).abs() < 0.5 * (tr.length[i] + ego.length[i])
                        && (tr.y[i] - ego.y[i]).abs() < 1.5 * lane_w
                });
                beside += alongside as usize;
            }
            // The ego's sideways motion inside its lane: a wander of a few decimetres.
            let (lo, hi) = ego
                .y
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &y| (a.min(y), b.max(y)));
            wandering += (hi - lo > 0.2 && hi - lo < 1.5) as usize;
        }
        assert!(logs >= 20, "only {logs} of 24 seeds gave a dense log");
        assert!(many >= logs / 2, "{many} of {logs} logs with 6+ vehicles");
        assert!(
            beside >= logs,
            "{beside} vehicles beside the ego in {logs} logs"
        );
        assert!(changes >= 5, "{changes} lane changes");
        assert!(wandering >= 3, "{wandering} egos wander");
    }

    #[test]
    fn several_adversaries_act_together_and_the_adversary_decides_the_outcome() {
        let space = BehaviourSpace::default();
        let lane_w = 3.0; // the narrowest drawn lane
        for family in [Family::SeveralAdversaries, Family::NearMissSeveral] {
            let (mut logs, mut second_cut_in, mut braking_leader) = (0, 0, 0);
            for seed in 0..24 {
                let Some(log) = simulate_family(family, seed, &space) else {
                    continue;
                };
                logs += 1;
                match log.collision_t {
                    Some(t) => assert!(family.collides() && t >= MIN_CONTACT_T, "{seed}"),
                    None => assert!(
                        !family.collides()
                            && (space.near_miss_gap[0]..=space.near_miss_gap[1])
                                .contains(&log.min_gap),
                        "{seed}: gap {}",
                        log.min_gap
                    ),
                }
                let ego = log.frame.track(0).unwrap();
                let adv = log.frame.track(1).unwrap();
                let third = log.frame.track(2).unwrap();
                let lane = |y: f64, e: f64| (y - e).abs() < 0.5 * lane_w;
                // The adversary moves over towards the ego (a side-swipe may end its cut-in
                // before it reaches the ego's lane, and a near miss may be an aborted cut-in
                // that the ego passes, e.g. seed 2's 0.35 m): its cut-in decides.
                let (na, ne) = (adv.y.len() - 1, ego.y.len() - 1);
                let toward = |tr: &mlcp_frame::ActorTrack, n: usize| {
                    (tr.y[0] - ego.y[0]).abs() - (tr.y[n] - ego.y[n.min(ne)]).abs()
                };
                assert!(
                    toward(&adv, na) > 0.3,
                    "{seed}: the adversary stays in its lane"
                );
                let n = third.y.len() - 1;
                let started_beside = !lane(third.y[0], ego.y[0]);
                // Moving over towards the ego's lane by a metre or more (a slow lane change
                // may not have ended at the contact).
                if started_beside && toward(&third, n) > 1.0 {
                    second_cut_in += 1;
                } else {
                    // Else the leader in the ego's lane, which slows down.
                    assert!(!started_beside, "{seed}: the third vehicle did nothing");
                    let slowest = third.vx.iter().cloned().fold(f64::MAX, f64::min);
                    assert!(
                        slowest < third.vx[0] - 0.5,
                        "{seed}: the leader never brakes"
                    );
                    braking_leader += 1;
                }
            }
            assert!(logs >= 18, "{family:?}: only {logs} of 24 seeds gave a log");
            assert!(
                second_cut_in >= 4 && braking_leader >= 3,
                "{family:?}: {second_cut_in} second cut-ins, {braking_leader} braking leaders"
            );
        }
    }

    #[test]
    fn background_traffic_joins_every_family_without_changing_what_it_shows() {
        let space = BehaviourSpace {
            traffic_share: 1.0,
            ..BehaviourSpace::default()
        };
        for family in Family::ALL {
            let (mut got, mut busy) = (0, 0);
            for seed in 0..8 {
                let Some(log) = simulate_family(family, seed, &space) else {
                    continue;
                };
                got += 1;
                busy += (log.frame.tracks().len() > 3) as usize;
                // A collision family's contact is still the ego's with the adversary (the
                // rollout stops at the first contact, so none with the traffic came before).
                assert_eq!(
                    log.collision_t.is_some(),
                    family.collides(),
                    "{family:?} {seed}"
                );
            }
            assert!(
                got >= 5,
                "{family:?}: only {got} of 8 seeds gave a log in traffic"
            );
            assert!(
                busy >= got - 1,
                "{family:?}: {busy} of {got} logs have traffic"
            );
        }
        // A share of 0 draws no traffic: the logs keep exactly three actors.
        let none = BehaviourSpace {
            traffic_share: 0.0,
            ..BehaviourSpace::default()
        };
        for seed in 0..4 {
            let plain = simulate_family(Family::CutIn, seed, &none).unwrap();
            assert_eq!(plain.frame.tracks().len(), 3);
        }
    }

    /// Actor 2 drives 8–40 m (bumper to bumper) ahead of actor 1 in its lane at the start.
    fn leads_the_adversary(log: &FamilyLog) -> bool {
        let (adv, ind) = (log.frame.track(1).unwrap(), log.frame.track(2).unwrap());
        let gap = ind.x[0] - adv.x[0] - 0.5 * (adv.length[0] + ind.length[0]);
        (ind.y[0] - adv.y[0]).abs() < 0.5 && (7.9..40.1).contains(&gap)
    }

    #[test]
    fn leader_share_gives_the_adversary_a_leader_that_never_brakes_hard() {
        let mut space = BehaviourSpace::default();
        for family in [Family::Ordinary, Family::ClosePass, Family::CutIn] {
            let at_zero = (0..12)
                .filter_map(|seed| simulate_family(family, seed, &space))
                .filter(leads_the_adversary)
                .count();
            assert_eq!(at_zero, 0, "{family:?} at leader_share 0");
        }
        space.leader_share = 1.0;
        for family in [Family::Ordinary, Family::ClosePass, Family::CutIn] {
            let logs: Vec<FamilyLog> = (0..12)
                .filter_map(|seed| simulate_family(family, seed, &space))
                .collect();
            let led = logs.iter().filter(|l| leads_the_adversary(l)).count();
            // Ordinary stop-and-go (a third of its draws) keeps its third vehicle elsewhere.
            assert!(led * 2 >= logs.len(), "{family:?}: {led} of {}", logs.len());
            for log in logs.iter().filter(|l| leads_the_adversary(l)) {
                let ind = log.frame.track(2).unwrap();
                let hardest = ind.ax.iter().fold(0.0_f64, |m, a| m.min(*a));
                assert!(hardest > -1.6, "{family:?}: the leader brakes at {hardest}");
            }
        }
        assert!(space.invalid().is_none());
        space.leader_share = 1.5;
        assert!(space.invalid().is_some());
    }

    #[test]
    fn ordinary_dv_below_zero_gives_slower_vehicles_that_are_overtaken_or_followed() {
        // The recipe's range: the adjacent-lane vehicle is never slower than the ego.
        let mut space = BehaviourSpace::default();
        // Slower and ahead at the start (the ego's own lane change has a slower one behind).
        let slower = |log: &FamilyLog| {
            let (ego, adv) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            adv.vx[0] < ego.vx[0] - 0.5 && adv.x[0] > ego.x[0]
        };
        let recipe: Vec<FamilyLog> = (0..12)
            .filter_map(|seed| simulate_family(Family::Ordinary, seed, &space))
            .collect();
        let stop_and_go = |log: &FamilyLog| {
            let (ego, adv) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            (adv.y[0] - ego.y[0]).abs() < 0.5
        };
        assert!(!recipe.iter().any(|l| slower(l) && !stop_and_go(l)));
        space.ordinary_dv = [-6.0, -2.0];
        assert!(space.invalid().is_none());
        let (mut overtaken, mut followed) = (0, 0);
        for seed in 0..36 {
            let Some(log) = simulate_family(Family::Ordinary, seed, &space) else {
                continue;
            };
            assert!(log.collision_t.is_none() && log.min_gap > 1.5, "{seed}");
            let (ego, adv) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            let n = ego.x.len() - 1;
            if !slower(&log) || stop_and_go(&log) || (ego.y[n] - ego.y[0]).abs() > 2.5 {
                continue; // stop-and-go or the ego's own lane change
            }
            let adv_dy = (adv.y[n] - adv.y[0]).abs();
            overtaken += (adv_dy < 0.5 && ego.x[n] > adv.x[n]) as usize;
            followed += (adv_dy > 2.5 && ego.x[n] < adv.x[n]) as usize;
        }
        assert!(
            overtaken >= 2 && followed >= 2,
            "overtaken {overtaken}, followed {followed}"
        );
        space.ordinary_dv = [2.0, 1.0];
        assert!(space.invalid().is_some());
    }
}
