//! Unit tests of the feature windows: geometry, invariances, resampling and errors.

use super::*;
use crate::road::RoadFrame;
use mlcp_frame::{FrameBuilder, Role, Sample, TrajectoryFrame};
use proptest::prelude::*;

/// Constant-velocity ego (id 0) and other (id 1) over [0, dur] at `hz`, in a world frame rotated
/// by `theta` and shifted by (`sx`, `sy`). `rel` = (x, y) of the other relative to the ego at t=0
/// in the ego frame; `dv` = its relative velocity in the ego frame.
fn pair(
    hz: f64,
    dur: f64,
    rel: (f64, f64),
    dv: (f64, f64),
    theta: f64,
    shift: (f64, f64),
) -> TrajectoryFrame {
    let (s, c) = theta.sin_cos();
    let rot = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
    let mut b = FrameBuilder::new().trusted();
    let n = (dur * hz).round() as usize;
    let ego_v = 20.0;
    for i in 0..=n {
        let t = i as f64 / hz;
        for (id, role, px, py, vx, vy) in [
            (0u64, Role::Ego, ego_v * t, 0.0, ego_v, 0.0),
            (
                1,
                Role::Other,
                rel.0 + (ego_v + dv.0) * t,
                rel.1 + dv.1 * t,
                ego_v + dv.0,
                dv.1,
            ),
        ] {
            let (x, y) = rot(px, py);
            let (wvx, wvy) = rot(vx, vy);
            b.push_sample(Sample {
                t,
                actor_id: id,
                role,
                x: x + shift.0,
                y: y + shift.1,
                yaw: theta,
                vx: wvx,
                vy: wvy,
                ax: 0.0,
                ay: 0.0,
                length: 4.5,
                width: 1.8,
            });
        }
    }
    b.finish().expect("valid synthetic frame").0
}

fn window(
    frame: &TrajectoryFrame,
    spec: &FeatureSpec,
    t_end: f64,
) -> Result<Vec<f64>, WindowError> {
    let ego = frame.track(0).expect("ego");
    let other = frame.track(1).expect("other");
    let road = RoadFrame::from_track(&ego, 3.5);
    let mut out = vec![0.0; spec.n_features()];
    window_features(
        spec,
        &road,
        &Traffic::empty(),
        &ego,
        &other,
        t_end,
        &mut out,
    )?;
    Ok(out)
}

fn feat(spec: &FeatureSpec, row: &[f64], step: usize, name: &str) -> f64 {
    let j = STEP_FEATURES
        .iter()
        .position(|f| *f == name)
        .expect("known feature");
    row[step * spec.step_features.len() + j]
}

#[test]
fn default_spec_has_eleven_steps_and_220_features() {
    let spec = FeatureSpec::default();
    assert_eq!((spec.lead_s, spec.window_s, spec.step_s), (1.0, 2.0, 0.2));
    assert_eq!(spec.n_steps(), 11);
    assert_eq!(spec.n_features(), 220);
    let names = spec.names();
    assert_eq!(names.len(), 220);
    assert_eq!(names[0], "rel_x@-2.0s");
    assert_eq!(names[14], "ttc@-2.0s");
    assert_eq!(names[15], "lead_gap@-2.0s");
    assert_eq!(names[219], "room_right@-0.0s");
    spec.validate().expect("default spec is valid");
}

#[test]
fn geometry_of_a_car_ahead_in_the_next_lane() {
    let spec = FeatureSpec::default();
    let f = pair(20.0, 6.0, (30.0, 3.5), (-5.0, 0.0), 0.0, (0.0, 0.0));
    let row = window(&f, &spec, 4.0).expect("window inside tracks");
    let last = spec.n_steps() - 1;
    // At t = 4 the other is 30 - 5*4 = 10 m ahead, 3.5 m left.
    assert!((feat(&spec, &row, last, "rel_x") - 10.0).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "rel_y") - 3.5).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "rel_vx") + 5.0).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "gap_long") - (10.0 - 4.5)).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "gap_lat") - (3.5 - 1.8)).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "ego_speed") - 20.0).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "lane_offset") - 3.5).abs() < 1e-9);
    // Not closing laterally: the boxes never overlap, TTC is capped.
    assert_eq!(feat(&spec, &row, last, "ttc"), spec.ttc_cap_s);
    // Step 0 is 2 s earlier: 20 m ahead.
    assert!((feat(&spec, &row, 0, "rel_x") - 20.0).abs() < 1e-9);
}

#[test]
fn ttc_of_a_cut_in() {
    let spec = FeatureSpec::default();
    // 13 m ahead, 3.5 m left, closing 2 m/s longitudinally and 1 m/s laterally at t = 0.
    let f = pair(20.0, 6.0, (13.0, 3.5), (-2.0, -1.0), 0.0, (0.0, 0.0));
    let row = window(&f, &spec, 2.0).expect("window inside tracks");
    let last = spec.n_steps() - 1;
    // At t = 2: rel (9, 1.5); long gap 9 - 4.5 = 4.5 at 2 m/s → 2.25 s; lat gap 1.5 - 1.8 < 0 → 0.
    assert!((feat(&spec, &row, last, "ttc") - 2.25).abs() < 1e-9);
    assert!((feat(&spec, &row, last, "lat_vel_toward") - 1.0).abs() < 1e-9);
    assert!(feat(&spec, &row, last, "closing_speed") > 0.0);
}

#[test]
fn resampling_makes_the_log_rate_irrelevant() {
    let spec = FeatureSpec::default();
    let a = pair(10.0, 6.0, (25.0, 3.5), (-3.0, -0.7), 0.3, (5.0, -2.0));
    let b = pair(47.0, 6.0, (25.0, 3.5), (-3.0, -0.7), 0.3, (5.0, -2.0));
    let ra = window(&a, &spec, 4.13).expect("a");
    let rb = window(&b, &spec, 4.13).expect("b");
    for (x, y) in ra.iter().zip(&rb) {
        assert!((x - y).abs() < 1e-6, "{x} vs {y}");
    }
}

#[test]
fn window_outside_a_track_is_an_error() {
    let spec = FeatureSpec::default();
    let f = pair(20.0, 6.0, (25.0, 3.5), (-3.0, 0.0), 0.0, (0.0, 0.0));
    // Starts at -0.5 s: before both tracks.
    match window(&f, &spec, 1.5) {
        Err(WindowError::OutsideTrack { actor_id: 0, .. }) => {}
        other => panic!("expected OutsideTrack for the ego, got {other:?}"),
    }
    match window(&f, &spec, 6.5) {
        Err(WindowError::OutsideTrack { .. }) => {}
        other => panic!("expected OutsideTrack, got {other:?}"),
    }
    assert!(matches!(
        window(&f, &spec, f64::NAN),
        Err(WindowError::NonFiniteTime(_))
    ));
    // The exact track ends are fine.
    window(&f, &spec, 2.0).expect("starts at the first sample");
    window(&f, &spec, 6.0).expect("ends at the last sample");
    let (lo, hi) = t_end_range(&spec, &f.track(0).unwrap(), &f.track(1).unwrap()).unwrap();
    assert!((lo - 2.0).abs() < 1e-9 && (hi - 6.0).abs() < 1e-9);
}

#[test]
fn wrong_buffer_length_is_an_error() {
    let spec = FeatureSpec::default();
    let f = pair(20.0, 6.0, (25.0, 3.5), (-3.0, 0.0), 0.0, (0.0, 0.0));
    let mut out = vec![0.0; 10];
    let road = RoadFrame::from_track(&f.track(0).unwrap(), 3.5);
    let err = window_features(
        &spec,
        &road,
        &Traffic::empty(),
        &f.track(0).unwrap(),
        &f.track(1).unwrap(),
        3.0,
        &mut out,
    );
    assert_eq!(
        err,
        Err(WindowError::BufferLength {
            expected: 220,
            found: 10
        })
    );
}

#[test]
fn invalid_specs_are_rejected() {
    let mut s = FeatureSpec::new(1.0, 2.0, 0.3);
    assert!(matches!(s.validate(), Err(SpecError::NotWholeSteps { .. })));
    s = FeatureSpec::new(1.0, -2.0, 0.2);
    assert!(matches!(
        s.validate(),
        Err(SpecError::NotPositive {
            field: "window_s",
            ..
        })
    ));
    s = FeatureSpec::default();
    s.version = 99;
    assert!(matches!(
        s.validate(),
        Err(SpecError::Version { found: 99, .. })
    ));
    s = FeatureSpec::default();
    s.step_features.swap(0, 1);
    assert!(matches!(s.validate(), Err(SpecError::StepFeatures { .. })));
}

#[test]
fn compatibility_check_names_the_field() {
    let model = FeatureSpec::default();
    let other = FeatureSpec::new(1.0, 3.0, 0.2);
    let err = model.check_compatible(&other, true).unwrap_err();
    assert!(matches!(
        err,
        SpecError::Mismatch {
            field: "window_s",
            ..
        }
    ));
    assert!(err.to_string().contains("window_s"));
    let lead2 = model.with_lead(2.0);
    assert!(model.check_compatible(&lead2, true).is_err());
    model.check_compatible(&lead2, false).expect("lead ignored");
    model
        .check_compatible(&FeatureSpec::default(), true)
        .expect("same");
}

#[test]
fn a_curve_is_not_a_lateral_motion() {
    // A car 30 m ahead in the next lane, both keeping their lanes, on a straight road and on
    // arcs of 250 m both ways: the same features (the old ego-frame features saw the car drift
    // 1.8 m across and 1.5 m/s towards the ego at R = 250 m).
    let spec = FeatureSpec::default();
    let straight = pair(20.0, 6.0, (30.0, 3.5), (0.0, 0.0), 0.0, (0.0, 0.0));
    let ra = window(&straight, &spec, 5.0).unwrap();
    for kappa in [1.0 / 250.0, -1.0 / 250.0] {
        let bent = mlcp_sim::bend_frame(&straight, kappa).unwrap();
        let rb = window(&bent, &spec, 5.0).unwrap();
        for name in [
            "rel_y",
            "rel_vy",
            "lat_vel_toward",
            "lane_offset",
            "gap_lat",
            "rel_yaw",
        ] {
            for k in 0..spec.n_steps() {
                let (a, b) = (feat(&spec, &ra, k, name), feat(&spec, &rb, k, name));
                assert!((a - b).abs() < 0.05, "kappa {kappa} {name}@{k}: {a} vs {b}");
            }
        }
        let (a, b) = (feat(&spec, &ra, 10, "rel_x"), feat(&spec, &rb, 10, "rel_x"));
        assert!((a - b).abs() < 0.1, "rel_x {a} vs {b}");
    }
}

proptest! {
    /// Features live in the road frame: rotating and shifting the whole world (offsets up to
    /// 10⁷ m, as in UTM map frames) changes nothing.
    #[test]
    fn invariant_under_rigid_motion_of_the_world(
        theta in -3.1f64..3.1, sx in -1e7f64..1e7, sy in -1e7f64..1e7,
        rx in -40.0f64..40.0, ry in -8.0f64..8.0, dvx in -6.0f64..6.0, dvy in -1.5f64..1.5,
    ) {
        let spec = FeatureSpec::default();
        let a = pair(20.0, 5.0, (rx, ry), (dvx, dvy), 0.0, (0.0, 0.0));
        let b = pair(20.0, 5.0, (rx, ry), (dvx, dvy), theta, (sx, sy));
        let ra = window(&a, &spec, 4.0).unwrap();
        let rb = window(&b, &spec, 4.0).unwrap();
        for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
            prop_assert!((x - y).abs() < 1e-6 * (1.0 + x.abs()), "feature {} {} vs {}", i, x, y);
        }
    }
}

/// The step cache a scan uses writes what `window_features` writes for the same window, bit for
/// bit: on the scan benchmark's pack (the ego and 8 others in three lanes, all 30 m/s, so each
/// sits at the same place relative to the road frame's vertices every step) bent onto an arc
/// of 300 m, where a lone window's search for the road segment starts elsewhere than the
/// cache's; every window of every pair, with the third actors on the scan's grid, walking the
/// grid with gaps (as a scan does while a pair is far apart).
#[test]
fn step_cache_windows_equal_window_features() {
    use mlcp_testkit::scripted::{frame, pace_pack};
    let spec = FeatureSpec::default();
    let straight = frame(&pace_pack(), 0.05, 120.0);
    let bent = mlcp_sim::bend_frame(&straight, 1.0 / 300.0).unwrap();
    let tracks = bent.tracks();
    let ego = *tracks.iter().find(|t| t.role == Role::Ego).unwrap();
    let road = RoadFrame::from_track(&ego, 3.5);
    let third = tracks
        .iter()
        .filter(|t| t.actor_id != ego.actor_id)
        .copied();
    let traffic = Traffic::new(third.collect()).with_grid(&road, spec.step_s, 0.0, 120.0);
    let (mut a, mut b) = (vec![0.0; spec.n_features()], vec![0.0; spec.n_features()]);
    let (mut values, mut exact, mut windows) = (0usize, 0usize, 0usize);
    let mut cache = StepCache::default();
    for other in tracks.iter().filter(|t| t.actor_id != ego.actor_id) {
        cache.clear();
        let (lo, hi) = t_end_range(&spec, &ego, other).unwrap();
        let k0 = (lo / spec.step_s).ceil() as i64 + 1;
        let k1 = (hi / spec.step_s).floor() as i64 - 1;
        for k in k0..=k1 {
            // Skip some windows, as a scan skips a pair while it is far apart.
            if k % 17 < 3 {
                continue;
            }
            let t_end = k as f64 * spec.step_s;
            window_features(&spec, &road, &traffic, &ego, other, t_end, &mut a).unwrap();
            cache
                .window(&spec, &road, &traffic, &ego, other, k, &mut b)
                .unwrap();
            windows += 1;
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                values += 1;
                exact += usize::from(x.to_bits() == y.to_bits());
                assert!(x.to_bits() == y.to_bits(), "k {k} feature {i}: {x} vs {y}");
            }
        }
    }
    assert!(windows > 3000, "{windows} windows");
    assert_eq!(exact, values);
    // Outside the tracks and a wrong buffer: the same errors.
    let other = tracks.iter().find(|t| t.actor_id != ego.actor_id).unwrap();
    cache.clear();
    assert!(matches!(
        cache.window(&spec, &road, &traffic, &ego, other, -5, &mut b),
        Err(WindowError::OutsideTrack { .. })
    ));
    assert!(matches!(
        cache.window(&spec, &road, &traffic, &ego, other, 100, &mut b[1..]),
        Err(WindowError::BufferLength { .. })
    ));
}

proptest! {
    /// The quantiser's rounding is `f64::round`, bit for bit (including -0.0 and halves).
    #[test]
    fn round_half_away_is_f64_round(
        x in prop_oneof![
            any::<f64>(),
            -1e12f64..1e12,
            (-2_000_000i64..2_000_000).prop_map(|n| n as f64 * 0.5),
            Just(0.49999999999999994), Just(-0.49999999999999994), Just(-0.0),
            Just(4_503_599_627_370_495.5), Just(-4_503_599_627_370_495.5),
            Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(f64::MIN_POSITIVE),
        ]
    ) {
        let (a, b) = (round_half_away(x), x.round());
        prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x}: {a} vs {b}");
    }
}
