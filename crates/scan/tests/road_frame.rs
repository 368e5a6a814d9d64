//! The road frame keeps scanning independent of the map: a random rigid transform of a log (any
//! rotation, offsets up to 10⁷ m) gives the same events, and the scripted scenarios bent onto
//! curves (R = 250 m … ∞, both directions) give the same collisions and fault as on the straight
//! road. Scored with the bundled model, as `scan` would.

use mlcp_fault::FaultConfig;
use mlcp_frame::TrajectoryFrame;
use mlcp_model::ModelSource;
use mlcp_scan::{scan_frame, Event, EventKind, MlcpScorer, ScanSettings};
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};
use mlcp_sim::{bend_frame, rigid_frame};
use proptest::prelude::*;
use std::sync::OnceLock;

fn scorer() -> &'static MlcpScorer {
    static M: OnceLock<MlcpScorer> = OnceLock::new();
    M.get_or_init(|| MlcpScorer::new(ModelSource::Embedded.load().expect("bundled model").model))
}

fn events(frame: &TrajectoryFrame) -> Vec<Event> {
    let settings = ScanSettings {
        parallel_pairs: false,
        ..ScanSettings::default()
    };
    scan_frame(frame, scorer(), &settings, &FaultConfig::default())
        .expect("scan")
        .events
}

/// `frame` rotated by `theta` about the origin and moved by (`ox`, `oy`).
fn rigid(frame: &TrajectoryFrame, theta: f64, ox: f64, oy: f64) -> TrajectoryFrame {
    rigid_frame(frame, theta, ox, oy).expect("valid frame")
}

fn same_events(a: &[Event], b: &[Event], tol: f64) -> Result<(), String> {
    if a.len() != b.len() {
        return Err(format!("{} events vs {}", a.len(), b.len()));
    }
    for (x, y) in a.iter().zip(b) {
        let close = |p: f64, q: f64| (p - q).abs() <= tol;
        if x.kind != y.kind
            || x.other_id != y.other_id
            || !close(x.start_t, y.start_t)
            || !close(x.end_t, y.end_t)
            || x.fault.at_fault != y.fault.at_fault
            || x.fault.rule != y.fault.rule
        {
            return Err(format!(
                "{:?} {} {:.6}..{:.6} {:?}/{:?} vs {:?} {} {:.6}..{:.6} {:?}/{:?}",
                x.kind,
                x.other_id,
                x.start_t,
                x.end_t,
                x.fault.at_fault,
                x.fault.rule,
                y.kind,
                y.other_id,
                y.start_t,
                y.end_t,
                y.fault.at_fault,
                y.fault.rule
            ));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Any rotation and offsets up to 10⁷ m (UTM-like map frames and beyond): the same events,
    /// times within 1e-6 s, the same fault and rule.
    #[test]
    fn a_rigid_transform_changes_no_event(
        theta in -std::f64::consts::PI..std::f64::consts::PI, ox in -1e7f64..1e7, oy in -1e7f64..1e7,
        seed in 0u64..4, kind in 0usize..3, curved in proptest::bool::ANY,
    ) {
        let kind = [ScenarioKind::CutInCollision, ScenarioKind::EgoRearEnd, ScenarioKind::NearMiss][kind];
        let mut frame = simulate_scenario(kind, 300 + seed).frame;
        if curved {
            frame = bend_frame(&frame, -1.0 / 600.0).unwrap();
        }
        let a = events(&frame);
        let b = events(&rigid(&frame, theta, ox, oy));
        prop_assert!(same_events(&a, &b, 1e-6).is_ok(), "{}", same_events(&a, &b, 1e-6).unwrap_err());
    }
}

/// Radii of the curved versions (m; + left, − right).
const RADII: [f64; 6] = [250.0, -250.0, 1000.0, -1000.0, 5000.0, -5000.0];

#[test]
fn curved_roads_give_the_straight_roads_collisions_and_fault() {
    for kind in [ScenarioKind::CutInCollision, ScenarioKind::EgoRearEnd] {
        for seed in 400..406 {
            let straight = simulate_scenario(kind, seed).frame;
            let base: Vec<Event> = events(&straight)
                .into_iter()
                .filter(|e| e.kind == EventKind::Collision)
                .collect();
            assert_eq!(
                base.len(),
                1,
                "{kind:?} seed {seed}: one collision on the straight road"
            );
            for r in RADII {
                let bent = bend_frame(&straight, 1.0 / r).unwrap();
                let got: Vec<Event> = events(&bent)
                    .into_iter()
                    .filter(|e| e.kind == EventKind::Collision)
                    .collect();
                // Contact times move by the few mm the boxes bend with the road.
                same_events(&base, &got, 0.05)
                    .unwrap_or_else(|e| panic!("{kind:?} seed {seed} R {r}: {e}"));
            }
        }
    }
}
