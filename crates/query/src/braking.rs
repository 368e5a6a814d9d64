//! Counterfactual (a), a kinematic estimate: had the ego braked at the first alert. The ego's
//! recorded motion is kept until the alert plus a reaction delay, then replaced by the
//! simulator's bicycle model ([`mlcp_sim::VehicleState`], jerk-limited) braking at a stated
//! deceleration with the wheels straight; every other actor keeps its recorded motion (up to its
//! contact with the ego, then extrapolated, see [`super::kin`]). Reports whether and when the
//! boxes still touch (the scanner's contact check).
//!
//! Braking earlier adds to what the driver did, never takes away: at every moment before the
//! recorded contact the counterfactual ego decelerates at least as hard as the recorded one
//! (the conditioned track's deceleration along its heading, smoothed from pre-impact samples
//! only), and at least at the stated deceleration once that is reached (the jerk limit ramps
//! only the stated braking; the driver's own braking is taken as recorded). So the
//! counterfactual ego is never faster than the recorded one, and never reaches the recorded
//! contact sooner.

use super::kin::{contact, min_separation, params_for, resample, sample_of, vehicle_state};
use super::kin::{OwnedTrack, EXACT_WITHIN_M, GRID_STEP_S};
use mlcp_frame::{ActorTrack, Sample};
use serde::Serialize;

/// What the braking ego would have met.
#[derive(Clone, Debug, Serialize)]
pub struct BrakingCounterfactual {
    /// The alert the ego reacts to (s) and the actor it was about.
    pub alert_t: f64,
    pub alert_other_id: u64,
    pub delay_s: f64,
    pub decel_mps2: f64,
    /// When braking starts (alert + delay).
    pub brake_from_t: f64,
    /// The ego's recorded deceleration at that moment (m/s², positive = braking).
    pub recorded_decel_at_brake_mps2: f64,
    pub recorded_collision_t: f64,
    pub recorded_other_id: u64,
    /// The ego's speed at the recorded collision time, recorded and braking (m/s).
    pub recorded_speed_at_collision_mps: f64,
    pub braking_speed_at_collision_mps: f64,
    /// The first contact with any actor in the counterfactual, if any.
    pub collision_t: Option<f64>,
    pub collision_with: Option<u64>,
    pub impact_speed_mps: Option<f64>,
    /// Smallest box gap to any actor from the brake start on (m), when and to whom.
    pub min_gap_m: f64,
    pub min_gap_t: f64,
    pub min_gap_with: u64,
    /// When the braking ego stops, if within the horizon.
    pub ego_stop_t: Option<f64>,
    /// The counterfactual runs until here (s).
    pub horizon_end_t: f64,
    pub avoided: bool,
    /// The braking ego's path from the brake start, every 0.2 s: `[t, x, y]`.
    pub ego_path: Vec<[f64; 3]>,
    /// The same path in road coordinates `[t, s, d]` (as the timeline's rows; filled by the
    /// caller, which has the road frame; empty until then).
    pub ego_path_road: Vec<[f64; 3]>,
}

/// The inputs of the braking counterfactual.
#[derive(Clone)]
pub struct BrakingInput<'a> {
    pub ego: ActorTrack<'a>,
    /// Every other actor with its usable end (its recorded contact with the ego, or its end).
    pub others: Vec<(ActorTrack<'a>, f64)>,
    pub alert_t: f64,
    pub alert_other_id: u64,
    pub collision_t: f64,
    pub collision_other_id: u64,
    /// The recorded motion is the driver's until here (s): the last sample before a recorded
    /// impact, else the contact.
    pub recorded_until_t: f64,
    /// The ego's speed just before the contact (m/s), from the pre-impact motion, when known
    /// (the recorded track interpolated at the contact may already hold some of the crash).
    pub recorded_impact_speed_mps: Option<f64>,
    pub delay_s: f64,
    pub decel_mps2: f64,
    /// The grid starts here (the window start).
    pub t0: f64,
    /// The road axis the others are extrapolated along.
    pub axis: (f64, f64),
}

/// Longest counterfactual after the brake start (s).
const MAX_HORIZON_S: f64 = 15.0;
/// Time the counterfactual keeps running after the ego stops (s).
const AFTER_STOP_S: f64 = 1.0;

/// The recorded ego's deceleration along its heading at `t` (m/s², positive = braking). Up to
/// `until` (the last sample before a recorded impact) it is the recorded motion's; from there
/// to `contact` the driver's braking just before `until` is held (the pre-impact motion: the
/// samples after `until` already hold the crash); 0 outside the track and from `contact` on.
fn recorded_decel(ego: &ActorTrack, t: f64, until: f64, contact: f64) -> f64 {
    if t >= contact.max(until) {
        return 0.0;
    }
    let t = if t >= until { until - 1e-6 } else { t };
    ego.at(t).map_or(0.0, |s| (-vehicle_state(&s).a).max(0.0))
}

/// The ego's braking track: recorded up to `t_b`, then braking at `decel`, or harder where the
/// recorded ego braked harder before `until` (the last sample before the recorded impact) or,
/// holding its braking then, before `contact` (the recorded contact), until `t1`.
///
/// Also the braking ego's speed at `contact` (m/s): its state integrated to that moment, held
/// at most `v_contact` (the recorded speed there, as at every grid step before it); the
/// recorded speed itself when braking starts at or after the contact.
pub fn braking_ego(
    ego: &ActorTrack,
    (t0, t_b): (f64, f64),
    decel: f64,
    (until, contact, v_contact): (f64, f64, f64),
    t1: f64,
) -> (OwnedTrack, Option<f64>) {
    let mut out = OwnedTrack::new(ego.actor_id, ego.role);
    // Recorded up to t_b (no extrapolation: the grid ends there too).
    resample(ego, (t0, t_b), t_b, (1.0, 0.0), &mut out);
    let Some(start) = ego.at(t_b).or_else(|| out.last()) else {
        return (out, None);
    };
    let mut at_contact = (contact <= t_b).then_some(v_contact);
    let p = params_for(&start);
    let mut st = vehicle_state(&start);
    let mut t = out.t.last().copied().unwrap_or(t_b);
    // The first braking sample lands on the next grid time after t_b.
    let mut from = t_b;
    while t + GRID_STEP_S <= t1 + 1e-9 {
        let next = t + GRID_STEP_S;
        let driver = recorded_decel(ego, 0.5 * (from + next), until, contact);
        if -st.a < driver {
            st.a = -driver;
        }
        if at_contact.is_none() && contact > from && contact <= next {
            let mut c = st;
            c.step(&p, -decel.max(driver), 0.0, contact - from);
            at_contact = Some(c.v.min(v_contact));
        }
        st.step(&p, -decel.max(driver), 0.0, next - from);
        // Never faster than the recorded ego before its contact: the smoothed acceleration
        // integrated does not always lose the speed the smoothed velocity shows.
        if next < until {
            if let Some(r) = ego.at(next) {
                let v_rec = vehicle_state(&r).v;
                if st.v > v_rec {
                    let k = if st.v > 0.0 { v_rec / st.v } else { 0.0 };
                    st.v = v_rec;
                    st.vx *= k;
                    st.vy *= k;
                }
            }
        }
        out.push(&sample_of(&st, &start, next));
        from = next;
        t = next;
    }
    (out, at_contact)
}

fn speed(s: &Sample) -> f64 {
    s.vx.hypot(s.vy)
}

/// Runs the counterfactual.
pub fn braking_counterfactual(inp: &BrakingInput) -> BrakingCounterfactual {
    let t_b = inp.alert_t + inp.delay_s;
    let v_b = inp.ego.at(t_b).map(|s| speed(&s)).unwrap_or(0.0);
    let t1 = t_b + (v_b / inp.decel_mps2 + AFTER_STOP_S).min(MAX_HORIZON_S);
    let t1 = t1.max(inp.collision_t + GRID_STEP_S);
    let recorded_speed = inp.recorded_impact_speed_mps.unwrap_or_else(|| {
        inp.ego
            .at(inp.collision_t)
            .map(|s| speed(&s))
            .unwrap_or(0.0)
    });
    let (ego, speed_at_contact) = braking_ego(
        &inp.ego,
        (inp.t0, t_b),
        inp.decel_mps2,
        (inp.recorded_until_t, inp.collision_t, recorded_speed),
        t1,
    );
    let mut others: Vec<OwnedTrack> = Vec::with_capacity(inp.others.len());
    for (tr, usable) in &inp.others {
        let mut o = OwnedTrack::new(tr.actor_id, tr.role);
        resample(tr, (inp.t0, t1), *usable, inp.axis, &mut o);
        others.push(o);
    }
    let first = others
        .iter()
        .filter_map(|o| contact(&ego, o).map(|t| (t, o)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let mut gap = (f64::INFINITY, t_b, inp.collision_other_id);
    for o in &others {
        let mut tail = ego.clone();
        let k = tail.t.partition_point(|&t| t < t_b - 1e-9);
        drop_front(&mut tail, k);
        if let Some((s, t)) = min_separation(&tail, o, EXACT_WITHIN_M) {
            if s < gap.0 {
                gap = (s, t, o.actor_id);
            }
        }
    }
    let ev = ego.view();
    let impact = first.and_then(|(t, o)| {
        let (a, b) = (ev.at(t)?, o.view().at(t)?);
        Some((a.vx - b.vx).hypot(a.vy - b.vy))
    });
    let stop = ego
        .t
        .iter()
        .zip(ego.vx.iter().zip(&ego.vy))
        .find(|(&t, (vx, vy))| t > t_b && vx.hypot(**vy) < 1e-3)
        .map(|(&t, _)| t);
    BrakingCounterfactual {
        alert_t: inp.alert_t,
        alert_other_id: inp.alert_other_id,
        delay_s: inp.delay_s,
        decel_mps2: inp.decel_mps2,
        brake_from_t: t_b,
        recorded_decel_at_brake_mps2: inp.ego.at(t_b).map(|s| -vehicle_state(&s).a).unwrap_or(0.0),
        recorded_collision_t: inp.collision_t,
        recorded_other_id: inp.collision_other_id,
        recorded_speed_at_collision_mps: recorded_speed,
        braking_speed_at_collision_mps: speed_at_contact
            .or_else(|| ev.at(inp.collision_t).map(|s| speed(&s)))
            .unwrap_or(0.0),
        collision_t: first.map(|f| f.0),
        collision_with: first.map(|f| f.1.actor_id),
        impact_speed_mps: impact,
        min_gap_m: gap.0.max(0.0),
        min_gap_t: gap.1,
        min_gap_with: gap.2,
        ego_stop_t: stop,
        ego_path_road: Vec::new(),
        horizon_end_t: t1,
        avoided: first.is_none(),
        ego_path: (0..ego.len())
            .filter(|&i| ego.t[i] >= t_b - 1e-9 && first.is_none_or(|f| ego.t[i] <= f.0 + 0.2))
            .step_by(4)
            .map(|i| [ego.t[i], ego.x[i], ego.y[i]])
            .collect(),
    }
}

/// One cell of the grid of braking counterfactuals.
#[derive(Clone, Debug, Serialize)]
pub struct BrakingCell {
    pub decel_mps2: f64,
    pub delay_s: f64,
    pub avoided: bool,
    pub collision_t: Option<f64>,
    /// Relative speed at the counterfactual contact (m/s), if it still collides.
    pub impact_speed_mps: Option<f64>,
    /// The share of the recorded impact's relative kinetic energy the earlier braking takes
    /// away: 1 − (counterfactual impact speed / recorded impact speed)², 1 when avoided.
    pub energy_saved: Option<f64>,
    /// The ego's speed at the recorded contact time, recorded and braking (m/s).
    pub braking_speed_at_collision_mps: f64,
}

/// The decelerations (m/s²) and reaction delays (s) of the counterfactual grid.
pub const GRID_DECELS_MPS2: [f64; 3] = [4.0, 6.0, 8.0];
pub const GRID_DELAYS_S: [f64; 3] = [0.5, 1.0, 1.5];

/// The braking counterfactual for every deceleration and delay of the grid, the recorded
/// impact speed `recorded_impact_mps` (relative speed at the recorded contact) for the energy
/// share.
pub fn braking_grid(inp: &BrakingInput, recorded_impact_mps: Option<f64>) -> Vec<BrakingCell> {
    use rayon::prelude::*;
    let cells: Vec<(f64, f64)> = GRID_DECELS_MPS2
        .iter()
        .flat_map(|&a| GRID_DELAYS_S.iter().map(move |&d| (a, d)))
        .collect();
    cells
        .par_iter()
        .map(|&(decel, delay)| {
            let r = braking_counterfactual(&BrakingInput {
                decel_mps2: decel,
                delay_s: delay,
                ..inp.clone()
            });
            let energy_saved = match (r.avoided, r.impact_speed_mps, recorded_impact_mps) {
                (true, _, _) => Some(1.0),
                (false, Some(v), Some(v0)) if v0 > 0.0 => Some(1.0 - (v / v0).powi(2)),
                _ => None,
            };
            BrakingCell {
                decel_mps2: decel,
                delay_s: delay,
                avoided: r.avoided,
                collision_t: r.collision_t,
                impact_speed_mps: r.impact_speed_mps,
                energy_saved,
                braking_speed_at_collision_mps: r.braking_speed_at_collision_mps,
            }
        })
        .collect()
}

fn drop_front(tr: &mut OwnedTrack, k: usize) {
    for c in [
        &mut tr.t,
        &mut tr.x,
        &mut tr.y,
        &mut tr.yaw,
        &mut tr.vx,
        &mut tr.vy,
        &mut tr.ax,
        &mut tr.ay,
        &mut tr.length,
        &mut tr.width,
    ] {
        c.drain(..k.min(c.len()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    /// The ego at 25 m/s closes on a leader at 15 m/s that starts `gap0` m (centres) ahead.
    fn run(gap0: f64, alert_t: f64) -> BrakingCounterfactual {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, gap0, 0.0, 15.0),
            ],
            0.05,
            12.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = mlcp_scan::collision::first_contact(&e, &o, 0.05).unwrap();
        braking_counterfactual(&input(e, o, tc, alert_t))
    }

    /// Braking at 4 m/s² 0.5 s after an alert at `alert_t` about actor 1, which `e` hits at
    /// `tc`.
    fn input<'a>(e: ActorTrack<'a>, o: ActorTrack<'a>, tc: f64, alert_t: f64) -> BrakingInput<'a> {
        BrakingInput {
            ego: e,
            others: vec![(o, tc)],
            alert_t,
            alert_other_id: 1,
            collision_t: tc,
            collision_other_id: 1,
            recorded_until_t: tc,
            recorded_impact_speed_mps: None,
            delay_s: 0.5,
            decel_mps2: 4.0,
            t0: 0.0,
            axis: (1.0, 0.0),
        }
    }

    #[test]
    fn braking_early_enough_avoids_the_collision() {
        // Gap 45.5 m at 10 m/s closing: contact at 4.55 s. Braking from 1.0 s at 4 m/s² (after
        // jerk) sheds the 10 m/s in ~2.6 s over ~13 m of the 35 m left.
        let r = run(50.0, 0.5);
        assert!((r.recorded_collision_t - 4.55).abs() < 0.01, "{r:?}");
        assert!(r.avoided, "{r:?}");
        assert!(r.min_gap_m > 15.0 && r.min_gap_m < 25.0, "{r:?}");
        assert!(r.braking_speed_at_collision_mps < 15.5);
        assert_eq!(r.min_gap_with, 1);
    }

    #[test]
    fn braking_too_late_still_collides_later_and_slower() {
        // Same closing, but the alert comes 0.7 s before contact.
        // Same closing, but braking starts 0.75 s before contact: still hits, ~0.1 s later
        // at ~7 m/s instead of 10.
        let r = run(50.0, 3.3);
        assert!(!r.avoided, "{r:?}");
        let t = r.collision_t.unwrap();
        assert!(
            t > r.recorded_collision_t + 0.05 && t < r.recorded_collision_t + 0.5,
            "{r:?}"
        );
        let v = r.impact_speed_mps.unwrap();
        assert!(v > 5.5 && v < 8.5, "{r:?}");
        assert_eq!(r.collision_with, Some(1));
    }

    /// Recorded at 10 Hz, the ego brakes at 8 m/s² up to the contact, which falls between two
    /// samples: from the last sample before it the driver's braking is held to the contact, so
    /// no cell of the grid (4–8 m/s², braking from later) is faster there than the recording.
    #[test]
    fn the_driver_s_braking_is_held_between_the_last_sample_and_the_contact() {
        let probe = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 40.0, 0.0, 10.0),
            ],
            0.1,
            12.0,
        );
        let free = mlcp_scan::collision::first_contact(
            &probe.track(0).unwrap(),
            &probe.track(1).unwrap(),
            0.01,
        )
        .unwrap();
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0).brake(free - 0.6, 8.0),
                Script::new(1, 40.6, 0.0, 10.0),
            ],
            0.1,
            12.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = mlcp_scan::collision::first_contact(&e, &o, 0.01).expect("still a collision");
        let until = e.t[e.t.partition_point(|&t| t < tc) - 1];
        assert!(
            tc - until > 0.03,
            "the contact falls between samples: {until} {tc}"
        );
        let v_tc = e.at(tc).map(|s| speed(&s)).unwrap();
        let mut input = input(e, o, tc, tc - 1.0);
        input.recorded_until_t = until;
        input.recorded_impact_speed_mps = Some(v_tc);
        for c in braking_grid(&input, Some(10.0)) {
            assert!(
                c.braking_speed_at_collision_mps <= v_tc + 1e-6,
                "{c:?} vs {v_tc}"
            );
        }
    }

    /// The recorded ego brakes at 6 m/s² from 1 s before contact (and still hits); braking at
    /// 4 m/s² from later never makes it faster than it was at the recorded contact, nor reach
    /// the contact sooner, on any cell of the grid.
    #[test]
    fn earlier_braking_never_brakes_less_than_the_driver() {
        let probe = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 40.0, 0.0, 10.0),
            ],
            0.05,
            12.0,
        );
        let free = mlcp_scan::collision::first_contact(
            &probe.track(0).unwrap(),
            &probe.track(1).unwrap(),
            0.05,
        )
        .unwrap();
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0).brake(free - 1.0, 6.0),
                Script::new(1, 40.0, 0.0, 10.0),
            ],
            0.05,
            12.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = mlcp_scan::collision::first_contact(&e, &o, 0.05).expect("still a collision");
        let input = input(e, o, tc, tc - 0.9);
        let r = braking_counterfactual(&input);
        assert!(
            r.braking_speed_at_collision_mps <= r.recorded_speed_at_collision_mps + 1e-6,
            "{r:?}"
        );
        assert!(r.collision_t.is_none_or(|t| t >= tc - 1e-6), "{r:?}");
        let grid = braking_grid(&input, Some(10.0));
        assert_eq!(grid.len(), 9);
        for c in &grid {
            assert!(
                c.braking_speed_at_collision_mps <= r.recorded_speed_at_collision_mps + 1e-6,
                "{c:?}"
            );
            assert!(c.collision_t.is_none_or(|t| t >= tc - 1e-6), "{c:?}");
        }
        // Harder and earlier braking saves more.
        let cell = |a: f64, d: f64| {
            grid.iter()
                .find(|c| c.decel_mps2 == a && c.delay_s == d)
                .unwrap()
        };
        assert!(
            cell(8.0, 0.5).energy_saved.unwrap() >= cell(4.0, 1.5).energy_saved.unwrap(),
            "{grid:?}"
        );
    }
}
