//! Tests of the road frame: straight and curved paths, lane changes, far map coordinates,
//! stopped egos, and the lane-width estimate.

use super::*;
use mlcp_frame::{FrameBuilder, Role, Sample, TrajectoryFrame};

/// An ego driving at `v` along an arc of curvature `kappa` (0 = straight) from world (x0, y0)
/// with heading `h0`, with an optional lateral move of `dy` m starting at `t_lc` over 4 s.
fn arc_frame(
    kappa: f64,
    v: f64,
    secs: f64,
    x0: f64,
    y0: f64,
    h0: f64,
    lc: Option<(f64, f64)>,
) -> TrajectoryFrame {
    let mut b = FrameBuilder::with_capacity(1000).trusted();
    let n = (secs * 20.0) as usize;
    for i in 0..=n {
        let t = i as f64 * 0.05;
        let (d, vd) = match lc {
            Some((t0, dy)) if t > t0 => {
                let u = ((t - t0) / 4.0).min(1.0);
                let w = std::f64::consts::PI / 4.0;
                let vd = if u < 1.0 {
                    dy * w / 2.0 * (std::f64::consts::PI * u).sin()
                } else {
                    0.0
                };
                (dy * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0, vd)
            }
            _ => (0.0, 0.0),
        };
        let s = v * t;
        let (cx, cy, h) = arc_point(kappa, s);
        let (sh, ch) = h.sin_cos();
        let (px, py) = (cx - d * sh, cy + d * ch);
        let vs = v * (1.0 - kappa * d);
        let (vx, vy) = (vs * ch - vd * sh, vs * sh + vd * ch);
        let (sr, cr) = h0.sin_cos();
        b.push_sample(Sample {
            t,
            actor_id: 0,
            role: Role::Ego,
            x: x0 + cr * px - sr * py,
            y: y0 + sr * px + cr * py,
            yaw: h0 + h + vd.atan2(vs),
            vx: cr * vx - sr * vy,
            vy: sr * vx + cr * vy,
            ax: 0.0,
            ay: 0.0,
            length: 4.6,
            width: 1.9,
        });
    }
    b.finish().unwrap().0
}

/// Centre-line point and heading at arc length `s` of an arc of curvature `kappa` from the origin.
fn arc_point(kappa: f64, s: f64) -> (f64, f64, f64) {
    if kappa.abs() < 1e-12 {
        return (s, 0.0, 0.0);
    }
    let h = kappa * s;
    (h.sin() / kappa, (1.0 - h.cos()) / kappa, h)
}

#[test]
fn straight_path_is_its_own_reference() {
    let f = arc_frame(0.0, 25.0, 20.0, 0.0, 0.0, 0.0, None);
    let road = RoadFrame::from_track(&f.track(0).unwrap(), 3.5);
    let s0 = road.project(0.0, 0.0, 0).s;
    let p = road.project(100.0, 3.5, 0);
    assert!(
        (p.s - s0 - 100.0).abs() < 1e-6 && (p.d - 3.5).abs() < 1e-6,
        "{p:?}"
    );
    // Beyond the end the line continues straight.
    let q = road.project(900.0, -1.0, road.len());
    assert!(
        (q.s - s0 - 900.0).abs() < 1e-6 && (q.d + 1.0).abs() < 1e-6,
        "{q:?}"
    );
}

#[test]
fn arc_is_followed_both_ways() {
    for kappa in [1.0 / 250.0, -1.0 / 250.0, 1.0 / 1000.0] {
        let f = arc_frame(kappa, 25.0, 16.0, 0.0, 0.0, 0.0, None);
        let road = RoadFrame::from_track(&f.track(0).unwrap(), 3.5);
        let s0 = road.project(0.0, 0.0, 0).s;
        // 500 m lies beyond the 400 m path: on the arc that extends it.
        for s in [50.0, 200.0, 390.0, 500.0] {
            // A point 3.5 m left of the centre line at arc length s.
            let (cx, cy, h) = arc_point(kappa, s);
            let (x, y) = (cx - 3.5 * h.sin(), cy + 3.5 * h.cos());
            let p = road.project(x, y, 0);
            assert!((p.d - 3.5).abs() < 0.02, "kappa {kappa} s {s}: d {}", p.d);
            assert!(
                (p.s - s0 - s).abs() < 0.05,
                "kappa {kappa} s {s}: s {}",
                p.s - s0
            );
            assert!(
                (p.kappa - kappa).abs() < 2e-4,
                "kappa {} vs {kappa}",
                p.kappa
            );
        }
    }
}

#[test]
fn ego_lane_change_on_a_curve_shows_in_d() {
    let kappa = 1.0 / 500.0;
    let f = arc_frame(kappa, 25.0, 30.0, 0.0, 0.0, 0.0, Some((12.0, 3.5)));
    let tr = f.track(0).unwrap();
    let road = RoadFrame::from_track(&tr, 3.5);
    let d_at = |t: f64| {
        let s = tr.at(t).unwrap();
        road.project(s.x, s.y, road.seg_at_time(t)).d
    };
    // Across the 4 s manoeuvre the ego's offset grows by most of the lane width.
    let moved = d_at(16.5) - d_at(11.5);
    assert!(moved > 2.5, "moved {moved}");
    // Its lateral speed in the road frame peaks near the true 1.37 m/s.
    let s = tr.at(14.0).unwrap();
    let p = road.pose(&s, road.seg_at_time(14.0));
    assert!(p.v_d > 1.0 && p.v_d < 1.6, "v_d {}", p.v_d);
}

#[test]
fn far_map_coordinates_and_rotation_change_nothing() {
    let a = arc_frame(1.0 / 300.0, 25.0, 20.0, 0.0, 0.0, 0.0, Some((5.0, 3.5)));
    let b = arc_frame(
        1.0 / 300.0,
        25.0,
        20.0,
        6.9e6,
        -9.9e6,
        2.1,
        Some((5.0, 3.5)),
    );
    let ra = RoadFrame::from_track(&a.track(0).unwrap(), 3.5);
    let rb = RoadFrame::from_track(&b.track(0).unwrap(), 3.5);
    let (sr, cr) = 2.1f64.sin_cos();
    for (px, py) in [(30.0, 4.0), (150.0, 30.0), (300.0, 120.0)] {
        let pa = ra.project(px, py, 0);
        let pb = rb.project(6.9e6 + cr * px - sr * py, -9.9e6 + sr * px + cr * py, 0);
        assert!(
            (pa.s - pb.s).abs() < 1e-6 && (pa.d - pb.d).abs() < 1e-6,
            "{pa:?} {pb:?}"
        );
    }
}

#[test]
fn stopped_ego_gives_a_line_along_its_yaw() {
    let f = arc_frame(0.0, 0.0, 5.0, 10.0, 20.0, 0.5, None);
    let road = RoadFrame::from_track(&f.track(0).unwrap(), 3.5);
    let (s, c) = 0.5f64.sin_cos();
    let p = road.project(10.0 + 8.0 * c - 2.0 * s, 20.0 + 8.0 * s + 2.0 * c, 0);
    assert!(
        (p.s - 8.0).abs() < 1e-9 && (p.d - 2.0).abs() < 1e-9,
        "{p:?}"
    );
}

#[test]
fn to_world_inverts_project() {
    let f = arc_frame(-1.0 / 400.0, 20.0, 15.0, 5.0, 5.0, 1.0, None);
    let road = RoadFrame::from_track(&f.track(0).unwrap(), 3.5);
    let (x, y) = road.to_world(120.0, -3.0);
    let p = road.project(x, y, 0);
    assert!(
        (p.s - 120.0).abs() < 0.05 && (p.d + 3.0).abs() < 0.01,
        "{p:?}"
    );
}

#[test]
fn lane_width_is_estimated_from_traffic_or_refused() {
    let lanes: Vec<f64> = (0..60)
        .map(|i| ((i % 3) as f64 - 1.0) * 3.7 + 0.05 * ((i % 7) as f64 - 3.0))
        .collect();
    let w = estimate_lane_width(&lanes).expect("clustered offsets");
    assert!((w - 3.7).abs() < 0.05, "w {w}");
    let spread: Vec<f64> = (0..60).map(|i| i as f64 * 0.37 - 11.0).collect();
    assert_eq!(estimate_lane_width(&spread), None);
    assert_eq!(estimate_lane_width(&[0.0; 50]), None);
    assert_eq!(estimate_lane_width(&lanes[..5]), None);
}
