//! Scanning scripted logs with the TTC rule and a recording scorer.

use super::*;
use mlcp_fault::{Party, Rule};
use mlcp_frame::{ActorTrack, Role};
use mlcp_testkit::scripted::{frame, Script};
use std::sync::Mutex;

/// Scores 1 when the centres are closer than `near_m`; records every `t_end` it saw.
struct NearScorer {
    near_m: f64,
    seen: Mutex<Vec<f64>>,
}

impl NearScorer {
    fn new(near_m: f64) -> Self {
        NearScorer {
            near_m,
            seen: Mutex::new(Vec::new()),
        }
    }
}

impl WindowScorer for NearScorer {
    fn name(&self) -> String {
        "near".into()
    }
    fn timing(&self) -> WindowTiming {
        WindowTiming {
            lead_s: 1.0,
            window_s: 2.0,
            step_s: 0.2,
        }
    }
    fn n_features(&self) -> usize {
        2
    }
    fn features(
        &self,
        _road: &mlcp_features::road::RoadFrame,
        _traffic: &mlcp_features::Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool {
        let (Some(e), Some(o)) = (ego.at(t_end), other.at(t_end)) else {
            return false;
        };
        out[0] = (o.x - e.x).hypot(o.y - e.y);
        out[1] = t_end;
        true
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        out.clear();
        let mut seen = self.seen.lock().unwrap();
        for r in rows.chunks_exact(2) {
            seen.push(r[1]);
            out.push(if r[0] < self.near_m { 0.9 } else { 0.1 });
        }
    }
    fn threshold(&self) -> f64 {
        0.5
    }
}

fn cut_in() -> Vec<Script> {
    vec![
        Script::new(0, 0.0, 0.0, 30.0),
        Script::new(1, 20.0, 3.5, 27.0).lane_change(1.0, 3.0, -3.5),
        Script::new(2, 80.0, -3.5, 30.0),
    ]
}

fn scan(f: &mlcp_frame::TrajectoryFrame, s: &dyn WindowScorer, st: &ScanSettings) -> LogScan {
    scan_frame(f, s, st, &FaultConfig::default()).unwrap()
}

#[test]
fn cut_in_collision_is_detected_alerted_and_blamed() {
    let f = frame(&cut_in(), 0.05, 8.0);
    let r = scan(&f, &TtcRule::default(), &ScanSettings::default());
    assert_eq!(r.n_collisions(), 1, "{:#?}", r.events);
    let c = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap();
    assert_eq!((c.ego_id, c.other_id), (0, 1));
    let tc = c.collision_t.unwrap();
    assert!((tc - 5.17).abs() < 0.01, "{tc}");
    let lead = c.lead_time_s.expect("alerted before the collision");
    assert!(lead > 1.0, "lead {lead}");
    assert_eq!(
        (c.fault.at_fault, c.fault.rule),
        (Party::Other, Rule::CutIn)
    );
    let a = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Alert)
        .unwrap();
    assert_eq!(a.collision_t, Some(tc));
    assert!((a.start_t + lead - tc).abs() < 1e-9);
    assert_eq!(r.egos, vec![0]);
    assert!((r.distance_km - 30.0 * 8.0 / 1000.0).abs() < 1e-6);
}

/// `start_substeps`: an alert run starts up to (N − 1)/N · R earlier, at the earliest R/N point
/// back from its grid start that still alerts, and nothing else changes (the same runs, ends and
/// collisions). The scorer alerts within `near` metres, set between the distances at 3.2 and
/// 3.3 s (the cut-in closes in), so on the R grid the run starts at 3.4 s and at R/2 at 3.3 s.
#[test]
fn alert_starts_are_refined_between_grid_points() {
    let f = frame(&cut_in(), 0.05, 8.0);
    let d = |t: f64| {
        let (e, o) = (f.tracks()[0].at(t).unwrap(), f.tracks()[1].at(t).unwrap());
        (o.x - e.x).hypot(o.y - e.y)
    };
    assert!(d(3.2) > d(3.3));
    let near_m = (d(3.2) + d(3.3)) / 2.0;
    let near = NearScorer::new(near_m);
    let alerts = |r: &LogScan| -> Vec<Event> {
        r.events
            .iter()
            .filter(|e| e.kind == EventKind::Alert)
            .cloned()
            .collect()
    };
    let lead = |r: &LogScan| {
        r.events
            .iter()
            .find(|e| e.kind == EventKind::Collision)
            .and_then(|e| e.lead_time_s)
            .unwrap()
    };
    let off = ScanSettings {
        start_substeps: 1,
        ..ScanSettings::default()
    };
    let grid = scan(&f, &near, &off);
    let a = alerts(&grid);
    assert_eq!(a.len(), 1, "{a:#?}");
    assert!((a[0].start_t - 3.4).abs() < 1e-9, "{a:#?}");
    assert_eq!(ScanSettings::default().start_substeps, 2, "the default");
    for n in [2, 4, 5] {
        let st = ScanSettings {
            start_substeps: n,
            ..off.clone()
        };
        let fine = scan(&f, &near, &st);
        let b = alerts(&fine);
        assert_eq!(b.len(), 1, "{b:#?}");
        assert_eq!(grid.n_collisions(), fine.n_collisions());
        assert_eq!(a[0].end_t, b[0].end_t);
        // The earliest point k·R/N back from 3.4 s (k < N) that is within `near`.
        let sub = 0.2 / f64::from(n);
        let mut want = a[0].start_t;
        for k in 1..n {
            let t = a[0].start_t - f64::from(k) * sub;
            if d(t) >= near_m {
                break;
            }
            want = t;
        }
        assert!(
            (b[0].start_t - want).abs() < 1e-9,
            "{n}: {b:#?} want {want}"
        );
        assert!(b[0].start_t < a[0].start_t, "{n}: the start moves");
        assert!((lead(&fine) - lead(&grid) - (a[0].start_t - want)).abs() < 1e-9);
    }
    let st = ScanSettings {
        start_substeps: 0,
        ..ScanSettings::default()
    };
    assert!(st.validate().is_err());
}

#[test]
fn safe_traffic_has_no_events() {
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 30.0),
            Script::new(1, 25.0, 3.5, 30.0),
            Script::new(2, -20.0, -3.5, 30.0),
        ],
        0.05,
        20.0,
    );
    let r = scan(&f, &TtcRule::default(), &ScanSettings::default());
    assert!(r.events.is_empty(), "{:#?}", r.events);
    assert!(r.n_windows > 0);
}

#[test]
fn windows_follow_the_r_grid_and_the_proximity_box() {
    // The other starts 100 m ahead (outside) and is 55 m ahead from t = 9 s (5 m/s closing).
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 30.0),
            Script::new(1, 100.0, 0.0, 25.0),
        ],
        0.1,
        12.0,
    );
    let sc = NearScorer::new(0.0);
    let r = scan(&f, &sc, &ScanSettings::default());
    let seen = sc.seen.lock().unwrap().clone();
    assert_eq!(r.n_windows, seen.len());
    let first = seen.iter().cloned().fold(f64::INFINITY, f64::min);
    // lon = 100 - 5 t <= 60 from t = 8 s (on the boundary: 8.0 or 8.2 by rounding).
    assert!((8.0 - 1e-9..=8.2 + 1e-9).contains(&first), "{first}");
    for t in &seen {
        assert!(
            ((t / 0.2).round() * 0.2 - t).abs() < 1e-9,
            "{t} off the grid"
        );
    }
    // Lateral: two lanes away (7 m) is outside 1.5 lane widths.
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 30.0),
            Script::new(1, 10.0, 7.0, 30.0),
        ],
        0.1,
        6.0,
    );
    assert_eq!(scan(&f, &sc, &ScanSettings::default()).n_windows, 0);
}

#[test]
fn windows_start_after_the_window_length_and_stop_at_contact() {
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 20.0, 0.0, 20.0),
        ],
        0.05,
        8.0,
    );
    let sc = NearScorer::new(12.0);
    let r = scan(&f, &sc, &ScanSettings::default());
    let seen = sc.seen.lock().unwrap().clone();
    let (lo, hi) = seen
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    assert!((lo - 2.0).abs() < 1e-9 && hi <= 3.1 + 1e-9, "{lo}..{hi}");
    let a = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Alert)
        .unwrap();
    // Centres < 12 m from t = 1.6 s; windows exist from 2 s.
    assert!((a.start_t - 2.0).abs() < 1e-9 && a.peak_score == Some(0.9));
    let c = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap();
    assert_eq!(c.fault.at_fault, Party::Ego, "{}", c.fault.evidence);
}

#[test]
fn batch_size_does_not_change_the_result() {
    let f = frame(&cut_in(), 0.05, 8.0);
    let small = ScanSettings {
        batch_size: 1,
        ..Default::default()
    };
    let a = scan(&f, &TtcRule::default(), &small);
    let b = scan(&f, &TtcRule::default(), &ScanSettings::default());
    assert_eq!(a.events, b.events);
}

#[test]
fn logs_without_an_ego_scan_every_vehicle_and_report_collisions_once() {
    let scripts: Vec<Script> = cut_in().into_iter().map(|s| s.role(Role::Other)).collect();
    let f = frame(&scripts, 0.05, 8.0);
    let r = scan(&f, &TtcRule::default(), &ScanSettings::default());
    assert_eq!(r.egos, vec![0, 1, 2]);
    assert_eq!(r.n_pairs, 6);
    assert_eq!(r.n_collisions(), 1);
    // Issue 12: each alert once per unordered pair (the two sides of one danger merge).
    let alerts: Vec<&Event> = r
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Alert && e.ego_id.min(e.other_id) == 0)
        .filter(|e| e.ego_id.max(e.other_id) == 1)
        .collect();
    assert_eq!(alerts.len(), 1, "{alerts:#?}");
    let c = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap();
    assert!(c.lead_time_s.is_some_and(|l| l > 1.0), "{c:?}");
    let chosen = ScanSettings {
        ego: EgoChoice::Actor(1),
        ..Default::default()
    };
    let r1 = scan(&f, &TtcRule::default(), &chosen);
    assert_eq!(r1.egos, vec![1]);
    let c = r1
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap();
    assert_eq!((c.ego_id, c.fault.at_fault), (1, Party::Ego));
}

#[test]
fn bad_ego_and_settings_are_errors() {
    let f = frame(&cut_in(), 0.1, 3.0);
    let st = ScanSettings {
        ego: EgoChoice::Actor(9),
        ..Default::default()
    };
    let e = scan_frame(&f, &TtcRule::default(), &st, &FaultConfig::default()).unwrap_err();
    assert!(
        e.to_string().contains("--ego 9") && e.to_string().contains("0, 1, 2"),
        "{e}"
    );
    for st in [
        ScanSettings {
            threshold: Some(1.5),
            ..Default::default()
        },
        ScanSettings {
            contact_step_s: 0.5,
            ..Default::default()
        },
        ScanSettings {
            batch_size: 0,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            scan_frame(&f, &TtcRule::default(), &st, &FaultConfig::default()),
            Err(ScanError::BadSetting { .. })
        ));
    }
}

#[test]
fn threshold_override_applies() {
    let f = frame(&cut_in(), 0.05, 8.0);
    let sc = NearScorer::new(1000.0); // scores 0.9 everywhere
    let never = ScanSettings {
        threshold: Some(0.95),
        ..Default::default()
    };
    assert_eq!(scan(&f, &sc, &never).n_alerts(), 0);
    assert!(scan(&f, &sc, &ScanSettings::default()).n_alerts() > 0);
}

/// Ego at y = 0 and another car drifting `depth` m into its left side for about 0.2 s (a
/// Gaussian bump of its y, with the matching lateral speed), both at 10 m/s throughout: a
/// recorded-style touch.
fn touch(depth: f64) -> mlcp_frame::TrajectoryFrame {
    let mut b = mlcp_frame::FrameBuilder::new();
    let (a, tau) = (0.05 + depth, 0.25);
    for k in 0..200 {
        let t = k as f64 * 0.05;
        let g = (-((t - 5.0) / tau).powi(2)).exp();
        let (y, vy) = (1.85 - a * g, a * g * 2.0 * (t - 5.0) / (tau * tau));
        for (id, y, vy) in [(0u64, 0.0, 0.0), (1, y, vy)] {
            let mut s = Script::new(id, 0.0, y, 10.0).sample(t);
            (s.y, s.vy) = (y, vy);
            b.push_sample(s);
        }
    }
    b.finish().unwrap().0
}

#[test]
fn a_recorded_touch_is_a_contact_not_a_collision() {
    // As recorded (smoother off, the figures untouched): a listed contact with its figures.
    let raw = ScanSettings {
        conditioning: mlcp_features::condition::ConditionConfig {
            smooth: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = scan(&touch(0.015), &TtcRule::default(), &raw);
    assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
    assert_eq!(r.n_contacts(), 1, "{:#?}", r.events);
    let c = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Contact)
        .unwrap();
    let ev: serde_json::Value = serde_json::from_str(&c.fault.evidence).unwrap();
    let depth = ev["contact"]["penetration_m"].as_f64().unwrap();
    assert!((depth - 0.015).abs() < 2e-3, "{ev}");
    let overlap = ev["contact"]["overlap_s"].as_f64().unwrap();
    assert!(overlap > 0.1 && overlap < 0.3, "{ev}");
    assert!(
        ev["contact"]["ego_speed_change_mps"]
            .as_f64()
            .unwrap()
            .abs()
            < 0.1
    );
    assert_eq!(ev["contact"]["is_contact"], serde_json::json!(true));
    // With the default smoother the 15 mm bump is mostly smoothed away: never a collision.
    let r = scan(&touch(0.015), &TtcRule::default(), &ScanSettings::default());
    assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
    // A deep one is a crash, smoothed or not.
    for st in [raw, ScanSettings::default()] {
        let r = scan(&touch(0.5), &TtcRule::default(), &st);
        assert_eq!(
            (r.n_collisions(), r.n_contacts()),
            (1, 0),
            "{:#?}",
            r.events
        );
    }
}

#[test]
fn a_log_that_ends_at_the_contact_is_a_collision_flagged_so() {
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 20.0, 0.0, 20.0),
        ],
        0.05,
        3.15,
    );
    let r = scan(&f, &TtcRule::default(), &ScanSettings::default());
    let c = r
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap();
    let ev: serde_json::Value = serde_json::from_str(&c.fault.evidence).unwrap();
    assert_eq!(
        ev["contact"]["ends_at_contact"],
        serde_json::json!(true),
        "{ev}"
    );
}

#[test]
fn nothing_is_interpolated_across_a_gap() {
    // The leader's track has a 2 s hole around the moment the ego would hit it; on either
    // side the boxes are apart. Linear interpolation across the hole would "find" contact.
    let scripts = [
        Script::new(0, 0.0, 0.0, 25.0),
        Script::new(1, 40.0, 0.0, 20.0),
    ];
    let mut b = mlcp_frame::FrameBuilder::new().trusted();
    for k in 0..240 {
        let t = k as f64 * 0.05;
        for sc in &scripts {
            let mut s = sc.sample(t);
            if sc.id == 1 {
                if (6.0..8.0).contains(&t) {
                    continue;
                }
                // After the hole the leader is one lane over.
                if t >= 8.0 {
                    s.y = 3.5;
                }
            }
            b.push_sample(s);
        }
    }
    let f = b.finish().unwrap().0;
    let sc = NearScorer::new(1000.0);
    let r = scan(&f, &sc, &ScanSettings::default());
    assert_eq!(r.n_gaps, 1);
    assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
    for &t in sc.seen.lock().unwrap().iter() {
        // No window ends in the hole, nor within Y = 2 s after it.
        assert!(!(6.0..10.0 - 1e-9).contains(&t), "window ending at {t}");
    }
}

#[test]
fn only_the_scanned_classes_are_paired_with_the_ego() {
    let mut b = mlcp_frame::FrameBuilder::new();
    for sc in cut_in() {
        for k in 0..160 {
            let mut raw = mlcp_frame::RawSample::from(sc.sample(k as f64 * 0.05));
            raw.class = if sc.id == 1 {
                mlcp_frame::ObjectClass::Pedestrian
            } else {
                mlcp_frame::ObjectClass::Car
            };
            b.push(raw);
        }
    }
    let f = b.finish().unwrap().0;
    let r = scan(&f, &TtcRule::default(), &ScanSettings::default());
    assert!(r.events.iter().all(|e| e.other_id != 1), "{:#?}", r.events);
    let all = ScanSettings {
        classes: mlcp_frame::ObjectClass::ALL.to_vec(),
        ..Default::default()
    };
    assert_eq!(scan(&f, &TtcRule::default(), &all).n_collisions(), 1);
}

/// A cut-in on a road of 3.0 m lanes with traffic in four lanes: with `lane_width_auto` the
/// width is estimated (and noted in the evidence), and the proximity box shrinks with it (a car
/// 4.8 m across is within 1.5 lanes of 3.5 m, not of 3.0 m); alone, the pair falls back to the
/// default with a note; without `auto`, nothing is noted.
#[test]
fn lane_width_auto_is_estimated_from_traffic_or_falls_back() {
    let w = 3.0;
    let mut scripts = vec![
        Script::new(0, 0.0, 0.0, 30.0),
        Script::new(1, 20.0, w, 27.0).lane_change(1.0, 3.0, -w),
    ];
    for (id, x, d) in [
        (2, 60.0, -w),
        (3, -30.0, 2.0 * w),
        (4, 90.0, w),
        (5, -60.0, 0.0),
    ] {
        scripts.push(Script::new(id, x, d, 30.0));
    }
    let mut b = mlcp_frame::FrameBuilder::new().trusted();
    for k in 0..=600 {
        let t = k as f64 * 0.05;
        scripts.iter().for_each(|s| b.push_sample(s.sample(t)));
        // From 10 to 14 s beside the ego, 4.8 m across: in proximity for 3.5 m lanes, not for
        // 3.0 m (briefly: one car between lanes for long would blur the estimate).
        if (10.0..=14.0).contains(&t) {
            b.push_sample(Script::new(6, 5.0, -4.8, 30.0).sample(t));
        }
    }
    let f = b.finish().unwrap().0;
    let sc = NearScorer::new(0.0);
    let mut st = ScanSettings::default();
    let fixed = scan(&f, &sc, &st);
    st.proximity.lane_width_auto = true;
    let auto = scan(&f, &sc, &st);
    let evidence = |r: &LogScan| -> serde_json::Value {
        let c = r.events.iter().find(|e| e.kind == EventKind::Collision);
        serde_json::from_str(&c.expect("the cut-in collides").fault.evidence).unwrap()
    };
    assert!(evidence(&fixed).get("lane_width").is_none());
    let lw = &evidence(&auto)["lane_width"];
    assert!((lw["m"].as_f64().unwrap() - w).abs() < 0.05, "{lw}");
    assert_eq!(lw["source"], "estimated from the other traffic");
    // Only actor 6's windows differ (actor 3, two lanes over, is outside either way).
    assert_eq!(
        fixed.n_windows,
        auto.n_windows + 11,
        "2 s of actor 6's windows on the R grid"
    );
    // Only the ego and the cut-in over 15 s: too little traffic (16 offsets, 1 per second).
    let f = frame(&scripts[..2], 0.05, 15.0);
    let lone = scan(&f, &sc, &st);
    let lw = &evidence(&lone)["lane_width"];
    assert_eq!(
        (lw["m"].as_f64(), lw["source"].as_str()),
        (
            Some(3.5),
            Some("default: too little traffic to estimate it")
        )
    );
}

/// Two cars side by side at 10 m/s; the other's lateral offset from the ego is `y(t)`.
fn side_by_side(y: impl Fn(f64) -> f64, duration: f64) -> mlcp_frame::TrajectoryFrame {
    let mut b = mlcp_frame::FrameBuilder::new();
    let n = (duration / 0.05).round() as usize;
    for k in 0..=n {
        let t = k as f64 * 0.05;
        let vy = (y(t + 0.025) - y(t - 0.025)) / 0.05;
        for (id, y, vy) in [(0u64, 0.0, 0.0), (1, y(t), vy)] {
            let mut s = Script::new(id, 0.0, y, 10.0).sample(t);
            (s.y, s.vy) = (y, vy);
            b.push_sample(s);
        }
    }
    b.finish().unwrap().0
}

fn of_kind(r: &LogScan, k: EventKind) -> Vec<&Event> {
    r.events.iter().filter(|e| e.kind == k).collect()
}

fn artefact_reason(e: &Event) -> String {
    let ev: serde_json::Value = serde_json::from_str(&e.fault.evidence).unwrap();
    ev["contact"]["artefact"].as_str().unwrap_or("").to_string()
}

#[test]
fn boxes_that_overlap_from_the_first_sample_are_a_track_artefact() {
    // 0.3 m of overlap from t = 0 to the end, both driving on: no crash led up to it.
    let f = side_by_side(|_| 1.5, 6.0);
    for st in [
        ScanSettings::default(),
        ScanSettings {
            conditioning: mlcp_features::condition::ConditionConfig {
                smooth: false,
                ..Default::default()
            },
            ..Default::default()
        },
    ] {
        let r = scan(&f, &TtcRule::default(), &st);
        assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
        let a = of_kind(&r, EventKind::Artefact);
        assert_eq!(a.len(), 1, "{:#?}", r.events);
        assert_eq!(artefact_reason(a[0]), "overlap_at_first_sample");
        // No window ends inside the artefact's overlap, so nothing is alerted on it.
        assert_eq!(r.n_alerts(), 0, "{:#?}", r.events);
    }
}

#[test]
fn a_long_overlap_with_no_change_in_motion_is_a_track_artefact() {
    // The other's box slides 0.35 m into the ego's at t ≈ 2 s and stays there for 4 s while
    // both keep 10 m/s and their headings: boxes that overlap, vehicles that never crash.
    let y = |t: f64| 1.85 - 0.35 * ((t - 2.0) / 0.4).clamp(0.0, 1.0);
    let raw = ScanSettings {
        conditioning: mlcp_features::condition::ConditionConfig {
            smooth: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = scan(&side_by_side(y, 6.0), &TtcRule::default(), &raw);
    assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
    let a = of_kind(&r, EventKind::Artefact);
    assert_eq!(a.len(), 1, "{:#?}", r.events);
    assert_eq!(artefact_reason(a[0]), "overlap_without_motion_change");
    assert!(a[0].end_t - a[0].start_t > 3.0, "{:?}", a[0]);
    // The same overlap that ends the log is a collision: there is no "after" to show it calm.
    let r = scan(&side_by_side(y, 2.3), &TtcRule::default(), &raw);
    assert_eq!(r.n_collisions(), 1, "{:#?}", r.events);
}

#[test]
fn a_log_that_ends_with_the_boxes_close_is_no_collision() {
    // Closing at 10 m/s, the log ends with 0.1 m left between the boxes: `ends_close`.
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 20.0),
            Script::new(1, 10.0, 0.0, 10.0),
        ],
        0.01,
        0.54,
    );
    let raw = ScanSettings {
        conditioning: mlcp_features::condition::ConditionConfig {
            smooth: false,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = scan(&f, &TtcRule::default(), &raw);
    assert_eq!(r.n_collisions(), 0, "{:#?}", r.events);
    let e = of_kind(&r, EventKind::EndsClose);
    assert_eq!(e.len(), 1, "{:#?}", r.events);
    let ev: serde_json::Value = serde_json::from_str(&e[0].fault.evidence).unwrap();
    assert!(
        (ev["contact"]["gap_at_end_m"].as_f64().unwrap() - 0.1).abs() < 1e-3,
        "{ev}"
    );
    assert_eq!(EventKind::EndsClose.as_str(), "ends_close");
}
