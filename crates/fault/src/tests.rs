//! Fault rules on scripted encounters with known responsibility.

use super::*;
use mlcp_frame::geom::Obb;
use mlcp_frame::{ActorTrack, TrajectoryFrame};
use mlcp_testkit::scripted::{frame, Script};

fn obb(tr: &ActorTrack, t: f64) -> Obb {
    let s = tr.at(t).unwrap();
    s.obb()
}

/// First contact by brute force at 1 ms.
fn contact(f: &TrajectoryFrame, a: u64, b: u64) -> Option<f64> {
    let (ta, tb) = (f.track(a)?, f.track(b)?);
    let end = ta.time_range().1.min(tb.time_range().1);
    (0..=(end * 1000.0) as usize)
        .map(|k| k as f64 / 1000.0)
        .find(|&t| obb(&ta, t).overlaps(&obb(&tb, t)))
}

fn judge(scripts: &[Script]) -> (FaultVerdict, f64) {
    let f = frame(scripts, 0.05, 12.0);
    let tc = contact(&f, 0, 1).expect("scripted collision");
    let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
    (
        attribute(&road(&e), &e, &o, tc, &FaultConfig::default()),
        tc,
    )
}

fn road(ego: &ActorTrack) -> mlcp_features::road::RoadFrame {
    mlcp_features::road::RoadFrame::from_track(ego, 3.5)
}

fn evidence(v: &FaultVerdict) -> serde_json::Value {
    serde_json::from_str(&v.evidence).unwrap()
}

#[test]
fn cut_in_blames_the_lane_changer() {
    let (v, tc) = judge(&[
        Script::new(0, 0.0, 0.0, 30.0),
        Script::new(1, 20.0, 3.5, 27.0).lane_change(1.0, 3.0, -3.5),
    ]);
    assert!(tc > 3.0, "{tc}");
    assert_eq!(v.rule, Rule::CutIn, "{}", v.evidence);
    assert_eq!((v.at_fault, v.at_fault_id), (Party::Other, Some(1)));
    let ev = evidence(&v);
    assert_eq!(ev["lane_changer"], 1);
    let start = ev["lane_change_start_t"].as_f64().unwrap();
    assert!((1.0..2.5).contains(&start), "{start}");
    assert!(ev["blame_d_min_long_m"].as_f64().unwrap() > ev["blame_gap_long_m"].as_f64().unwrap());
}

#[test]
fn ego_cutting_in_is_at_fault() {
    let (v, _) = judge(&[
        Script::new(0, 20.0, 3.5, 27.0).lane_change(1.0, 3.0, -3.5),
        Script::new(1, 0.0, 0.0, 30.0),
    ]);
    assert_eq!(v.rule, Rule::CutIn, "{}", v.evidence);
    assert_eq!((v.at_fault, v.at_fault_id), (Party::Ego, Some(0)));
}

#[test]
fn tailgating_ego_that_does_not_brake_is_at_fault() {
    let (v, _) = judge(&[
        Script::new(0, 0.0, 0.0, 25.0),
        Script::new(1, 30.0, 0.0, 25.0).brake(2.0, 5.0),
    ]);
    assert_eq!(v.rule, Rule::RearEnd, "{}", v.evidence);
    assert_eq!((v.at_fault, v.at_fault_id), (Party::Ego, Some(0)));
    assert_eq!(evidence(&v)["rear_id"], 0);
}

#[test]
fn leader_crash_stop_blames_the_leader_when_the_follower_braked() {
    let (v, _) = judge(&[
        Script::new(0, 0.0, 0.0, 25.0).brake(1.5, 4.5),
        Script::new(1, 70.0, 0.0, 25.0).brake(1.0, 20.0),
    ]);
    assert_eq!(v.rule, Rule::FrontHardBrake, "{}", v.evidence);
    assert_eq!((v.at_fault, v.at_fault_id), (Party::Other, Some(1)));
}

#[test]
fn other_rear_ending_the_ego_is_at_fault() {
    let (v, _) = judge(&[
        Script::new(0, 30.0, 0.0, 20.0).brake(2.0, 3.0),
        Script::new(1, 0.0, 0.0, 28.0),
    ]);
    assert_eq!(v.rule, Rule::RearEnd, "{}", v.evidence);
    assert_eq!((v.at_fault, v.at_fault_id), (Party::Other, Some(1)));
}

#[test]
fn both_changing_lanes_is_unclear_with_a_reason() {
    let (v, _) = judge(&[
        Script::new(0, 0.0, 0.0, 28.0).lane_change(1.0, 3.0, 1.75),
        Script::new(1, 4.0, 3.5, 28.0).lane_change(1.0, 3.0, -1.75),
    ]);
    assert_eq!(v.at_fault, Party::Unclear, "{}", v.evidence);
    assert!(evidence(&v)["reason"].as_str().unwrap().contains("both"));
}

#[test]
fn safe_alert_span_is_unclear() {
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 100.0, 3.5, 25.0),
        ],
        0.05,
        10.0,
    );
    let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
    let v = attribute_span(&road(&e), &e, &o, 2.0, 6.0, &FaultConfig::default());
    assert_eq!((v.at_fault, v.rule), (Party::Unclear, Rule::Unclear));
    assert!(v.evidence.contains("RSS-safe"));
    let v = attribute(&road(&e), &e, &o, 5.0, &FaultConfig::default());
    assert_eq!(v.at_fault, Party::Unclear);
}

#[test]
fn alert_on_a_near_miss_cut_in_names_the_cutter() {
    // Cuts in 12 m ahead at equal speed: no contact, but dangerous under RSS.
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 28.0),
            Script::new(1, 12.0, 3.5, 28.0).lane_change(2.0, 3.0, -3.5),
        ],
        0.05,
        10.0,
    );
    assert!(contact(&f, 0, 1).is_none());
    let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
    let v = attribute_span(&road(&e), &e, &o, 1.0, 8.0, &FaultConfig::default());
    assert_eq!(
        (v.rule, v.at_fault_id),
        (Rule::CutIn, Some(1)),
        "{}",
        v.evidence
    );
}
