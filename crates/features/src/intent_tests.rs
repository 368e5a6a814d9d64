//! Unit tests of the intent features on hand-built frames: a leader present or absent, the
//! adjacent lanes free or occupied, and the same scene on a curved road.

use crate::{frame_window, FeatureSpec, INTENT_FEATURES, LEAD_GAP_CAP_M, ROOM_CAP_M};
use mlcp_frame::{FrameBuilder, Role, Sample, TrajectoryFrame};
use mlcp_testkit::scripted::{frame, Script};

/// The intent features at the last step of the window ending at `t` (ego 0, other 1).
fn intent_at(f: &TrajectoryFrame, t: f64) -> [f64; 5] {
    let spec = FeatureSpec::default();
    let mut row = vec![0.0; spec.n_features()];
    frame_window(&spec, f, 0, 1, t, &mut row).expect("window inside the tracks");
    let per = spec.step_features.len();
    let last = &row[(spec.n_steps() - 1) * per..];
    let mut out = [0.0; 5];
    out.copy_from_slice(&last[per - INTENT_FEATURES.len()..]);
    out
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn a_braking_leader_of_the_other_gives_its_gap_closing_speed_and_braking() {
    // Ego in lane 0 at 25 m/s; the other one lane left, 10 m ahead at 25 m/s; its leader 40 m
    // ahead at 20 m/s, braking at 4 m/s² from t = 2 s. Cars are 4.5 m long.
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 10.0, 3.5, 25.0),
            Script::new(2, 40.0, 3.5, 20.0).brake(2.0, 4.0),
        ],
        0.05,
        6.0,
    );
    let [gap, closing, accel, left, right] = intent_at(&f, 3.0);
    // At t = 3: leader at 40 + 20·2 + 20·1 − 2 = 98, other at 10 + 75 = 85.
    assert!(close(gap, 98.0 - 85.0 - 4.5, 1e-3), "gap {gap}");
    assert!(close(closing, 25.0 - 16.0, 1e-3), "closing {closing}");
    assert!(close(accel, -4.0, 1e-3), "accel {accel}");
    // The leader is in the left lane, 98 − 75 − 4.5 m ahead of the ego; the right lane is free.
    assert!(close(left, 98.0 - 75.0 - 4.5, 1e-3), "left {left}");
    assert_eq!(right, ROOM_CAP_M);
}

#[test]
fn without_a_leader_ahead_in_the_others_lane_the_features_are_capped() {
    // The third car is ahead in the ego's lane (not the other's), and another is behind the
    // other in its lane: neither leads the other.
    let f = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 10.0, 3.5, 25.0),
            Script::new(2, 30.0, 0.0, 25.0),
            Script::new(3, -15.0, 3.5, 25.0),
        ],
        0.05,
        6.0,
    );
    let [gap, closing, accel, left, _] = intent_at(&f, 3.0);
    assert_eq!((gap, closing, accel), (LEAD_GAP_CAP_M, 0.0, 0.0));
    // The car behind the other is 15 − 4.5 m behind the ego in the left lane.
    assert!(close(left, 10.5, 1e-3), "left {left}");
    // A leader beyond the cap counts as none.
    let far = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 10.0, 3.5, 25.0),
            Script::new(2, 10.0 + LEAD_GAP_CAP_M + 10.0, 3.5, 25.0),
        ],
        0.05,
        6.0,
    );
    assert_eq!(intent_at(&far, 3.0)[..3], [LEAD_GAP_CAP_M, 0.0, 0.0]);
}

#[test]
fn the_room_beside_the_ego_is_free_capped_or_zero_when_a_car_is_alongside() {
    let alongside = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 20.0, 0.0, 22.0),
            Script::new(2, 2.0, -3.4, 25.0),
            Script::new(3, 35.0, 3.6, 25.0),
        ],
        0.05,
        6.0,
    );
    let [_, _, _, left, right] = intent_at(&alongside, 3.0);
    assert_eq!(right, 0.0, "a car alongside on the right leaves no room");
    assert!(close(left, 35.0 - 4.5, 1e-3), "left {left}");
    let free = frame(
        &[
            Script::new(0, 0.0, 0.0, 25.0),
            Script::new(1, 20.0, 0.0, 22.0),
            // Two lanes over: not the adjacent lane.
            Script::new(2, 0.0, -7.0, 25.0),
        ],
        0.05,
        6.0,
    );
    let [gap, _, _, left, right] = intent_at(&free, 3.0);
    assert_eq!((left, right), (ROOM_CAP_M, ROOM_CAP_M));
    assert_eq!(gap, LEAD_GAP_CAP_M);
}

/// Actors on concentric arcs of a left curve of radius `r` (m) about (0, r): each at arc
/// length `s0 + v·t` along the ego's circle, `d` to the left of it, sampled at 20 Hz for 6 s.
fn on_arc(r: f64, actors: &[(u64, f64, f64, f64)]) -> TrajectoryFrame {
    let mut b = FrameBuilder::new().trusted();
    for i in 0..=120 {
        let t = i as f64 * 0.05;
        for &(id, s0, d, v) in actors {
            let th = (s0 + v * t) / r;
            let rho = r - d;
            let w = v / r;
            let (sn, cs) = th.sin_cos();
            b.push_sample(Sample {
                t,
                actor_id: id,
                role: if id == 0 { Role::Ego } else { Role::Other },
                x: rho * sn,
                y: r - rho * cs,
                yaw: th,
                vx: w * rho * cs,
                vy: w * rho * sn,
                ax: -w * w * rho * sn,
                ay: w * w * rho * cs,
                length: 4.5,
                width: 1.8,
            });
        }
    }
    b.finish().expect("valid arc frame").0
}

#[test]
fn on_a_curved_road_the_features_follow_the_lanes_not_the_chord() {
    // R = 300 m: 60 m of arc bend the lane 6 m off the ego's tangent, so a straight-axis
    // feature would put the leader two lanes over; in the road frame it stays in the lane.
    let f = on_arc(
        300.0,
        &[
            (0, 0.0, 0.0, 25.0),
            (1, 10.0, 3.5, 25.0),
            (2, 70.0, 3.5, 25.0),
            (3, 30.0, -3.5, 25.0),
        ],
    );
    let [gap, closing, accel, left, right] = intent_at(&f, 3.0);
    // s is arc length along the ego's circle: the leader is 60 m ahead of the other.
    assert!(close(gap, 60.0 - 4.5, 0.3), "gap {gap}");
    assert!(close(closing, 0.0, 0.05), "closing {closing}");
    assert!(close(accel, 0.0, 0.05), "accel {accel}");
    assert!(close(right, 30.0 - 4.5, 0.3), "right {right}");
    // The only third car in the left lane is 65.5 m ahead of the ego: beyond the cap.
    assert_eq!(left, ROOM_CAP_M);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
    /// Mirroring the scene across the ego's lane swaps the two rooms and keeps the leader; every
    /// feature stays within its caps.
    #[test]
    fn mirroring_swaps_the_rooms_and_keeps_the_leader(
        other in (-20.0f64..40.0, -1.0f64..1.0, 18.0f64..32.0),
        thirds in proptest::collection::vec((-80.0f64..120.0, -2i32..=2, 15.0f64..35.0), 0..5),
    ) {
        let scene = |sign: f64| {
            let mut s = vec![
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, other.0, sign * 3.5 * other.1.round(), other.2),
            ];
            for (i, &(x, lane, v)) in thirds.iter().enumerate() {
                s.push(Script::new(2 + i as u64, x, sign * 3.5 * lane as f64, v));
            }
            frame(&s, 0.05, 5.0)
        };
        let a = intent_at(&scene(1.0), 3.0);
        let b = intent_at(&scene(-1.0), 3.0);
        proptest::prop_assert!(close(a[0], b[0], 1e-6) && close(a[1], b[1], 1e-6));
        proptest::prop_assert!(close(a[3], b[4], 1e-6) && close(a[4], b[3], 1e-6), "{a:?} {b:?}");
        proptest::prop_assert!((0.0..=LEAD_GAP_CAP_M).contains(&a[0].max(0.0)));
        proptest::prop_assert!((0.0..=ROOM_CAP_M).contains(&a[3]) && (0.0..=ROOM_CAP_M).contains(&a[4]));
    }
}
