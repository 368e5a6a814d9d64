//! Tests of the report's numbers on hand-made scan records.

use super::*;
use crate::group::UNMAPPED;

fn scan(dir: &str, sha: &str) -> ScanInfo {
    ScanInfo {
        dir: dir.into(),
        scorer: "mlcp:default".into(),
        model_name: "default".into(),
        model_data_sha256: sha.into(),
        model_tool_version: "0.1.0".into(),
        model_source: "embedded:default.mlcp".into(),
        model_sha256: String::new(),
        threshold: Some(0.86),
        has_traces: true,
        settings: serde_json::Value::Null,
        fault_config: serde_json::Value::Null,
    }
}

fn log(scan: usize, name: &str, status: &str, hours: f64, km: f64) -> LogRec {
    LogRec {
        scan,
        log: name.into(),
        status: status.into(),
        error: if status == "error" {
            "bad CRC".into()
        } else {
            String::new()
        },
        driven_s: (status == "ok").then_some(hours * 3600.0),
        distance_km: (status == "ok").then_some(km),
        n_actors: (status == "ok").then_some(4),
    }
}

fn event(scan: usize, log: &str, collision: bool, fault: &str, lead: Option<f64>) -> EventRec {
    EventRec {
        scan,
        log: log.into(),
        number: 1,
        ego_id: 0,
        other_id: 1,
        collision,
        start_t: 1.0,
        end_t: 2.0,
        peak_score: (!collision).then_some(0.9),
        collision_t: lead.map(|_| 3.0),
        lead_time_s: lead,
        at_fault: fault.into(),
        rule: if fault == "ego" { "rear_end" } else { "cut_in" }.into(),
        closing_speed_mps: collision.then_some(5.0),
        min_gap_m: Some(0.5),
        min_ttc_s: Some(1.2),
        evidence: r#"{"blame_t":0.5}"#.into(),
        grade: None,
    }
}

fn fleet_set() -> ScanSet {
    ScanSet {
        scans: vec![scan("s1", "aaa"), scan("s2", "aaa")],
        logs: vec![
            log(0, "v1/a.mcap", "ok", 1.0, 80.0),
            log(0, "v1/b.mcap", "ok", 1.0, 20.0),
            log(0, "v1/c.mcap", "error", 0.0, 0.0),
            log(1, "v2/d.mcap", "ok", 2.0, 100.0),
            log(1, "v2/e.txt", "skipped", 0.0, 0.0),
        ],
        events: vec![
            event(0, "v1/a.mcap", false, "other", Some(1.5)),
            event(0, "v1/a.mcap", true, "other", Some(1.5)),
            event(0, "v1/b.mcap", false, "ego", None),
            event(1, "v2/d.mcap", true, "ego", None),
        ],
    }
}

#[test]
fn fleet_exposure_counts_and_rates() {
    let r = build(&fleet_set(), &ReportOptions::default());
    let f = &r.fleet;
    assert_eq!(
        f.logs,
        LogCounts {
            read: 3,
            failed: 1,
            skipped: 1
        }
    );
    assert!((f.exposure.hours - 4.0).abs() < 1e-12);
    assert!((f.exposure.km - 200.0).abs() < 1e-12);
    assert_eq!(f.exposure.actors_met, 9);
    assert_eq!(
        (
            f.counts.alerts,
            f.counts.collisions,
            f.counts.at_fault_collisions
        ),
        (2, 2, 1)
    );
    assert_eq!(f.counts.alerted_collisions, 1);
    // 2 alerts / 200 km = 10 per 1,000 km; 2 / 4 h = 0.5 per hour; 2 / 200 km = 10,000 per M km.
    assert_eq!(f.rates.alerts_per_1k.value, Some(10.0));
    assert_eq!(f.rates.alerts_per_hour.value, Some(0.5));
    assert_eq!(f.rates.collisions_per_1m.value, Some(10_000.0));
    let (lo, hi) = crate::stats::garwood(2, 0.95);
    assert!((f.rates.collisions_per_1m.lo.unwrap() - lo / 200.0 * 1e6).abs() < 1e-6);
    assert!((f.rates.collisions_per_1m.hi.unwrap() - hi / 200.0 * 1e6).abs() < 1e-6);
    assert!(!r.mixed_models);
    assert!(r.notices.iter().any(|n| n.kind == "failed_logs"));
    assert_eq!(r.failed_logs.len(), 1);
    assert_eq!(r.severity.collisions_alerted_1s, 1);
    assert_eq!(r.fault.collisions_ego_share, Some(0.5));
    assert_eq!(r.worst_events[0].kind, "collision");
}

#[test]
fn grouping_by_folder_splits_exposure_and_events() {
    let o = ReportOptions {
        group_by: Some(GroupBy::Folder),
        ..ReportOptions::default()
    };
    let r = build(&fleet_set(), &o);
    let names: Vec<&str> = r.groups.iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names, ["v1", "v2"]);
    let (v1, v2) = (&r.groups[0], &r.groups[1]);
    assert_eq!((v1.logs.read, v1.logs.failed), (2, 1));
    assert!((v1.exposure.km - 100.0).abs() < 1e-12);
    assert_eq!((v1.counts.alerts, v1.counts.collisions), (2, 1));
    assert_eq!((v2.counts.alerts, v2.counts.at_fault_collisions), (0, 1));
    // Zero alerts: value 0, upper bound 3.689 / 100 km * 1000.
    let a = &v2.rates.alerts_per_1k;
    assert!(a.upper_bound_only && a.value == Some(0.0) && a.lo == Some(0.0));
    assert!((a.hi.unwrap() - 36.888_79).abs() < 1e-3);
    // Groups add up to the fleet.
    let sum: f64 = r.groups.iter().map(|g| g.exposure.km).sum();
    assert!((sum - r.fleet.exposure.km).abs() < 1e-9);
    assert_eq!(r.worst_events[0].group.as_deref(), Some("v1"));
}

#[test]
fn grouping_by_meta_field_marks_unmapped_logs() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("meta.csv");
    std::fs::write(&p, "log,vehicle\na.mcap,car-7\nv1/b.mcap,car-7\n").unwrap();
    let meta = Meta::load(&p).unwrap();
    let o = ReportOptions {
        group_by: Some(GroupBy::parse("vehicle", Some(&meta)).unwrap()),
        meta: Some(meta),
        ..ReportOptions::default()
    };
    let r = build(&fleet_set(), &o);
    let car = r.groups.iter().find(|g| g.name == "car-7").unwrap();
    assert_eq!(car.logs.read, 2);
    assert_eq!(car.counts.alerts, 2);
    let un = r.groups.iter().find(|g| g.name == UNMAPPED).unwrap();
    assert_eq!(un.logs.read + un.logs.failed + un.logs.skipped, 3);
    assert!(r.notices.iter().any(|n| n.kind == "unmapped_logs"));
    assert_eq!(r.group_by.as_deref(), Some("vehicle"));
}

#[test]
fn baseline_ratio_and_miles() {
    let o = ReportOptions {
        baseline: Some(2_000.0),
        units: Units::Mi,
        ..ReportOptions::default()
    };
    let r = build(&fleet_set(), &o);
    let miles = 200.0 / KM_PER_MI;
    assert!((r.fleet.exposure.distance - miles).abs() < 1e-9);
    let rate = 2.0 / miles * 1e6;
    let b = r.fleet.baseline.as_ref().unwrap();
    assert!((b.collisions.value.unwrap() - rate / 2_000.0).abs() < 1e-9);
    let hi = r.fleet.rates.collisions_per_1m.hi.unwrap();
    assert!((b.collisions.hi.unwrap() - hi / 2_000.0).abs() < 1e-9);
    assert_eq!(r.units, "mi");
}

#[test]
fn empty_failed_zero_exposure_and_mixed_models_are_notices_not_nans() {
    let empty = build(&ScanSet::default(), &ReportOptions::default());
    assert!(empty.notices.iter().any(|n| n.kind == "empty"));
    assert_eq!(empty.fleet.rates.alerts_per_1k.value, None);
    let json = serde_json::to_string(&empty).unwrap();
    assert!(!json.contains("NaN") && !json.contains("null,null,null,null"));

    let failed = ScanSet {
        scans: vec![scan("s1", "aaa")],
        logs: vec![log(0, "a.mcap", "error", 0.0, 0.0)],
        events: vec![],
    };
    let r = build(&failed, &ReportOptions::default());
    assert!(r.notices.iter().any(|n| n.kind == "no_logs_read"));
    assert_eq!(r.fleet.rates.collisions_per_1m.hi, None);

    let zero = ScanSet {
        scans: vec![scan("s1", "aaa")],
        logs: vec![log(0, "a.mcap", "ok", 0.0, 0.0)],
        events: vec![event(0, "a.mcap", false, "other", None)],
    };
    let r = build(&zero, &ReportOptions::default());
    assert!(r.notices.iter().any(|n| n.kind == "zero_exposure"));
    assert_eq!(r.fleet.rates.alerts_per_hour.value, None);

    let mut mixed = fleet_set();
    mixed.scans[1].model_data_sha256 = "bbb".into();
    let r = build(&mixed, &ReportOptions::default());
    assert!(r.mixed_models);
    let n = r.notices.iter().find(|n| n.kind == "mixed_models").unwrap();
    assert!(
        n.message.contains("s1") && n.message.contains("s2"),
        "{n:?}"
    );
}

/// Alerts graded a serious conflict are counted and rated per hour beside the alerts; alerts
/// without a grade (older scans) count as ungraded, not as conflicts.
#[test]
fn serious_conflicts_are_counted_per_exposure() {
    let mut set = fleet_set();
    set.events[0].grade = Some("collision".into());
    set.events[2].grade = Some("serious_conflict".into());
    let mut extra = event(1, "v2/d.mcap", false, "other", None);
    extra.grade = Some("no_conflict".into());
    set.events.push(extra);
    set.events.push(event(1, "v2/d.mcap", false, "other", None));
    let r = build(&set, &ReportOptions::default());
    let f = &r.fleet;
    assert_eq!(f.counts.alerts, 4);
    assert_eq!(f.counts.graded_alerts, 3);
    assert_eq!(f.counts.serious_conflicts, 1);
    // 1 conflict in 4 h.
    assert_eq!(f.rates.serious_conflicts_per_hour.value, Some(0.25));
}
