//! Tests of track conditioning: geometry, gaps, held headings, noise.

use super::*;
use mlcp_frame::{FrameBuilder, ObjectClass, RawSample};

fn sample(id: u64, role: Role, t: f64, x: f64, y: f64, yaw: f64, v: f64) -> RawSample {
    RawSample {
        t,
        actor_id: id,
        role,
        x,
        y,
        yaw: Some(yaw),
        vx: v * yaw.cos(),
        vy: v * yaw.sin(),
        ax: Some(0.0),
        ay: Some(0.0),
        length: 4.5,
        width: 1.8,
        class: ObjectClass::Car,
    }
}

#[test]
fn ego_geometry_moves_the_pose_to_the_box_centre() {
    let mut b = FrameBuilder::new();
    for k in 0..10 {
        let t = k as f64 * 0.1;
        // Heading +90°: the rear axle 1.4 m behind the centre is 1.4 m below it.
        b.push(sample(
            0,
            Role::Ego,
            t,
            5.0,
            10.0 * t,
            std::f64::consts::FRAC_PI_2,
            10.0,
        ));
    }
    let (f, _) = b.finish().unwrap();
    let cfg = ConditionConfig {
        smooth: false,
        ego: VehicleGeometry {
            length_m: Some(4.8),
            width_m: Some(1.9),
            ref_offset_m: [-1.4, 0.0],
        },
        ..ConditionConfig::default()
    };
    let c = condition_frame(&f, &cfg).unwrap();
    let tr = c.frame.track(0).unwrap();
    assert!(
        (tr.x[3] - 5.0).abs() < 1e-9 && (tr.y[3] - 4.4).abs() < 1e-9,
        "{} {}",
        tr.x[3],
        tr.y[3]
    );
    assert_eq!((tr.length[0], tr.width[0]), (4.8, 1.9));
    assert_eq!(tr.class, ObjectClass::Car);
}

#[test]
fn gaps_split_tracks_and_are_counted() {
    let mut b = FrameBuilder::new();
    for k in 0..40 {
        let t = k as f64 * 0.1 + if k >= 20 { 1.0 } else { 0.0 };
        b.push(sample(3, Role::Other, t, 20.0 * t, 0.0, 0.0, 20.0));
    }
    let (f, _) = b.finish().unwrap();
    let c = condition_frame(&f, &ConditionConfig::default()).unwrap();
    assert_eq!(c.n_gaps, 1);
    let segs = c.segments();
    assert_eq!(segs.len(), 2);
    assert_eq!((segs[0].len(), segs[1].len()), (20, 20));
    assert!(segs[0].at(2.5).is_none() && segs[1].at(2.5).is_none());
}

#[test]
fn a_stopped_object_keeps_its_heading() {
    // Drives north-east, stops: the tracker's heading then swings at random (as a velocity
    // direction does at standstill). The held heading stays north-east.
    let mut b = FrameBuilder::new();
    let h: f64 = 0.8;
    for k in 0..100 {
        let t = k as f64 * 0.05;
        let (v, yaw) = if k < 50 {
            (5.0, h)
        } else {
            (0.0, if k % 2 == 0 { 2.5 } else { -1.0 })
        };
        let d = 5.0 * t.min(2.5);
        b.push(sample(1, Role::Other, t, d * h.cos(), d * h.sin(), yaw, v));
    }
    let (f, _) = b.finish().unwrap();
    let c = condition_frame(&f, &ConditionConfig::default()).unwrap();
    let tr = c.frame.track(1).unwrap();
    for k in 60..100 {
        assert!((tr.yaw[k] - h).abs() < 0.1, "yaw[{k}] = {}", tr.yaw[k]);
    }
}

#[test]
fn headings_across_pi_are_smoothed_without_a_jump() {
    let mut b = FrameBuilder::new();
    for k in 0..60 {
        let t = k as f64 * 0.05;
        let yaw = std::f64::consts::PI - 0.05 + 0.04 * t; // crosses +pi at t = 1.25
        let yaw = (yaw + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
        b.push(sample(1, Role::Other, t, -10.0 * t, 0.0, yaw, 10.0));
    }
    let (f, _) = b.finish().unwrap();
    let c = condition_frame(&f, &ConditionConfig::default()).unwrap();
    let tr = c.frame.track(1).unwrap();
    for k in 0..60 {
        let want = std::f64::consts::PI - 0.05 + 0.04 * tr.t[k];
        let d = (tr.yaw[k] - want + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI;
        assert!(d.abs() < 0.01, "yaw[{k}] = {}", tr.yaw[k]);
    }
}

#[test]
fn a_clean_track_is_left_almost_unchanged() {
    let mut b = FrameBuilder::new();
    for k in 0..100 {
        let t = k as f64 * 0.05;
        b.push(sample(1, Role::Other, t, 25.0 * t, 3.5, 0.0, 25.0));
    }
    let (f, _) = b.finish().unwrap();
    let c = condition_frame(&f, &ConditionConfig::default()).unwrap();
    let (a, z) = (f.track(1).unwrap(), c.frame.track(1).unwrap());
    for k in 0..100 {
        assert!((a.x[k] - z.x[k]).abs() < 1e-6 && (z.vx[k] - 25.0).abs() < 1e-6);
        assert!(z.ax[k].abs() < 1e-6 && z.yaw[k].abs() < 1e-9);
    }
}

#[test]
fn bad_settings_are_named() {
    let cfg = ConditionConfig {
        max_gap_s: 0.0,
        ..ConditionConfig::default()
    };
    assert_eq!(cfg.invalid().map(|c| c.0), Some("max_gap_s"));
    let cfg = ConditionConfig {
        ego: VehicleGeometry {
            length_m: Some(-1.0),
            ..VehicleGeometry::default()
        },
        ..ConditionConfig::default()
    };
    assert_eq!(cfg.invalid().map(|c| c.0), Some("vehicle.length_m"));
    assert_eq!(ConditionConfig::default().invalid(), None);
}
