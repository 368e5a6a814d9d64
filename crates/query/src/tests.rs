//! Whole queries on scripted logs, scored with the time-to-collision rule (no model file needed):
//! the paper's guard-rail example, collision numbering, the event-numbering contract, and the
//! typed errors.

use super::report::MomentKind;
use super::*;
use mlcp_scan::{scan_frame, EventKind, TtcRule, WindowScorer};
use mlcp_testkit::scripted::{frame, Script};

fn settings(sel: Selection) -> QuerySettings {
    QuerySettings::new(sel, FaultConfig::default())
}

/// The guard-rail example: actor 1 drifts from the left lane into the ego's lane beside it; the
/// ego swerves right out of its way (onto the rail, which the log does not show) and is never
/// touched.
fn guard_rail() -> mlcp_frame::TrajectoryFrame {
    frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0).lane_change(2.8, 2.0, -3.5),
            Script::new(1, 3.0, 3.5, 25.0).lane_change(2.0, 3.0, -3.5),
        ],
        0.05,
        8.0,
    )
}

#[test]
fn guard_rail_encroacher_is_at_fault_without_contact() {
    let f = guard_rail();
    let mut s = settings(Selection::At(4.0));
    s.before_s = 3.0;
    let r = query(&f, "guard_rail", &TtcRule::default(), &s).unwrap();
    assert!(r.collision.is_none());
    let fault = r.fault.as_ref().expect("a fault decision");
    assert_eq!(fault.at_fault_id, Some(1), "{fault:?}");
    assert_eq!(
        (fault.at_fault.as_str(), fault.rule.as_str()),
        ("other", "cut_in")
    );
    assert_eq!(r.focus_id, Some(1));
    // The ego's swerve shows as a lane change to the right.
    let lc = &r.ego.lane_changes;
    assert_eq!(lc.len(), 1, "{lc:?}");
    assert_eq!((lc[0].from_lane, lc[0].to_lane), (0, -1));
    let cf = r.counterfactuals.as_ref().unwrap();
    assert!(cf.braking.is_none() && cf.braking_skipped.is_some());
    // Never touched: the smallest gap stays positive.
    assert!(r.focus().unwrap().min_gap_m.unwrap() > 0.5);
}

/// The ego rear-ends actor 1 (braking ahead) at ~3.3 s and, driving on through it, actor 2
/// (slower, further ahead) later.
fn two_collisions() -> mlcp_frame::TrajectoryFrame {
    frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 20.0, 0.0, 25.0).brake(1.0, 6.0),
            Script::new(2, 80.0, 0.0, 15.0),
        ],
        0.05,
        10.0,
    )
}

#[test]
fn collisions_are_numbered_in_time_order() {
    let f = two_collisions();
    let rule = TtcRule::default();
    let first = query(&f, "two", &rule, &settings(Selection::Collision(1))).unwrap();
    let second = query(&f, "two", &rule, &settings(Selection::Collision(2))).unwrap();
    assert_eq!((first.focus_id, second.focus_id), (Some(1), Some(2)));
    assert!(first.moment.t < second.moment.t);
    assert_eq!(first.moment.of, Some(2));
    assert_eq!(first.moment.kind, MomentKind::Collision);
    let ev = first
        .moment
        .event
        .as_ref()
        .expect("the scanner's collision row");
    assert_eq!(ev.kind, EventKind::Collision);
    assert!((ev.start_t - first.moment.t).abs() < 1e-9);
    assert_eq!(first.fault.as_ref().unwrap().at_fault_id, Some(0));
    match query(&f, "two", &rule, &settings(Selection::Collision(3))) {
        Err(e @ QueryError::NoSuchCollision { count: 2, .. }) => {
            let m = e.to_string();
            assert!(m.contains("the log has 2 collision(s): 1: t = "), "{m}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn event_n_is_the_scans_nth_event() {
    let f = two_collisions();
    let rule = TtcRule::default();
    let s = settings(Selection::Event(1));
    let scan = scan_frame(&f, &rule, &s.scan, &s.fault).unwrap();
    assert!(scan.events.len() >= 3);
    for (i, e) in scan.events.iter().enumerate() {
        let r = query(&f, "two", &rule, &settings(Selection::Event(i + 1))).unwrap();
        assert_eq!(r.moment.event.as_ref(), Some(e), "event {}", i + 1);
        assert_eq!(r.focus_id, Some(e.other_id));
    }
    let n = scan.events.len() + 1;
    assert!(matches!(
        query(&f, "two", &rule, &settings(Selection::Event(n))),
        Err(QueryError::NoSuchEvent { .. })
    ));
}

#[test]
fn bad_requests_are_typed_errors() {
    let f = two_collisions();
    let rule = TtcRule::default();
    let run = |s: QuerySettings| query(&f, "two", &rule, &s).unwrap_err();
    assert!(matches!(
        run(settings(Selection::At(10.5))),
        QueryError::TimeOutsideLog { start, end, .. } if start == 0.0 && (end - 10.0).abs() < 1e-9
    ));
    let mut s = settings(Selection::At(1.0));
    s.actor = Some(7);
    let e = run(s);
    assert!(e.to_string().contains("(actors: 0, 1, 2)"), "{e}");
    let mut s = settings(Selection::At(1.0));
    s.after_s = f64::NAN;
    assert!(matches!(
        run(s),
        QueryError::BadSetting {
            flag: "--after",
            ..
        }
    ));
    let no_ego = frame(
        &[Script::new(3, 0.0, 0.0, 20.0).role(mlcp_frame::Role::Other)],
        0.1,
        2.0,
    );
    assert!(matches!(
        query(&no_ego, "x", &rule, &settings(Selection::At(1.0))),
        Err(QueryError::NoEgo { .. })
    ));
}

/// A car passing in the next lane on a 250 m curve (either way): the plot's road coordinates
/// keep it in the next lane's band the whole window, as `lane` says, and the plot draws.
#[test]
fn next_lane_car_on_a_curve_stays_in_its_lane_band() {
    let straight = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, -20.0, 3.5, 30.0),
        ],
        0.05,
        12.0,
    );
    for kappa in [1.0 / 250.0, -1.0 / 250.0] {
        let f = mlcp_sim::bend_frame(&straight, kappa).unwrap();
        let mut s = settings(Selection::At(8.0));
        s.before_s = 6.0;
        let r = query(&f, "curve", &TtcRule::default(), &s).unwrap();
        let w = r.road.lane_width_m;
        let a = r.actors.iter().find(|a| a.actor_id == 1).unwrap();
        assert!(a.rows.len() >= 20, "{}", a.rows.len());
        for row in &a.rows {
            assert!(row.d_m > 0.5 * w && row.d_m < 1.5 * w, "{kappa}: {row:?}");
            assert_eq!(row.lane, 1);
        }
        assert!(r.ego.rows.iter().all(|e| e.d_m.abs() < 0.1));
        // The world chord through the ego's start (the old picture) leaves the lane band.
        let (ux, uy) = (r.road.ux, r.road.uy);
        let (x0, y0) = (r.ego.rows[0].x, r.ego.rows[0].y);
        let chord_d = |x: f64, y: f64| -(x - x0) * uy + (y - y0) * ux;
        assert!(a
            .rows
            .iter()
            .any(|row| chord_d(row.x, row.y) > 1.5 * w || chord_d(row.x, row.y) < 0.5 * w));
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("q.png");
        super::plot::write_plot(&r, &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
        if let Some(keep) = std::env::var_os("MLCP_AUDIT_KEEP_PLOTS") {
            let name = format!(
                "query_curve_{}.png",
                if kappa > 0.0 { "left" } else { "right" }
            );
            std::fs::copy(&png, std::path::Path::new(&keep).join(name)).unwrap();
        }
    }
}

/// The timeline's scores are the scan's: the query conditions the whole log as `scan` does
/// before it cuts the window (it once scored the raw tracks, which differ from the smoothed ones
/// under tracker noise), so each alert's windows in the timeline start and end where the scan's
/// alert does, and its peak has the scan's score.
#[test]
fn timeline_scores_are_the_scans_scores_under_tracker_noise() {
    let noise = mlcp_features::condition::noise::TrackerNoise {
        sigma_pos_m: 0.3,
        sigma_vel_mps: 0.6,
        drop_fraction: 0.0,
        ..Default::default()
    };
    let rule = TtcRule::default();
    let mut checked = 0;
    let mut off_grid = 0;
    for seed in 1..=4 {
        let f = mlcp_features::condition::noise::degrade(&two_collisions(), &noise, seed).unwrap();
        let s = settings(Selection::Event(1));
        let scan = scan_frame(&f, &rule, &s.scan, &s.fault).unwrap();
        for (i, e) in scan.events.iter().enumerate() {
            if e.kind != EventKind::Alert {
                continue;
            }
            let r = query(&f, "noisy", &rule, &settings(Selection::Event(i + 1))).unwrap();
            let a = r.actors.iter().find(|a| a.actor_id == e.other_id).unwrap();
            let alerting: Vec<f64> = a
                .rows
                .iter()
                .filter(|row| row.alert)
                .map(|row| row.t)
                .collect();
            let what = format!(
                "seed {seed}, event {}: {e:?}, timeline alerts {alerting:?}",
                i + 1
            );
            // The timeline has a row at the scan's alert start, also where `scan` placed it
            // between two grid steps (`ScanSettings::start_substeps`), and it alerts there.
            let first = alerting
                .iter()
                .copied()
                .find(|&t| t >= e.start_t - 1e-9)
                .expect(&what);
            assert!((first - e.start_t).abs() < 1e-9, "{what}");
            let r_s = rule.timing().step_s;
            if timeline::off_grid(e.start_t, r_s) {
                off_grid += 1;
            }
            assert!(
                !alerting
                    .iter()
                    .any(|&t| t < e.start_t - 1e-9 && t > e.start_t - 1.0),
                "{what}"
            );
            let peak = a
                .rows
                .iter()
                .find(|row| (row.t - e.peak_t.unwrap()).abs() < 1e-9);
            assert_eq!(peak.and_then(|row| row.score), e.peak_score, "{what}");
            checked += 1;
        }
    }
    assert!(checked >= 4, "{checked} alerts checked");
    assert!(
        off_grid >= 1,
        "no alert started between grid steps: the case is not tested"
    );
}
