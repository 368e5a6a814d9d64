//! One rollout of the three-actor world: the ego (ADAS), the adversary and the independent
//! adversary (both following hybrid paths), with exact collision detection at every step; in a
//! dense scene ([`rollout_in_traffic`]) also any number of [`Ambient`] vehicles of the
//! surrounding traffic (actor ids from 3).
//!
//! The step loop allocates nothing: states live on the stack (the ambient vehicles' in buffers
//! made once per rollout, none without traffic) and a [`Recorder`] (reused across rollouts)
//! keeps its buffers.

use super::control::{
    ego_accel, find_leader, steer_at_speed, steer_to, EgoParams, LateralParams, Leader,
};
use super::road::Road;
use super::tune::{actor_params, ActorTune, EgoScript};
use super::vehicle::{VehicleParams, VehicleState};
use mlcp_frame::geom::Obb;
use mlcp_frame::{Role, Sample};
use serde::{Deserialize, Serialize};

/// Actor ids in rollouts and recorded frames.
pub const EGO: u64 = 0;
/// The adversary's actor id.
pub const ADVERSARY: u64 = 1;
/// The independent adversary's actor id.
pub const INDEPENDENT: u64 = 2;
/// The first ambient vehicle's actor id (the `i`-th has `FIRST_AMBIENT + i`).
pub const FIRST_AMBIENT: u64 = 3;

/// A vehicle of the surrounding traffic in a dense scene. It keeps the centre of its lane (plus
/// its tune's wander) with the ego's car following (IDM and AEB, [`ego_accel`]) at its own
/// settings, perceiving every other vehicle, and changes lanes at most once: from
/// `lane_change`'s time on, as soon as the target lane has room beside it ([`has_room`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ambient {
    pub start: Start,
    /// Size, lane-change speed and wander.
    pub tune: ActorTune,
    /// Car following: set speed, headway and the rest.
    pub follow: EgoParams,
    /// The lane it starts in.
    pub lane: usize,
    /// From this time, s, it moves into this lane when there is room.
    pub lane_change: Option<(f64, usize)>,
}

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
    /// Rigid bodies that bounce: at the first contact of two of the three actors their speeds
    /// exchange momentum and the rollout goes on; `None`: it stops at the contact (scripted
    /// families only, not read from the TOML).
    #[serde(skip)]
    pub bounce: Option<Bounce>,
}

/// An impact between equal masses along the direction of travel: the closing speed `c` of the
/// two becomes a separating speed `restitution · c` (each speed changes by (1 + e)·c/2), then
/// the rollout runs `after_s` longer; no later contact stops it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounce {
    pub restitution: f64,
    pub after_s: f64,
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
            bounce: None,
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
    /// Smallest gap between the ego and any ambient vehicle, m (infinite without traffic).
    pub min_gap_traffic: f64,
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

/// Reusable buffers for recorded samples, one per actor (the three, then the ambient vehicles).
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    pub tracks: Vec<Vec<Sample>>,
}

impl Recorder {
    /// A recorder with room for a whole rollout of `cfg` (three actors; a rollout in traffic
    /// adds a track per ambient vehicle).
    pub fn for_config(cfg: &SimConfig) -> Self {
        let n = cfg.n_steps() / cfg.record_every() + 2;
        Recorder {
            tracks: (0..3).map(|_| Vec::with_capacity(n)).collect(),
        }
    }

    /// Empties the tracks and keeps exactly `actors` of them.
    fn reset(&mut self, actors: usize) {
        let cap = self.tracks.first().map_or(0, Vec::capacity);
        self.tracks.resize_with(actors, || Vec::with_capacity(cap));
        self.tracks.iter_mut().for_each(Vec::clear);
    }

    fn push(&mut self, t: f64, states: impl Iterator<Item = (VehicleState, VehicleParams)>) {
        for (id, ((s, p), track)) in states.zip(self.tracks.iter_mut()).enumerate() {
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
        .find(|&&(i, j)| touch(&states[i], &ps[i], &states[j], &ps[j]))
        .map(|&(i, j)| (i as u64, j as u64))
}

/// Gap between two vehicles: exact SAT separation when near, else a centre-distance bound.
#[inline]
fn pair_gap(e: &VehicleState, pe: &VehicleParams, a: &VehicleState, pa: &VehicleParams) -> f64 {
    let (dx, dy) = (a.x - e.x, a.y - e.y);
    let diag = 0.5 * (pe.length.hypot(pe.width) + pa.length.hypot(pa.width));
    let far = diag + 5.0;
    if dx * dx + dy * dy > far * far {
        (dx * dx + dy * dy).sqrt() - diag
    } else {
        obb(e, pe).gap(&obb(a, pa))
    }
}

#[inline]
fn touch(a: &VehicleState, pa: &VehicleParams, b: &VehicleState, pb: &VehicleParams) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let reach = 0.5 * (pa.length.hypot(pa.width) + pb.length.hypot(pb.width));
    dx * dx + dy * dy <= reach * reach && obb(a, pa).overlaps(&obb(b, pb))
}

/// The first contact of an ambient vehicle with one of the three actors or another ambient
/// vehicle (ids as recorded).
fn traffic_contact(
    st: &[VehicleState; 3],
    ps: &[VehicleParams; 3],
    ts: &[VehicleState],
    tp: &[VehicleParams],
) -> Option<(u64, u64)> {
    for (i, (s, p)) in ts.iter().zip(tp).enumerate() {
        let id = FIRST_AMBIENT + i as u64;
        if let Some(j) = (0..3).find(|&j| touch(&st[j], &ps[j], s, p)) {
            return Some((j as u64, id));
        }
        for (k, (s2, p2)) in ts.iter().zip(tp).enumerate().skip(i + 1) {
            if touch(s, p, s2, p2) {
                return Some((id, FIRST_AMBIENT + k as u64));
            }
        }
    }
    None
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
    rec: Option<&mut Recorder>,
) -> RolloutResult {
    rollout_in_traffic(cfg, scene, adversary, independent, &[], rec)
}

/// The impact of actors `i` and `j` ([`Bounce`]): the one behind (along the road, x) and the one
/// ahead exchange momentum along their headings.
fn bounce(st: &mut [VehicleState; 3], i: usize, j: usize, restitution: f64) {
    let (rear, front) = if st[i].x <= st[j].x { (i, j) } else { (j, i) };
    let closing = st[rear].v - st[front].v;
    if closing <= 0.0 {
        return;
    }
    let dv = 0.5 * (1.0 + restitution) * closing;
    for (k, sign) in [(rear, -1.0), (front, 1.0)] {
        let s = &mut st[k];
        s.v = (s.v + sign * dv).max(0.0);
        s.a = 0.0;
        let (sn, cs) = s.yaw.sin_cos();
        s.vx = s.v * cs;
        s.vy = s.v * sn;
    }
}

/// Whether a vehicle at `me` (params `mp`) has room to move into the lane centred at `lane_y`:
/// no other vehicle in that lane overlaps it along the road, none ahead is closer than a second
/// of its speed (at least 6 m) plus 2 s of the speed it closes on that one at, and none behind
/// is closer than 6 m plus 2 s of the speed the follower closes at.
pub fn has_room(
    me: &VehicleState,
    mp: &VehicleParams,
    lane_y: f64,
    lane_width: f64,
    others: &[(VehicleState, VehicleParams)],
) -> bool {
    others.iter().all(|(o, op)| {
        if (o.x == me.x && o.y == me.y) || (o.y - lane_y).abs() >= 0.5 * lane_width {
            return true;
        }
        let dx = o.x - me.x;
        let gap = dx.abs() - 0.5 * (mp.length + op.length);
        if dx >= 0.0 {
            gap > me.vx.max(6.0) + 2.0 * (me.vx - o.vx).max(0.0)
        } else {
            gap > 6.0 + 2.0 * (o.vx - me.vx).max(0.0)
        }
    })
}

/// [`rollout`] with the ambient vehicles `traffic` around the three actors (ids
/// [`FIRST_AMBIENT`]…): they take part in the contact check, the ego perceives them, and they
/// are recorded after the three. With no traffic this is exactly [`rollout`].
pub fn rollout_in_traffic(
    cfg: &SimConfig,
    scene: &Scene,
    adversary: &ActorPlan,
    independent: &ActorPlan,
    traffic: &[Ambient],
    mut rec: Option<&mut Recorder>,
) -> RolloutResult {
    let ps = [cfg.params(0), cfg.params(1), cfg.params(2)];
    let p = &ps;
    let ego_lane = cfg.road.lane_of_y(scene.ego.y);
    let mut st = [scene.ego, scene.adversary, scene.independent]
        .map(|s| VehicleState::straight(s.x, s.y, s.v));
    // The ambient vehicles' parameters, states, current lanes, and the perception buffer of
    // every vehicle (empty, so no allocation, without traffic).
    let tp: Vec<VehicleParams> = traffic
        .iter()
        .map(|a| actor_params(&cfg.vehicle, &a.tune))
        .collect();
    let mut ts: Vec<VehicleState> = traffic
        .iter()
        .map(|a| VehicleState::straight(a.start.x, a.start.y, a.start.v))
        .collect();
    let mut lanes: Vec<usize> = traffic.iter().map(|a| a.lane).collect();
    let mut all: Vec<(VehicleState, VehicleParams)> = Vec::with_capacity(if traffic.is_empty() {
        0
    } else {
        3 + traffic.len()
    });
    let mut accels: Vec<f64> = vec![0.0; traffic.len()];
    if let Some(r) = rec.as_deref_mut() {
        r.reset(3 + traffic.len());
    }
    let n = cfg.n_steps();
    let every = cfg.record_every();
    let steps_per_decision = ((cfg.decision_dt / cfg.dt).round() as usize).max(1);
    let mut out = RolloutResult {
        collision: None,
        min_gap_adversary: f64::INFINITY,
        min_gap_t: 0.0,
        min_gap_traffic: f64::INFINITY,
        min_proximity: f64::INFINITY,
        mean_proximity: 0.0,
        off_road: None,
        t_end: 0.0,
        steps: 0,
    };
    let mut bounced_until: Option<f64> = None;
    for step in 0..=n {
        let t = step as f64 * cfg.dt;
        out.t_end = t;
        out.steps = step;
        let contact = first_contact(&st, p).or_else(|| traffic_contact(&st, p, &ts, &tp));
        // After a bounce the pair's contacts no longer stop the rollout.
        let contact = contact.filter(|_| bounced_until.is_none());
        if let Some(r) = rec.as_deref_mut() {
            if step % every == 0 || (contact.is_some() && cfg.bounce.is_none()) {
                let core = st.iter().copied().zip(ps.iter().copied());
                r.push(t, core.chain(ts.iter().copied().zip(tp.iter().copied())));
            }
        }
        let gap = if contact.is_some_and(|c| c == (0, 1)) {
            0.0
        } else {
            pair_gap(&st[0], &p[0], &st[1], &p[1])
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
        for (s, q) in ts.iter().zip(&tp) {
            out.min_gap_traffic = out.min_gap_traffic.min(pair_gap(&st[0], &p[0], s, q));
        }
        if out.off_road.is_none() {
            if let Some(i) = (0..3).find(|&i| cfg.road.off_road(st[i].y)) {
                out.off_road = Some((i as u64, t));
            } else if let Some(i) = ts.iter().position(|s| cfg.road.off_road(s.y)) {
                out.off_road = Some((FIRST_AMBIENT + i as u64, t));
            }
        }
        if let Some((a, b)) = contact {
            out.collision = Some(Collision { t, a, b });
            match cfg.bounce {
                Some(bn) if a < 3 && b < 3 => {
                    bounce(&mut st, a as usize, b as usize, bn.restitution);
                    bounced_until = Some(t + bn.after_s);
                }
                _ => break,
            }
        }
        if step == n || bounced_until.is_some_and(|end| t >= end) {
            break;
        }
        let k = step / steps_per_decision;
        // Ego: lane keeping + ACC/AEB on what it perceives (unless scripted inattentive).
        let leader = if traffic.is_empty() {
            let others = [(st[1], p[1]), (st[2], p[2])];
            find_leader(&st[0], &p[0], &cfg.ego, &others)
        } else {
            all.clear();
            all.extend(st.iter().copied().zip(ps.iter().copied()));
            all.extend(ts.iter().copied().zip(tp.iter().copied()));
            find_leader(&st[0], &p[0], &cfg.ego, &all[1..])
        };
        let a_ego = if cfg.ego_script.is_inattentive(t) {
            0.0
        } else {
            ego_accel(&st[0], &cfg.ego, leader)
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
        // Ambient vehicles: all decide on the same snapshot (`all`), then all move.
        for (i, a) in traffic.iter().enumerate() {
            let me = all[3 + i].0;
            if let Some((t0, lane)) = a.lane_change {
                let y = cfg.road.lane_y(lane);
                if t >= t0
                    && lanes[i] != lane
                    && has_room(&me, &tp[i], y, cfg.road.lane_width, &all)
                {
                    lanes[i] = lane;
                }
            }
            let lead: Option<Leader> = find_leader(&me, &tp[i], &a.follow, &all);
            accels[i] = ego_accel(&me, &a.follow, lead);
        }
        st[0].step(&p[0], a_ego, s_ego, cfg.dt);
        st[1].step(&p[1], acc_a, s_adv, cfg.dt);
        st[2].step(&p[2], acc_i, s_ind, cfg.dt);
        for (i, a) in traffic.iter().enumerate() {
            let y = a.tune.target_y(t, cfg.road.lane_y(lanes[i]));
            let steer = match a.tune.lat_speed {
                Some(v) => steer_at_speed(&ts[i], &tp[i], &cfg.lateral, v, y),
                None => steer_to(&ts[i], &tp[i], &cfg.lateral, y),
            };
            ts[i].step(&tp[i], accels[i], steer, cfg.dt);
        }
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

    fn ambient(x: f64, lane: usize, v: f64, set_speed: f64) -> Ambient {
        let r = Road::default();
        Ambient {
            start: Start {
                x,
                y: r.lane_y(lane),
                v,
            },
            tune: ActorTune::default(),
            follow: EgoParams {
                set_speed,
                ..EgoParams::default()
            },
            lane,
            lane_change: None,
        }
    }

    #[test]
    fn ambient_traffic_follows_changes_lanes_with_room_and_is_recorded() {
        let cfg = SimConfig::default();
        let k = cfg.decision_steps();
        let adv = ActorPlan::constant(k, 2, 0.0);
        let ind = ActorPlan::constant(k, 8, 0.0);
        // A fast car behind the ego in its lane must follow it, not hit it; a faster car in
        // lane 3 wants the ego's lane from t = 0 but the ego is beside it: it moves over only
        // once it has passed the ego with room.
        let mut merger = ambient(-2.0, 3, 30.0, 30.0);
        merger.lane_change = Some((0.0, 2));
        let traffic = [ambient(-30.0, 2, 30.0, 35.0), merger];
        let mut rec = Recorder::for_config(&cfg);
        let r = rollout_in_traffic(&cfg, &scene(5.0, 1), &adv, &ind, &traffic, Some(&mut rec));
        assert!(r.collision.is_none(), "{:?}", r.collision);
        assert!(r.min_gap_traffic > 0.5 && r.min_gap_traffic.is_finite());
        assert_eq!(rec.tracks.len(), 5);
        let (ego, follower, m) = (&rec.tracks[0], &rec.tracks[3], &rec.tracks[4]);
        assert!(rec.tracks.iter().all(|t| t.len() == ego.len()));
        assert_eq!((follower[0].actor_id, m[0].actor_id), (3, 4));
        let last = ego.len() - 1;
        assert!(follower[last].x < ego[last].x, "the follower stays behind");
        let lane2 = Road::default().lane_y(2);
        let moved = m
            .iter()
            .position(|s| (s.y - lane2).abs() < 0.5)
            .expect("it merges");
        assert!(
            m[moved].t > 0.5,
            "not while the ego is beside it: {}",
            m[moved].t
        );
        let dx = m[moved].x - ego[moved].x;
        assert!(dx > 5.0, "merged ahead of the ego with room: {dx}");
        // Without traffic the rollout is the plain one, and a recorder drops the extra tracks.
        let plain = rollout(&cfg, &scene(5.0, 1), &adv, &ind, Some(&mut rec));
        assert_eq!(rec.tracks.len(), 3);
        assert!(plain.min_gap_traffic.is_infinite());
    }

    #[test]
    fn contact_with_ambient_traffic_is_a_collision_with_its_id() {
        let cfg = SimConfig {
            ego: EgoParams {
                aeb: false,
                ..EgoParams::default()
            },
            ..SimConfig::default()
        };
        let k = cfg.decision_steps();
        let adv = ActorPlan::constant(k, 2, 0.0);
        let ind = ActorPlan::constant(k, 8, 0.0);
        // A car in the next lane swerves into the ego's lane right beside it.
        let mut cutter = ambient(0.5, 3, 25.0, 25.0);
        cutter.lane_change = Some((1.0, 2));
        let mut far_adv = scene(5.0, 1);
        far_adv.adversary.x = 60.0;
        let r = rollout_in_traffic(
            &cfg,
            &far_adv,
            &adv,
            &ind,
            &[ambient(-60.0, 0, 25.0, 25.0), cutter],
            None,
        );
        // has_room refuses a lane change beside the ego, so no contact happens at all.
        assert!(r.collision.is_none(), "{:?}", r.collision);
        // Forced by the tune's drift instead, the swerve hits the ego: pair (0, 4).
        let mut forced = ambient(0.5, 3, 25.0, 25.0);
        forced.tune.drift = Some((1.0, Road::default().lane_y(2)));
        let r = rollout_in_traffic(
            &cfg,
            &far_adv,
            &adv,
            &ind,
            &[ambient(-60.0, 0, 25.0, 25.0), forced],
            None,
        );
        let c = r.collision.expect("a collision");
        assert_eq!((c.a, c.b), (0, 4));
        assert_eq!(r.min_gap_traffic, 0.0);
    }
}
