//! One rollout of the three-actor world: the ego (ADAS), the adversary and the independent
//! adversary (both following hybrid paths), with exact collision detection at every step.
//!
//! The step loop allocates nothing: states live on the stack and a [`Recorder`] (reused across
//! rollouts) keeps its buffers.

use super::control::{ego_accel, find_leader, steer_at_speed, steer_to, EgoParams, LateralParams};
use super::road::Road;
use super::tune::{actor_params, ActorTune, EgoScript};
use super::vehicle::{VehicleParams, VehicleState};
use crate::frame::{Role, Sample};
use crate::geom::Obb;
use serde::{Deserialize, Serialize};

/// Actor ids in rollouts and recorded frames.
pub const EGO: u64 = 0;
/// The adversary's actor id.
pub const ADVERSARY: u64 = 1;
/// The independent adversary's actor id.
pub const INDEPENDENT: u64 = 2;

/// Everything that defines the simulated world except the initial scene and the plans.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    pub road: Road,
    /// Integration and collision-check step, s (at most 0.05).
    pub dt: f64,
    /// Rollout horizon, s.
    pub duration: f64,
    /// Length of one hybrid-path decision step, s.
    pub decision_dt: f64,
    /// Output sample rate of recorded frames, Hz.
    pub record_hz: f64,
    pub vehicle: VehicleParams,
    pub ego: EgoParams,
    pub lateral: LateralParams,
    /// The adversary moves one lateral cell away from the independent adversary when their
    /// lateral gap drops below this while they are side by side, m (0 disables).
    pub evade_gap: f64,
    /// Per-actor size and lane-change speed (ego, adversary, independent); scripted families
    /// only, not read from the TOML.
    #[serde(skip)]
    pub actors: [ActorTune; 3],
    /// The ego's scripted lane change and inattention; scripted families only.
    #[serde(skip)]
    pub ego_script: EgoScript,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            road: Road::default(),
            dt: 0.05,
            duration: 10.0,
            decision_dt: 1.0,
            record_hz: 20.0,
            vehicle: VehicleParams::default(),
            ego: EgoParams::default(),
            lateral: LateralParams::default(),
            evade_gap: 0.6,
            actors: [ActorTune::default(); 3],
            ego_script: EgoScript::default(),
        }
    }
}

impl SimConfig {
    /// Number of integration steps in the horizon.
    pub fn n_steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Number of decision steps of a hybrid path over the horizon.
    pub fn decision_steps(&self) -> usize {
        ((self.duration / self.decision_dt).ceil() as usize).max(1)
    }

    /// The vehicle parameters of actor `i` (0 ego, 1 adversary, 2 independent).
    pub fn params(&self, i: usize) -> VehicleParams {
        actor_params(&self.vehicle, &self.actors[i])
    }

    /// Steering of actor `i` towards lateral position `y`: the shared controller, or the
    /// actor's own lane-change speed when it has one.
    #[inline]
    fn steer(&self, i: usize, s: &VehicleState, p: &VehicleParams, y: f64) -> f64 {
        match self.actors[i].lat_speed {
            Some(v) => steer_at_speed(s, p, &self.lateral, v, y),
            None => steer_to(s, p, &self.lateral, y),
        }
    }

    /// Integration steps between recorded samples.
    pub fn record_every(&self) -> usize {
        ((1.0 / (self.record_hz * self.dt)).round() as usize).max(1)
    }
}

/// Initial position and speed of one actor (heading along +x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Start {
    pub x: f64,
    pub y: f64,
    pub v: f64,
}

/// Initial conditions of the three actors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub ego: Start,
    pub adversary: Start,
    pub independent: Start,
}

/// A hybrid path: per decision step a target lateral grid cell and a longitudinal acceleration.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct ActorPlan {
    pub cells: Vec<usize>,
    pub accel: Vec<f64>,
}

impl ActorPlan {
    /// A plan that holds lateral cell `cell` at constant acceleration `accel` for `steps` steps.
    pub fn constant(steps: usize, cell: usize, accel: f64) -> Self {
        ActorPlan {
            cells: vec![cell; steps],
            accel: vec![accel; steps],
        }
    }

    /// Number of decision steps.
    pub fn len(&self) -> usize {
        self.cells.len().min(self.accel.len())
    }

    /// True when the plan has no steps.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    #[inline]
    fn at(&self, k: usize) -> (usize, f64) {
        let k = k.min(self.len().saturating_sub(1));
        (
            self.cells.get(k).copied().unwrap_or(0),
            self.accel.get(k).copied().unwrap_or(0.0),
        )
    }
}

/// The first contact between two actors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    pub t: f64,
    /// The two actor ids, smaller first.
    pub a: u64,
    pub b: u64,
}

impl Collision {
    /// True when this is the contact between the ego and `id`.
    pub fn is_ego_with(&self, id: u64) -> bool {
        self.a == EGO && self.b == id
    }
}

/// What a rollout found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutResult {
    /// The first collision (the rollout stops there).
    pub collision: Option<Collision>,
    /// Smallest gap between the ego and the adversary, m (0 on contact).
    pub min_gap_adversary: f64,
    /// Time at which that smallest gap was reached, s.
    pub min_gap_t: f64,
    /// Smallest "proximity" gap + 0.5 |dy| between ego and adversary (0 on contact), m: unlike the
    /// gap it keeps falling as the adversary moves laterally towards the ego, which gives a
    /// search a graded signal.
    pub min_proximity: f64,
    /// Time average of that proximity over the rollout, m.
    pub mean_proximity: f64,
    /// First actor whose centre left the road, with the time.
    pub off_road: Option<(u64, f64)>,
    /// Time of the last simulated step, s.
    pub t_end: f64,
    /// Integration steps simulated.
    pub steps: usize,
}

/// Reusable buffers for recorded samples, one per actor.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    pub tracks: [Vec<Sample>; 3],
}

impl Recorder {
    /// A recorder with room for a whole rollout of `cfg`.
    pub fn for_config(cfg: &SimConfig) -> Self {
        let n = cfg.n_steps() / cfg.record_every() + 2;
        Recorder {
            tracks: std::array::from_fn(|_| Vec::with_capacity(n)),
        }
    }

    fn clear(&mut self) {
        self.tracks.iter_mut().for_each(Vec::clear);
    }

    fn push(&mut self, t: f64, states: &[VehicleState; 3], ps: &[VehicleParams; 3]) {
        for (id, (s, track)) in states.iter().zip(self.tracks.iter_mut()).enumerate() {
            let p = &ps[id];
            track.push(Sample {
                t,
                actor_id: id as u64,
                role: if id == 0 { Role::Ego } else { Role::Other },
                x: s.x,
                y: s.y,
                yaw: s.yaw,
                vx: s.vx,
                vy: s.vy,
                ax: s.ax,
                ay: s.ay,
                length: p.length,
                width: p.width,
            });
        }
    }
}

#[inline]
fn obb(s: &VehicleState, p: &VehicleParams) -> Obb {
    Obb::new(s.x, s.y, s.yaw, p.length, p.width)
}

const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

fn first_contact(states: &[VehicleState; 3], ps: &[VehicleParams; 3]) -> Option<(u64, u64)> {
    // Circumscribed circles first, exact SAT only when they meet.
    PAIRS
        .iter()
        .find(|&&(i, j)| {
            let (dx, dy) = (states[j].x - states[i].x, states[j].y - states[i].y);
            let reach = 0.5 * (ps[i].length.hypot(ps[i].width) + ps[j].length.hypot(ps[j].width));
            dx * dx + dy * dy <= reach * reach
                && obb(&states[i], &ps[i]).overlaps(&obb(&states[j], &ps[j]))
        })
        .map(|&(i, j)| (i as u64, j as u64))
}

/// Gap between ego and adversary: exact SAT separation when near, else a centre-distance bound.
#[inline]
fn ego_adversary_gap(states: &[VehicleState; 3], ps: &[VehicleParams; 3]) -> f64 {
    let (e, a) = (&states[0], &states[1]);
    let (dx, dy) = (a.x - e.x, a.y - e.y);
    let diag = 0.5 * (ps[0].length.hypot(ps[0].width) + ps[1].length.hypot(ps[1].width));
    let far = diag + 5.0;
    if dx * dx + dy * dy > far * far {
        (dx * dx + dy * dy).sqrt() - diag
    } else {
        obb(e, &ps[0]).gap(&obb(a, &ps[1]))
    }
}

/// Lateral target of the adversary: its plan's cell, moved one cell away from the independent
/// adversary when that one squeezes it from the side.
#[inline]
fn adversary_target(
    cfg: &SimConfig,
    ps: &[VehicleParams; 3],
    adv: &VehicleState,
    ind: &VehicleState,
    cell: usize,
) -> f64 {
    let mut j = cell as i64;
    let side_by_side = (ind.x - adv.x).abs() < 0.5 * (ps[1].length + ps[2].length) + 1.0;
    let lat_gap = (ind.y - adv.y).abs() - 0.5 * (ps[1].width + ps[2].width);
    if cfg.evade_gap > 0.0 && side_by_side && lat_gap < cfg.evade_gap {
        let away = if adv.y >= ind.y { 1 } else { -1 };
        j = cfg.road.cell_of_y(adv.y) as i64 + away;
    }
    let j = j.clamp(0, cfg.road.lateral_cells() as i64 - 1) as usize;
    cfg.road.cell_y(j)
}

/// Simulates one rollout from `scene` with the two hybrid paths; records 20 Hz-style samples into
/// `rec` when given. Stops at the first collision (the frame ends there).
pub fn rollout(
    cfg: &SimConfig,
    scene: &Scene,
    adversary: &ActorPlan,
    independent: &ActorPlan,
    mut rec: Option<&mut Recorder>,
) -> RolloutResult {
    let ps = [cfg.params(0), cfg.params(1), cfg.params(2)];
    let p = &ps;
    let ego_lane = cfg.road.lane_of_y(scene.ego.y);
    let mut st = [scene.ego, scene.adversary, scene.independent]
        .map(|s| VehicleState::straight(s.x, s.y, s.v));
    if let Some(r) = rec.as_deref_mut() {
        r.clear();
    }
    let n = cfg.n_steps();
    let every = cfg.record_every();
    let steps_per_decision = ((cfg.decision_dt / cfg.dt).round() as usize).max(1);
    let mut out = RolloutResult {
        collision: None,
        min_gap_adversary: f64::INFINITY,
        min_gap_t: 0.0,
        min_proximity: f64::INFINITY,
        mean_proximity: 0.0,
        off_road: None,
        t_end: 0.0,
        steps: 0,
    };
    for step in 0..=n {
        let t = step as f64 * cfg.dt;
        out.t_end = t;
        out.steps = step;
        let contact = first_contact(&st, p);
        if let Some(r) = rec.as_deref_mut() {
            if step % every == 0 || contact.is_some() {
                r.push(t, &st, p);
            }
        }
        let gap = if contact.is_some_and(|c| c == (0, 1)) {
            0.0
        } else {
            ego_adversary_gap(&st, p)
        };
        let prox = if gap == 0.0 {
            0.0
        } else {
            gap + 0.5 * (st[1].y - st[0].y).abs()
        };
        out.min_proximity = out.min_proximity.min(prox);
        out.mean_proximity += prox;
        if gap < out.min_gap_adversary {
            out.min_gap_adversary = gap;
            out.min_gap_t = t;
        }
        if out.off_road.is_none() {
            if let Some(i) = (0..3).find(|&i| cfg.road.off_road(st[i].y)) {
                out.off_road = Some((i as u64, t));
            }
        }
        if let Some((a, b)) = contact {
            out.collision = Some(Collision { t, a, b });
            break;
        }
        if step == n {
            break;
        }
        let k = step / steps_per_decision;
        // Ego: lane keeping + ACC/AEB on what it perceives (unless scripted inattentive).
        let others = [(st[1], p[1]), (st[2], p[2])];
        let a_ego = if cfg.ego_script.is_inattentive(t) {
            0.0
        } else {
            ego_accel(
                &st[0],
                &cfg.ego,
                find_leader(&st[0], &p[0], &cfg.ego, &others),
            )
        };
        let ego_y = cfg.actors[0].target_y(t, cfg.road.lane_y(cfg.ego_script.lane_at(t, ego_lane)));
        let s_ego = cfg.steer(0, &st[0], &p[0], ego_y);
        // Adversary and independent adversary: their hybrid paths.
        let (cell_a, acc_a) = adversary.at(k);
        let ya = adversary_target(cfg, p, &st[1], &st[2], cell_a);
        let s_adv = cfg.steer(1, &st[1], &p[1], cfg.actors[1].target_y(t, ya));
        let (cell_i, acc_i) = independent.at(k);
        let yi = cfg.actors[2].target_y(t, cfg.road.cell_y(cell_i));
        let s_ind = cfg.steer(2, &st[2], &p[2], yi);
        st[0].step(&p[0], a_ego, s_ego, cfg.dt);
        st[1].step(&p[1], acc_a, s_adv, cfg.dt);
        st[2].step(&p[2], acc_i, s_ind, cfg.dt);
    }
    out.mean_proximity /= (out.steps + 1) as f64;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(adv_dx: f64, adv_lane: usize) -> Scene {
        let r = Road::default();
        Scene {
            ego: Start {
                x: 0.0,
                y: r.lane_y(2),
                v: 25.0,
            },
            adversary: Start {
                x: adv_dx,
                y: r.lane_y(adv_lane),
                v: 25.0,
            },
            independent: Start {
                x: -40.0,
                y: r.lane_y(4),
                v: 25.0,
            },
        }
    }

    #[test]
    fn lane_keeping_traffic_does_not_collide() {
        let cfg = SimConfig::default();
        let k = cfg.decision_steps();
        let adv = ActorPlan::constant(k, 2, 0.0);
        let ind = ActorPlan::constant(k, 8, 0.0);
        let r = rollout(&cfg, &scene(5.0, 1), &adv, &ind, None);
        assert!(r.collision.is_none());
        assert_eq!(r.steps, cfg.n_steps());
        assert!(r.min_gap_adversary > 1.0);
    }

    #[test]
    fn side_swipe_is_detected_between_ego_and_adversary() {
        let cfg = SimConfig::default();
        let k = cfg.decision_steps();
        // Alongside in the right lane, then steer into the ego's lane centre.
        let mut adv = ActorPlan::constant(k, 2, 0.0);
        adv.cells[1..].iter_mut().for_each(|c| *c = 4);
        let ind = ActorPlan::constant(k, 8, 0.0);
        let r = rollout(&cfg, &scene(0.0, 1), &adv, &ind, None);
        let c = r.collision.expect("collision");
        assert!(c.is_ego_with(ADVERSARY));
        assert!(c.t > 1.0 && c.t < 6.0, "t = {}", c.t);
        assert_eq!(r.min_gap_adversary, 0.0);
    }

    #[test]
    fn deterministic_and_recorded_until_collision() {
        let cfg = SimConfig::default();
        let k = cfg.decision_steps();
        let mut adv = ActorPlan::constant(k, 2, 0.0);
        adv.cells[1..].iter_mut().for_each(|c| *c = 4);
        let ind = ActorPlan::constant(k, 8, 0.0);
        let mut rec = Recorder::for_config(&cfg);
        let a = rollout(&cfg, &scene(0.0, 1), &adv, &ind, Some(&mut rec));
        let b = rollout(&cfg, &scene(0.0, 1), &adv, &ind, None);
        assert_eq!(a, b);
        let t_last = rec.tracks[1].last().unwrap().t;
        assert_eq!(t_last, a.collision.unwrap().t);
        assert!(rec.tracks.iter().all(|t| t.len() == rec.tracks[0].len()));
    }
}
