//! Scanning simulator scenarios with known truth (`sim::scenario`): collisions found at the
//! simulator's contact time, fault matching the truth, and a model trained on other seeds
//! alerting cut-in collisions ≥ 1 s ahead while staying quiet on safe traffic.

use mlcp_fault::{FaultConfig, Party};
use mlcp_features::{frame_window, FeatureSpec};
use mlcp_model::{ForestParams, Mlcp, ModelCard};
use mlcp_scan::{scan_frame, EventKind, LogScan, MlcpScorer, ScanSettings, TtcRule, WindowScorer};
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind, ScenarioLog};
use mlcp_train::fit_forest;
use std::sync::OnceLock;

/// Test seeds; the model below trains on seeds from `TRAIN_SEED`.
const TEST_SEEDS: std::ops::Range<u64> = 0..8;
const TRAIN_SEED: u64 = 50_000;

fn scan(log: &ScenarioLog, scorer: &dyn WindowScorer) -> LogScan {
    scan_frame(
        &log.frame,
        scorer,
        &ScanSettings::default(),
        &FaultConfig::default(),
    )
    .unwrap()
}

/// A forest trained like the paper's pairs: windows ending X before each cut-in collision
/// (label 1) and windows at the same time in near misses plus random windows of safe traffic
/// (label 0), all from seeds the tests never use.
fn model() -> &'static MlcpScorer {
    static M: OnceLock<MlcpScorer> = OnceLock::new();
    M.get_or_init(|| {
        let spec = FeatureSpec::default();
        let nf = spec.n_features();
        let (mut x, mut y) = (Vec::new(), Vec::new());
        let mut row = vec![0.0; nf];
        let mut push = |log: &ScenarioLog, t: f64, label: u8, x: &mut Vec<f64>, y: &mut Vec<u8>| {
            if frame_window(&spec, &log.frame, 0, 1, t, &mut row).is_ok() {
                x.extend_from_slice(&row);
                y.push(label);
            }
        };
        for s in TRAIN_SEED..TRAIN_SEED + 40 {
            let c = simulate_scenario(ScenarioKind::CutInCollision, s);
            let tc = c.truth.collision_t.unwrap();
            for d in [0.0, 0.2, 0.4] {
                push(&c, tc - spec.lead_s - d, 1, &mut x, &mut y);
            }
            let r = simulate_scenario(ScenarioKind::EgoRearEnd, s);
            let tr = r.truth.collision_t.unwrap();
            push(&r, tr - spec.lead_s, 1, &mut x, &mut y);
            let n = simulate_scenario(ScenarioKind::NearMiss, s);
            for t in [tc - spec.lead_s, 4.0, 8.0, 12.0] {
                push(&n, t, 0, &mut x, &mut y);
            }
            let f = simulate_scenario(ScenarioKind::SafeTraffic, s);
            for t in [3.0, 6.0, 9.0, 12.0, 14.0] {
                push(&f, t, 0, &mut x, &mut y);
            }
        }
        let params = ForestParams {
            n_trees: 50,
            max_depth: 10,
            seed: 3,
            ..ForestParams::default()
        };
        let forest = fit_forest(&x, &y, nf, &params).unwrap();
        MlcpScorer::new(Mlcp::new(spec, forest, 0.5, ModelCard::default()).unwrap())
    })
}

#[test]
fn collisions_are_found_at_the_simulators_contact_time_with_the_right_fault() {
    for kind in [ScenarioKind::CutInCollision, ScenarioKind::EgoRearEnd] {
        for seed in TEST_SEEDS {
            let log = simulate_scenario(kind, seed);
            let r = scan(&log, &TtcRule::default());
            let (a, b) = log.truth.collision_ids.unwrap();
            let tc = log.truth.collision_t.unwrap();
            let c = r
                .events
                .iter()
                .find(|e| e.kind == EventKind::Collision && (e.ego_id, e.other_id) == (a, b))
                .unwrap_or_else(|| panic!("{kind:?} {seed}: no collision in {:#?}", r.events));
            let t = c.collision_t.unwrap();
            assert!(
                (t - tc).abs() < 0.06,
                "{kind:?} {seed}: contact {t} vs truth {tc}"
            );
            assert_eq!(
                c.fault.at_fault_id, log.truth.at_fault_id,
                "{kind:?} {seed}: {}",
                c.fault.evidence
            );
            let want = if log.truth.at_fault == "ego" {
                Party::Ego
            } else {
                Party::Other
            };
            assert_eq!(c.fault.at_fault, want);
        }
    }
}

#[test]
fn near_misses_and_safe_traffic_have_no_collisions() {
    for kind in [ScenarioKind::NearMiss, ScenarioKind::SafeTraffic] {
        for seed in TEST_SEEDS {
            let r = scan(&simulate_scenario(kind, seed), &TtcRule::default());
            assert_eq!(r.n_collisions(), 0, "{kind:?} {seed}");
        }
    }
}

#[test]
fn held_out_cut_in_collisions_are_alerted_at_least_1s_ahead() {
    let mut ahead = 0;
    for seed in TEST_SEEDS {
        let r = scan(
            &simulate_scenario(ScenarioKind::CutInCollision, seed),
            model(),
        );
        let c = r
            .events
            .iter()
            .find(|e| e.kind == EventKind::Collision)
            .unwrap();
        ahead += usize::from(c.lead_time_s.is_some_and(|l| l >= 1.0));
    }
    assert!(
        ahead >= TEST_SEEDS.end as usize - 1,
        "{ahead}/{} alerted ≥ 1 s ahead",
        TEST_SEEDS.end
    );
}

#[test]
fn held_out_safe_traffic_and_near_misses_do_not_alert() {
    let mut safe_alerts = 0;
    let mut miss_alerted = 0;
    for seed in TEST_SEEDS {
        safe_alerts +=
            scan(&simulate_scenario(ScenarioKind::SafeTraffic, seed), model()).n_alerts();
        miss_alerted += usize::from(
            scan(&simulate_scenario(ScenarioKind::NearMiss, seed), model()).n_alerts() > 0,
        );
    }
    assert_eq!(safe_alerts, 0);
    assert!(
        miss_alerted <= 2,
        "{miss_alerted} of {} near misses alerted",
        TEST_SEEDS.end
    );
}
