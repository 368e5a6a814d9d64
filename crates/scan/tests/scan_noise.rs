//! Issue 12: the same scripted scenarios, once as simulated and once as a tracker delivers them
//! (Gaussian noise: position 0.08 m, velocity 0.15 m/s, heading 0.01 rad; 2 % of object
//! messages lost; accelerations differenced), give the same collisions and fault, and the
//! bundled model's alerts start within ±0.2 s (on logs without a collision, every alert whose
//! peak is clear of the threshold by [`MARGIN`] has an overlapping twin). Straight road; the
//! bundled model.

use mlcp_fault::FaultConfig;
use mlcp_features::condition::noise::{degrade, TrackerNoise};
use mlcp_model::ModelSource;
use mlcp_scan::{scan_frame, Event, EventKind, LogScan, MlcpScorer, ScanSettings, WindowScorer};
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};

fn scorer() -> MlcpScorer {
    MlcpScorer::new(
        ModelSource::Embedded
            .load()
            .expect("the bundled model loads")
            .model,
    )
}

fn scan(f: &mlcp_frame::TrajectoryFrame, s: &MlcpScorer) -> LogScan {
    scan_frame(f, s, &ScanSettings::default(), &FaultConfig::default()).unwrap()
}

fn of(scan: &LogScan, kind: EventKind) -> Vec<&Event> {
    scan.events.iter().filter(|e| e.kind == kind).collect()
}

/// The crashes a scan saw: its collisions, and the logs that end with two boxes close and
/// closing (`ends_close`). The simulator stops at the impact, so tracker noise can leave the
/// recorded boxes a few centimetres short of the touch at the end: the scan then reports the
/// close end, never a collision the data does not show.
fn crashes(scan: &LogScan) -> Vec<&Event> {
    scan.events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Collision | EventKind::EndsClose))
        .collect()
}

/// How far above the alert threshold a peak must be for the alert's start to be compared.
const MARGIN: f64 = 0.1;

fn clear(e: &Event, threshold: f64) -> bool {
    e.peak_score.is_some_and(|p| p >= threshold + MARGIN)
}

#[test]
fn noisy_lossy_logs_give_the_same_collisions_fault_and_alerts() {
    let s = scorer();
    let threshold = s.threshold();
    let kinds = [
        ScenarioKind::CutInCollision,
        ScenarioKind::EgoRearEnd,
        ScenarioKind::NearMiss,
        ScenarioKind::SafeTraffic,
    ];
    let mut checked_alerts = 0;
    for kind in kinds {
        for seed in 0..4u64 {
            let log = simulate_scenario(kind, 7_000 + seed);
            let noisy = degrade(&log.frame, &TrackerNoise::default(), 11 + seed).unwrap();
            let (a, b) = (scan(&log.frame, &s), scan(&noisy, &s));
            let what = format!("{kind:?} seed {seed}");
            let (ca, cb) = (crashes(&a), crashes(&b));
            assert_eq!(ca.len(), cb.len(), "{what}: collisions {ca:#?} vs {cb:#?}");
            for (x, y) in ca.iter().zip(&cb) {
                assert_eq!((x.ego_id, x.other_id), (y.ego_id, y.other_id), "{what}");
                assert!(
                    (x.start_t - y.start_t).abs() < 0.2,
                    "{what}: {x:?} vs {y:?}"
                );
                assert_eq!(x.fault.at_fault_id, y.fault.at_fault_id, "{what}");
                assert_eq!(x.fault.rule, y.fault.rule, "{what}");
            }
            let (aa, ab) = (of(&a, EventKind::Alert), of(&b, EventKind::Alert));
            let collision_kind = matches!(
                kind,
                ScenarioKind::CutInCollision | ScenarioKind::EgoRearEnd
            );
            if collision_kind {
                assert_eq!(aa.len(), ab.len(), "{what}: alerts {aa:#?} vs {ab:#?}");
                for (x, y) in aa.iter().zip(&ab) {
                    assert!(
                        (x.start_t - y.start_t).abs() <= 0.2 + 1e-9,
                        "{what}: {x:?} vs {y:?}"
                    );
                    checked_alerts += 1;
                }
            } else {
                // Without a collision, an alert can peak just above the threshold (a near miss);
                // where it starts is then ill-conditioned (the feature-version-3 model's score
                // ramps up slowly on a near miss: one seed's alert starts 1 s earlier with noise,
                // ending at the same step). Every clear alert (peak at least MARGIN above the
                // threshold) in either version has a twin that overlaps it within 0.2 s.
                let overlaps = |x: &Event, y: &Event| {
                    x.start_t <= y.end_t + 0.2 + 1e-9 && y.start_t <= x.end_t + 0.2 + 1e-9
                };
                for (xs, ys) in [(&aa, &ab), (&ab, &aa)] {
                    for x in xs.iter().filter(|x| clear(x, threshold)) {
                        assert!(
                            ys.iter().any(|y| overlaps(x, y)),
                            "{what}: clear alert {x:?} has no twin in {ys:#?}"
                        );
                        checked_alerts += 1;
                    }
                }
            }
        }
    }
    assert!(checked_alerts >= 4, "only {checked_alerts} alerts compared");
}
