//! Impacts that bounce: rigid bodies that hit and separate, recorded at 10 Hz, overlap for one
//! sample only, or for none (the overlap falls between two samples). The scan must still find the collision, time it on the pre-impact motion, and
//! report the speeds just before the impact and the change in velocity across it.

use mlcp_fault::FaultConfig;
use mlcp_features::condition::noise::{degrade, TrackerNoise};
use mlcp_frame::{FrameBuilder, ObjectClass, RawSample, Role, TrajectoryFrame};
use mlcp_scan::contact::ImpactFigures;
use mlcp_scan::{scan_frame, EventKind, ScanSettings, TtcRule};

const LENGTH: f64 = 4.5;

/// A rear-end at 10 Hz: the ego (0) at `v_ego` closes on a leader (1) at `v_lead` on a straight
/// road; at contact a 20 ms push of constant force (equal masses, restitution 0.3) turns the
/// closing speed into a separating one, so the boxes overlap by a few centimetres for at most
/// one sample: the sample `after_s` after the contact (the boxes overlap for about 40 ms).
/// Integrated at 0.1 ms. Returns the frame and the exact contact time.
fn bounce(v_ego: f64, v_lead: f64, gap0: f64, after_s: f64) -> (TrajectoryFrame, f64) {
    let (dt, push_s, e): (f64, f64, f64) = (1e-4, 0.02, 0.3);
    let closing = v_ego - v_lead;
    // Each vehicle's velocity change over the push (equal masses): ±(1 + e)·closing/2.
    let dv = 0.5 * (1.0 + e) * closing;
    let (mut xe, mut xl, mut ve, mut vl) = (0.0, LENGTH + gap0, v_ego, v_lead);
    let mut contact: Option<f64> = None;
    let mut b = FrameBuilder::new();
    let steps = (8.0 / dt) as usize;
    let every = (0.1 / dt).round() as usize;
    // The contact time, gap0 / closing, moved to a multiple of dt; the samples are placed so
    // that one falls `after_s` after it.
    let tc_steps = (gap0 / closing / dt).ceil() as usize;
    let first = (tc_steps + (after_s / dt).round() as usize) % every;
    let offset = (every - first) % every;
    for k in 0..=steps {
        let t = k as f64 * dt;
        if contact.is_none() && xl - xe <= LENGTH {
            contact = Some(t);
        }
        if (k + offset) % every == 0 {
            for (id, x, v) in [(0, xe, ve), (1, xl, vl)] {
                b.push(RawSample {
                    t,
                    actor_id: id,
                    role: if id == 0 { Role::Ego } else { Role::Other },
                    x,
                    y: 0.0,
                    yaw: Some(0.0),
                    vx: v,
                    vy: 0.0,
                    ax: None,
                    ay: None,
                    length: LENGTH,
                    width: 1.8,
                    class: ObjectClass::Car,
                });
            }
        }
        if let Some(tc) = contact {
            if t < tc + push_s {
                let a = dv / push_s;
                ve -= a * dt;
                vl += a * dt;
            }
        }
        xe += ve * dt;
        xl += vl * dt;
    }
    (b.finish().unwrap().0, contact.expect("a contact"))
}

/// The scan's collision in `f` (TTC rule) and its impact figures; `what` names the case.
fn collision_in(f: &TrajectoryFrame, what: &str) -> (f64, ImpactFigures) {
    let scan = scan_frame(
        f,
        &TtcRule::default(),
        &ScanSettings::default(),
        &FaultConfig::default(),
    )
    .unwrap();
    let c = scan
        .events
        .iter()
        .find(|e| e.kind == EventKind::Collision)
        .unwrap_or_else(|| panic!("{what}: no collision in {:#?}", scan.events));
    (c.start_t, impact_of(&c.fault.evidence))
}

fn impact_of(evidence: &str) -> ImpactFigures {
    let v: serde_json::Value = serde_json::from_str(evidence).unwrap();
    let i = &v["contact"]["impact"];
    let f = |k: &str| i[k].as_f64().unwrap_or(f64::NAN);
    ImpactFigures {
        ego_speed_mps: f("ego_speed_mps"),
        other_speed_mps: f("other_speed_mps"),
        ego_heading_rad: f("ego_heading_rad"),
        other_heading_rad: f("other_heading_rad"),
        closing_speed_mps: f("closing_speed_mps"),
        relative_speed_mps: f("relative_speed_mps"),
        ego_delta_v_mps: i["ego_delta_v_mps"].as_f64(),
        other_delta_v_mps: i["other_delta_v_mps"].as_f64(),
        recorded_impact: i["recorded_impact"].as_bool().unwrap_or(false),
        between_samples: i["between_samples"].as_bool().unwrap_or(false),
    }
}

/// The recorded boxes overlap at one sample at most, the collision is found within 0.05 s of
/// the exact contact, the speeds just before it are the last pre-impact samples' (within
/// 0.5 m/s) and the delta-v is the push's.
#[test]
fn a_bounce_seen_at_one_sample_is_a_collision_timed_before_the_impact() {
    for (v_ego, v_lead, after) in [(28.0, 18.0, 0.01), (20.0, 8.0, 0.02), (15.0, 7.0, 0.005)] {
        let (f, tc) = bounce(v_ego, v_lead, 40.0, after);
        let (t, i) = collision_in(&f, &format!("{v_ego} {v_lead}"));
        assert!(
            (t - tc).abs() <= 0.05,
            "{v_ego} {v_lead}: contact {t} vs {tc}"
        );
        assert!(i.recorded_impact, "{i:?}");
        assert!((i.ego_speed_mps - v_ego).abs() < 0.5, "{i:?}");
        assert!((i.other_speed_mps - v_lead).abs() < 0.5, "{i:?}");
        assert!(
            (i.closing_speed_mps - (v_ego - v_lead)).abs() < 0.5,
            "{i:?}"
        );
        let dv = 0.65 * (v_ego - v_lead);
        let ego_dv = i.ego_delta_v_mps.expect("a delta-v");
        assert!((ego_dv - dv).abs() < 1.0, "{ego_dv} vs {dv}: {i:?}");
    }
}

/// With tracker noise on the other vehicle (σ 2 cm, 0.1 m/s) the bounce is still a collision
/// near the exact contact and the speeds before it stay within 0.5 m/s.
#[test]
fn a_bounce_under_tracker_noise_is_still_found() {
    let (clean, tc) = bounce(26.0, 14.0, 40.0, 0.015);
    for seed in 0..4 {
        let noise = TrackerNoise {
            sigma_pos_m: 0.02,
            sigma_vel_mps: 0.1,
            sigma_yaw_rad: 0.005,
            drop_fraction: 0.0,
        };
        let f = degrade(&clean, &noise, seed).unwrap();
        let (t, i) = collision_in(&f, &format!("seed {seed}"));
        assert!((t - tc).abs() <= 0.05, "seed {seed}: {t} vs {tc}");
        assert!((i.ego_speed_mps - 26.0).abs() < 0.5, "seed {seed}: {i:?}");
    }
}

/// The bundled simulator's collisions with rigid bodies that bounce
/// (`mlcp_sim::scenario::simulate_bounce`: equal masses, restitution 0.3), recorded at 10 Hz.
/// Every one is found in the simulator's contact step (its first 0.05 s step with overlapping
/// boxes: the exact contact is in the step before it; 10 ms of slack for timing it on the
/// extrapolated pre-impact motion) and the ego's speed just before is its last recorded
/// sample's (within 0.5 m/s): those where a recorded sample shows the boxes overlapping, and
/// those where the brief overlap falls between two samples (an impact between samples).
#[test]
fn the_bundled_simulator_s_bouncing_crashes_are_found_at_the_contact() {
    use mlcp_sim::scenario::{simulate_bounce, ScenarioKind};
    let (mut seen, mut between) = (0, 0);
    for kind in [ScenarioKind::EgoRearEnd, ScenarioKind::CutInCollision] {
        for seed in 0..10 {
            let log = simulate_bounce(kind, seed, 10.0, 0.3);
            let tc = log.truth.collision_t.expect("a collision");
            let (_, t_end) = log.frame.time_range();
            assert!(
                t_end > tc + 1.5,
                "{kind:?} {seed}: the rollout goes on after the impact"
            );
            let (ego, other) = (log.frame.track(0).unwrap(), log.frame.track(1).unwrap());
            // A recorded sample in the contact step or the next shows the boxes overlapping
            // (later touches, after the bounce, do not count).
            let recorded = (0..ego.len())
                .filter(|&k| ego.t[k] >= tc - 0.05 - 1e-9 && ego.t[k] <= tc + 0.1)
                .any(|k| {
                    other
                        .at(ego.t[k])
                        .is_some_and(|o| ego.sample(k).obb().overlaps(&o.obb()))
                });
            let what = format!("{kind:?} seed {seed}");
            let (t, i) = collision_in(&log.frame, &what);
            assert!(t <= tc + 1e-6 && t >= tc - 0.06, "{what}: {t} vs step {tc}");
            assert!(i.recorded_impact, "{what}: {i:?}");
            assert_eq!(i.between_samples, !recorded, "{what}: {i:?}");
            let k = ego.t.partition_point(|&s| s < t) - 1;
            let v_last = ego.vx[k].hypot(ego.vy[k]);
            assert!(
                (i.ego_speed_mps - v_last).abs() < 0.5,
                "{what}: {i:?} vs {v_last}"
            );
            if recorded {
                seen += 1;
            } else {
                between += 1;
            }
        }
    }
    eprintln!("{seen} with a recorded overlap, {between} between samples: all found");
    assert!(seen >= 10 && between >= 1, "{seen} seen, {between} between");
}

/// A rigid-body bounce whose overlap (about 40 ms) falls wholly between two 10 Hz samples is
/// still a collision timed within 0.05 s of the exact contact, with the speeds just before it.
#[test]
fn a_bounce_between_two_samples_is_a_collision_at_the_contact() {
    for (v_ego, v_lead, after) in [(28.0, 18.0, 0.06), (20.0, 8.0, 0.08), (15.0, 7.0, 0.05)] {
        let (f, tc) = bounce(v_ego, v_lead, 40.0, after);
        let what = format!("{v_ego} {v_lead} {after}");
        let (t, i) = collision_in(&f, &what);
        assert!((t - tc).abs() <= 0.05, "{what}: contact {t} vs {tc}");
        assert!(i.recorded_impact && i.between_samples, "{what}: {i:?}");
        assert!((i.ego_speed_mps - v_ego).abs() < 0.5, "{what}: {i:?}");
        assert!((i.other_speed_mps - v_lead).abs() < 0.5, "{what}: {i:?}");
    }
}
