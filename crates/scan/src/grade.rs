//! Graded alerts: after the fact, from the recorded trajectories, what an alert marked. An alert
//! that preceded a collision of its pair is graded `collision`; one whose pair came within
//! [`SERIOUS_TTC_S`] of contact (constant velocity) or within [`SERIOUS_GAP_M`] (exact box
//! distance) over the alert's horizon is a `serious_conflict` (traffic-conflict practice's
//! serious conflict: an insurer wants to see it, though no crash followed); any other is
//! `no_conflict`. The same measure judges alerts in `eval --experiment real-traffic`.

use super::{Event, EventKind, TtcRule};
use mlcp_frame::ActorTrack;
use serde::Serialize;

/// An alert whose pair came within this time to collision (s, constant velocity) marks a
/// serious conflict.
pub const SERIOUS_TTC_S: f64 = 1.5;
/// An alert whose pair came within this distance (m, box to box) marks a serious conflict.
pub const SERIOUS_GAP_M: f64 = 0.5;
/// The longest time to collision measured after the fact (s); longer ones read as this.
pub const MEASURED_TTC_S: f64 = 10.0;

/// What an alert marked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Grade {
    /// The alert preceded a collision of its pair.
    Collision,
    /// No collision, but the pair came within [`SERIOUS_TTC_S`] or [`SERIOUS_GAP_M`].
    SeriousConflict,
    /// Neither.
    NoConflict,
}

impl Grade {
    pub fn as_str(self) -> &'static str {
        match self {
            Grade::Collision => "collision",
            Grade::SeriousConflict => "serious_conflict",
            Grade::NoConflict => "no_conflict",
        }
    }
}

/// An alert's grade with the closest approach it rests on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Graded {
    pub grade: Grade,
    /// The smallest exact distance between the recorded boxes over the alert's horizon (m).
    pub closest_gap_m: f64,
    /// The smallest constant-velocity time to collision there (s; at most [`MEASURED_TTC_S`]).
    pub closest_ttc_s: f64,
}

/// The closest approach of `ego` and `other` in the recorded data over `[from, to]`, at every
/// recorded sample of the ego there: (smallest exact box distance, smallest constant-velocity
/// time to collision, at most [`MEASURED_TTC_S`]).
pub fn closest_approach(ego: &ActorTrack, other: &ActorTrack, from: f64, to: f64) -> (f64, f64) {
    let ttc = TtcRule {
        ttc_s: MEASURED_TTC_S,
        ..TtcRule::default()
    };
    let mut gap = f64::INFINITY;
    let mut min_ttc = MEASURED_TTC_S;
    let lo = from.max(other.time_range().0);
    let hi = to.min(other.time_range().1);
    let first = ego.t.partition_point(|&t| t < lo);
    for i in first..ego.len() {
        let t = ego.t[i];
        if t > hi {
            break;
        }
        let (Some(o), e) = (other.at(t), ego.sample(i)) else {
            continue;
        };
        gap = gap.min(e.obb().distance(&o.obb()));
        min_ttc = min_ttc.min(ttc.ttc(&e, &o));
    }
    (gap, min_ttc)
}

/// The horizon an alert is judged over: from its start to its last window's end + `lead_s` (X)
/// + `merge_gap_s`, what a collision matched to it could be.
pub fn horizon(ev: &Event, lead_s: f64, merge_gap_s: f64) -> (f64, f64) {
    (ev.start_t, ev.end_t + lead_s + merge_gap_s)
}

/// The grade of alert `ev` from its pair's recorded tracks; `None` for events that are no
/// alert.
pub fn grade_alert(
    ev: &Event,
    raw_ego: &ActorTrack,
    raw_other: &ActorTrack,
    lead_s: f64,
    merge_gap_s: f64,
) -> Option<Graded> {
    if ev.kind != EventKind::Alert {
        return None;
    }
    let (from, to) = horizon(ev, lead_s, merge_gap_s);
    let (gap, ttc) = closest_approach(raw_ego, raw_other, from, to);
    let grade = if ev.collision_t.is_some() {
        Grade::Collision
    } else if ttc < SERIOUS_TTC_S || gap < SERIOUS_GAP_M {
        Grade::SeriousConflict
    } else {
        Grade::NoConflict
    };
    Some(Graded {
        grade,
        closest_gap_m: gap,
        closest_ttc_s: ttc,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_fault::{FaultVerdict, Party, Rule};
    use mlcp_testkit::scripted::{frame, Script};

    fn alert(t0: f64, t1: f64, tc: Option<f64>) -> Event {
        Event {
            ego_id: 0,
            other_id: 1,
            kind: EventKind::Alert,
            start_t: t0,
            end_t: t1,
            peak_score: Some(0.9),
            peak_t: Some(t0),
            collision_t: tc,
            lead_time_s: tc.map(|c| c - t0),
            source: Some("model"),
            fault: FaultVerdict {
                at_fault: Party::Unclear,
                at_fault_id: None,
                rule: Rule::Unclear,
                evidence: String::new(),
            },
        }
    }

    #[test]
    fn closest_approach_measures_gap_and_constant_velocity_ttc() {
        // The ego closes at 5 m/s on a leader 20 m ahead (centres): the gap between the boxes
        // shrinks from 15.5 m (cars 4.5 m long) and the TTC from 3.1 s.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 0.0, 20.0),
            ],
            0.1,
            2.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let (gap, ttc) = closest_approach(&e, &o, 0.0, 1.0);
        let l = e.length[0];
        assert!((gap - (20.0 - l - 5.0)).abs() < 0.05, "{gap}");
        assert!((ttc - (20.0 - l - 5.0) / 5.0).abs() < 0.06, "{ttc}");
        // Outside both tracks: nothing measured.
        let (gap, ttc) = closest_approach(&e, &o, 50.0, 60.0);
        assert!(gap.is_infinite() && ttc == MEASURED_TTC_S);
    }

    #[test]
    fn alerts_are_graded_by_outcome_and_closest_approach() {
        // Closing at 5 m/s from 15.5 m: TTC 1.5 s at 1.6 s, 1.0 s at 2.1 s.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 0.0, 20.0),
            ],
            0.1,
            6.0,
        );
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let g = |ev: &Event| grade_alert(ev, &e, &o, 1.0, 0.0).unwrap();
        assert_eq!(g(&alert(0.0, 0.2, None)).grade, Grade::NoConflict);
        let serious = g(&alert(0.5, 1.0, None));
        assert_eq!(serious.grade, Grade::SeriousConflict, "{serious:?}");
        assert!(serious.closest_ttc_s < 1.5);
        assert_eq!(g(&alert(0.0, 0.2, Some(3.1))).grade, Grade::Collision);
        let mut c = alert(0.0, 0.2, None);
        c.kind = EventKind::Collision;
        assert_eq!(grade_alert(&c, &e, &o, 1.0, 0.0), None);
    }
}
