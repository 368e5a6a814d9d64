//! The scripted scenarios keep their truth, are deterministic, and their frames agree with the
//! geometry: contact exactly at the recorded collision, none before.

use mlcp_frame::geom::Obb;
use mlcp_frame::ActorTrack;
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};

fn bx(t: &ActorTrack, k: usize) -> Obb {
    Obb::new(t.x[k], t.y[k], t.yaw[k], t.length[k], t.width[k])
}

#[test]
fn truth_matches_the_recorded_geometry() {
    for kind in ScenarioKind::ALL {
        for seed in 100..110 {
            let log = simulate_scenario(kind, seed);
            let (e, a) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            let n = e.len();
            // 20 Hz.
            assert!(
                e.t.windows(2).all(|w| (w[1] - w[0] - 0.05).abs() < 1e-9),
                "{kind:?}"
            );
            let contact = (0..n).position(|k| bx(&e, k).overlaps(&bx(&a, k)));
            let min_gap = (0..n)
                .map(|k| bx(&e, k).gap(&bx(&a, k)))
                .fold(f64::INFINITY, f64::min);
            match log.truth.collision_t {
                Some(tc) => {
                    assert_eq!(
                        contact,
                        Some(n - 1),
                        "{kind:?} {seed}: first contact is the last sample"
                    );
                    assert!((e.t[n - 1] - tc).abs() < 1e-9);
                }
                None => {
                    assert_eq!(contact, None);
                    assert!((min_gap - log.truth.min_gap).abs() < 0.3, "{kind:?} {seed}");
                }
            }
            match kind {
                ScenarioKind::NearMiss => assert!(min_gap < 1.5),
                ScenarioKind::SafeTraffic => {
                    // Other vehicles change lanes, far from the ego.
                    let span = a.y.iter().fold(f64::NEG_INFINITY, |m, &y| m.max(y))
                        - a.y.iter().fold(f64::INFINITY, |m, &y| m.min(y));
                    assert!(span > 3.0, "the adversary changes lanes");
                    assert!(min_gap > 8.0);
                }
                ScenarioKind::CutInCollision => assert_eq!(log.truth.at_fault, "other"),
                ScenarioKind::EgoRearEnd => assert_eq!(log.truth.at_fault, "ego"),
            }
        }
    }
}

#[test]
fn scenarios_are_deterministic_per_seed() {
    for kind in ScenarioKind::ALL {
        let (a, b) = (simulate_scenario(kind, 7), simulate_scenario(kind, 7));
        assert_eq!(a.truth, b.truth);
        assert!(a.frame.df().equals(b.frame.df()));
        let c = simulate_scenario(kind, 8);
        assert!(!a.frame.df().equals(c.frame.df()));
    }
}
