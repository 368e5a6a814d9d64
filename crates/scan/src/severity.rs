//! How severe an event was, from the frames: the closing speed at contact, the smallest box gap
//! and the smallest time-to-collision over the approach ([`severity`]); and the event's trace —
//! both vehicles' poses (world and road coordinates) and the scorer's score every R seconds
//! around it ([`trace`]) — so that a report can draw the event without rereading the log.
//!
//! # Definitions
//! - *Approach*: an alert's `[start_t, end_t + X]` (X = the scorer's lead), cut at the pair's
//!   contact and at the end of the shorter track; a collision's `[t_c − 3 s, t_c]`.
//! - `closing_speed_mps`: the rate at which the distance between the two box centres shrinks,
//!   `−(Δp · Δv) / |Δp|` (m/s, positive when approaching), at the collision for collisions and
//!   for the alert that preceded one; for other alerts at the time of the smallest gap.
//! - `min_gap_m`: the smallest distance between the two boxes ([`mlcp_frame::geom::Obb::distance`],
//!   0 at contact) sampled every 0.05 s over the approach: not [`mlcp_frame::geom::Obb::gap`], the
//!   largest separating gap over the four axes, a lower bound that reads less than the true
//!   distance when the boxes are offset both along and across.
//! - `min_ttc_s`: the smallest constant-velocity time-to-collision over the approach
//!   ([`super::TtcRule::ttc`] with a 10 s horizon); `None` when the boxes would not touch within
//!   10 s at any sample.

use super::events::{Event, EventKind};
use super::{in_proximity, ScanSettings, TtcRule, WindowScorer};
use mlcp_features::road::RoadFrame;
use mlcp_features::Traffic;
use mlcp_frame::{ActorTrack, Sample};
use serde::Serialize;

/// Sampling step of the approach (s).
const APPROACH_STEP_S: f64 = 0.05;
/// A collision's approach starts this long before contact (s).
const COLLISION_LOOKBACK_S: f64 = 3.0;
/// TTC horizon (s).
const TTC_HORIZON_S: f64 = 10.0;
/// A trace starts this long before the event and ends this long after it (s).
pub const TRACE_BEFORE_S: f64 = 3.0;
pub const TRACE_AFTER_S: f64 = 1.0;

/// Severity of one event (see the module docs); `None` where the tracks do not cover it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Severity {
    pub closing_speed_mps: Option<f64>,
    pub min_gap_m: Option<f64>,
    pub min_ttc_s: Option<f64>,
}

/// One step of an event's trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracePoint {
    pub t: f64,
    /// World pose `[x, y, yaw, length, width]`.
    pub ego: [f64; 5],
    pub other: [f64; 5],
    /// Road pose `[s, d, heading relative to the road]` in the ego's road frame
    /// ([`mlcp_features::road::RoadFrame`]: s along, d across to the left; m, m, rad).
    pub ego_road: [f64; 3],
    pub other_road: [f64; 3],
    /// The score of the window ending at `t`; `None` where the scanner would not score it
    /// (proximity precondition, window outside the tracks, after contact).
    pub score: Option<f64>,
}

fn closing_speed(e: &Sample, o: &Sample) -> Option<f64> {
    let (dx, dy) = (o.x - e.x, o.y - e.y);
    let d = dx.hypot(dy);
    (d > 1e-9).then(|| -(dx * (o.vx - e.vx) + dy * (o.vy - e.vy)) / d)
}

/// The approach interval of an event, or `None` when it lies outside both tracks.
fn approach(ev: &Event, lead_s: f64, ego: &ActorTrack, other: &ActorTrack) -> Option<(f64, f64)> {
    let lo = ego.time_range().0.max(other.time_range().0);
    let hi = ego.time_range().1.min(other.time_range().1);
    let (a, b) = match ev.kind {
        EventKind::Collision | EventKind::Contact | EventKind::Artefact | EventKind::EndsClose => {
            (ev.start_t - COLLISION_LOOKBACK_S, ev.start_t)
        }
        EventKind::Alert => {
            let end = ev.end_t + lead_s;
            (ev.start_t, ev.collision_t.map_or(end, |tc| end.min(tc)))
        }
    };
    let (a, b) = (a.max(lo), b.min(hi));
    (b >= a).then_some((a, b))
}

/// The severity of `ev` between `ego` and `other` (the event's pair).
pub fn severity(ev: &Event, lead_s: f64, ego: &ActorTrack, other: &ActorTrack) -> Severity {
    let Some((a, b)) = approach(ev, lead_s, ego, other) else {
        return Severity::default();
    };
    let ttc = TtcRule {
        ttc_s: TTC_HORIZON_S,
        step_s: APPROACH_STEP_S,
        ..TtcRule::default()
    };
    let n = ((b - a) / APPROACH_STEP_S).ceil().max(0.0) as usize;
    let mut min_gap: Option<(f64, f64)> = None;
    let mut min_ttc: Option<f64> = None;
    for k in 0..=n {
        let t = (a + k as f64 * APPROACH_STEP_S).min(b);
        let (Some(e), Some(o)) = (ego.at(t), other.at(t)) else {
            continue;
        };
        let gap = e.obb().distance(&o.obb());
        if min_gap.is_none_or(|(g, _)| gap < g) {
            min_gap = Some((gap, t));
        }
        let tt = ttc.ttc(&e, &o);
        if tt.is_finite() && min_ttc.is_none_or(|m| tt < m) {
            min_ttc = Some(tt);
        }
    }
    let at = ev.collision_t.or(min_gap.map(|(_, t)| t));
    let closing = at.and_then(|t| closing_speed(&ego.at(t)?, &other.at(t)?));
    Severity {
        closing_speed_mps: closing,
        min_gap_m: min_gap.map(|(g, _)| g),
        min_ttc_s: min_ttc,
    }
}

fn pose(s: &Sample) -> [f64; 5] {
    [s.x, s.y, s.yaw, s.length, s.width]
}

/// `[s, d, heading relative to the road]` of `x` in `road`, projected from `*hint` (updated).
fn road_pose(road: &RoadFrame, x: &Sample, hint: &mut usize) -> [f64; 3] {
    let p = road.pose(x, *hint);
    *hint = p.seg;
    [p.s, p.d, p.sin_rel.atan2(p.cos_rel)]
}

/// The trace of `ev`: poses on the scorer's R grid over
/// `[start_t − TRACE_BEFORE_S, end_t + TRACE_AFTER_S]` (within both tracks), with the score of
/// every window the scanner would have scored there. `contact` is the pair's first contact;
/// `road` the road frame of the ego's track, `traffic` the actors other than the ego.
#[allow(clippy::too_many_arguments)]
pub fn trace(
    ev: &Event,
    road: &RoadFrame,
    traffic: &Traffic,
    ego: &ActorTrack,
    other: &ActorTrack,
    contact: Option<f64>,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
) -> Vec<TracePoint> {
    let r = scorer.timing().step_s;
    let lo = ego.time_range().0.max(other.time_range().0);
    let hi = ego.time_range().1.min(other.time_range().1);
    let (a, b) = (
        (ev.start_t - TRACE_BEFORE_S).max(lo),
        (ev.end_t + TRACE_AFTER_S).min(hi),
    );
    if !(r > 0.0 && b >= a) {
        return Vec::new();
    }
    let (k0, k1) = ((a / r - 1e-9).ceil() as i64, (b / r + 1e-9).floor() as i64);
    let nf = scorer.n_features();
    let mut rows: Vec<f64> = Vec::new();
    let mut scored: Vec<usize> = Vec::new();
    let mut points = Vec::new();
    let mut hints = [road.seg_at_time(a); 2];
    for k in k0..=k1 {
        let t = (k as f64 * r).clamp(a, b);
        let (Some(e), Some(o)) = (ego.at(t), other.at(t)) else {
            continue;
        };
        let start = rows.len();
        rows.resize(start + nf, 0.0);
        let scorable = contact.is_none_or(|tc| t <= tc)
            && in_proximity(road, &e, &o, &settings.proximity)
            && scorer.features(road, traffic, ego, other, t, &mut rows[start..]);
        if scorable {
            scored.push(points.len());
        } else {
            rows.truncate(start);
        }
        points.push(TracePoint {
            t,
            ego: pose(&e),
            other: pose(&o),
            ego_road: road_pose(road, &e, &mut hints[0]),
            other_road: road_pose(road, &o, &mut hints[1]),
            score: None,
        });
    }
    let mut scores = Vec::new();
    if !scored.is_empty() {
        scorer.score_batch(&rows, &mut scores);
    }
    for (&i, &s) in scored.iter().zip(&scores) {
        points[i].score = Some(s);
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_fault::{FaultVerdict, Party, Rule};
    use mlcp_testkit::scripted::{frame, Script};

    fn collision(tc: f64) -> Event {
        Event {
            ego_id: 0,
            other_id: 1,
            kind: EventKind::Collision,
            start_t: tc,
            end_t: tc,
            peak_score: None,
            peak_t: None,
            collision_t: Some(tc),
            lead_time_s: None,
            source: None,
            fault: FaultVerdict {
                at_fault: Party::Unclear,
                at_fault_id: None,
                rule: Rule::Unclear,
                evidence: String::new(),
            },
        }
    }

    #[test]
    fn rear_end_closing_speed_gap_and_ttc() {
        // Ego at 25 m/s behind a leader at 20 m/s, 20 m apart (centres): contact at 3.1 s.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 0.0, 20.0),
            ],
            0.05,
            8.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let s = severity(&collision(3.1), 1.0, &e, &o);
        assert!((s.closing_speed_mps.unwrap() - 5.0).abs() < 1e-6, "{s:?}");
        assert!(s.min_gap_m.unwrap() < 0.01, "{s:?}");
        assert!(s.min_ttc_s.unwrap() < 0.06, "{s:?}");
    }

    #[test]
    fn trace_covers_the_event_on_the_grid_with_poses() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 0.0, 20.0),
            ],
            0.05,
            8.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let rule = TtcRule::default();
        let tr = trace(
            &collision(3.1),
            &RoadFrame::from_track(&e, 3.5),
            &Traffic::empty(),
            &e,
            &o,
            Some(3.1),
            &rule,
            &ScanSettings::default(),
        );
        assert!((tr[0].t - 0.2).abs() < 1e-9, "{:?}", tr[0]);
        assert!((tr.last().unwrap().t - 4.0).abs() < 1e-9);
        assert!(tr.iter().all(|p| p.t > 3.1 || p.score.is_some()));
        assert!(tr.iter().all(|p| p.t <= 3.1 || p.score.is_none()));
        let p = tr.iter().find(|p| (p.t - 2.0).abs() < 1e-9).unwrap();
        assert!((p.ego[0] - 50.0).abs() < 1e-6 && (p.other[0] - 60.0).abs() < 1e-6);
        assert_eq!(p.score, Some(1.0));
    }

    #[test]
    fn events_outside_the_tracks_have_no_severity() {
        let f = frame(&[Script::new(0, 0.0, 0.0, 25.0)], 0.1, 2.0);
        let e = f.track(0).unwrap();
        assert_eq!(severity(&collision(50.0), 1.0, &e, &e), Severity::default());
    }
}
