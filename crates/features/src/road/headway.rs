//! Car-following measures along the road: the bumper-to-bumper headway, the time headway, and
//! the constant-acceleration time-to-collision along the road (the definitions CommonRoad-CriMe
//! uses; `tests/it/commonroad_crime.rs` compares them with CriMe's values).

use super::{RoadFrame, RoadPose};
use mlcp_frame::ActorTrack;

/// The gap along the road from the ego's front to the other's rear (m): the other's s minus
/// half its extent along the road, minus the ego's s plus half its own. Negative when the
/// other's rear is not ahead of the ego's front.
#[inline]
pub fn headway_m(ego: &RoadPose, other: &RoadPose) -> f64 {
    (other.s - other.half_s) - (ego.s + ego.half_s)
}

/// Time headway (s): [`headway_m`] over the ego's speed along the road; infinite when the other
/// is not ahead or the ego is not moving forward.
pub fn time_headway_s(ego: &RoadPose, other: &RoadPose) -> f64 {
    let gap = headway_m(ego, other);
    if gap < 0.0 || ego.v_s <= 1e-6 {
        f64::INFINITY
    } else {
        gap / ego.v_s
    }
}

/// Time headway along the ego's recorded path (s), as CriMe's THW: from sample `i`, the time
/// until the ego's front first passes `target_s` (the other's rear as it was at sample `i`),
/// following the ego's own later samples; infinite when it is already past or the track ends
/// first. Sample-accurate (a multiple of the sample interval), like CriMe's.
pub fn path_time_headway_s(road: &RoadFrame, ego: &ActorTrack, i: usize, target_s: f64) -> f64 {
    let front = |j: usize| {
        let p = road.pose(&ego.sample(j), road.seg_at_time(ego.t[j]));
        p.s + p.half_s
    };
    if i >= ego.len() || front(i) > target_s {
        return f64::INFINITY;
    }
    (i + 1..ego.len())
        .find(|&j| front(j) > target_s)
        .map_or(f64::INFINITY, |j| ego.t[j] - ego.t[i])
}

/// Time until a gap of `gap` m closes when it changes at `dv` m/s (other minus ego: negative
/// when closing) and `da` m/s² (Jansson 2005, *Collision avoidance theory*, eq. 5.26): the
/// first t ≥ 0 with `gap + dv t + da t²/2 = 0`; infinite when it never closes. A closed gap
/// (≤ 0) is 0. With |da| ≤ 0.1 m/s² the constant-velocity `−gap/dv` is used, as CriMe does.
pub fn ttc_const_accel_s(gap: f64, dv: f64, da: f64) -> f64 {
    if gap <= 0.0 {
        return 0.0;
    }
    if da.abs() <= 0.1 {
        return if dv < 0.0 { -gap / dv } else { f64::INFINITY };
    }
    let disc = dv * dv - 2.0 * gap * da;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // Roots of da/2 t² + dv t + gap: the smallest non-negative one.
    let r = disc.sqrt();
    let (t1, t2) = ((-dv - r) / da, (-dv + r) / da);
    [t1.min(t2), t1.max(t2)]
        .into_iter()
        .find(|&t| t >= 0.0)
        .unwrap_or(f64::INFINITY)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(s: f64, v_s: f64, half_s: f64) -> RoadPose {
        RoadPose {
            s,
            d: 0.0,
            v_s,
            v_d: 0.0,
            a_s: 0.0,
            a_d: 0.0,
            cos_rel: 1.0,
            sin_rel: 0.0,
            half_s,
            half_d: 0.9,
            seg: 0,
        }
    }

    #[test]
    fn headway_is_bumper_to_bumper_and_time_headway_divides_by_the_ego_speed() {
        let (e, o) = (pose(0.0, 20.0, 2.25), pose(30.0, 15.0, 2.5));
        assert!((headway_m(&e, &o) - 25.25).abs() < 1e-12);
        assert!((time_headway_s(&e, &o) - 25.25 / 20.0).abs() < 1e-12);
        assert!(
            time_headway_s(&o, &e).is_infinite(),
            "a follower is not a headway"
        );
        assert!(time_headway_s(&pose(0.0, 0.0, 2.0), &o).is_infinite());
    }

    #[test]
    fn path_time_headway_follows_the_recorded_samples() {
        use mlcp_frame::{FrameBuilder, RawSample, Role};
        let mut b = FrameBuilder::new();
        for k in 0..50 {
            let t = k as f64 * 0.1;
            b.push(RawSample {
                t,
                actor_id: 1,
                role: Role::Ego,
                x: 10.0 * t + 0.5 * t * t,
                y: 0.0,
                yaw: Some(0.0),
                vx: 10.0 + t,
                vy: 0.0,
                ax: Some(1.0),
                ay: Some(0.0),
                length: 4.0,
                width: 2.0,
                class: Default::default(),
            });
        }
        let (f, _) = b.finish().unwrap();
        let ego = f.track(1).unwrap();
        let road = RoadFrame::from_track(&ego, 3.5);
        let front0 = road.pose(&ego.sample(0), 0).s + 2.0;
        // 15 m ahead of the front at 10 m/s accelerating at 1 m/s²: 10 t + t²/2 = 15, t ≈ 1.40.
        let thw = path_time_headway_s(&road, &ego, 0, front0 + 15.0);
        assert!((thw - 1.5).abs() < 1e-9, "first sample past 1.40 s: {thw}");
        assert!(path_time_headway_s(&road, &ego, 0, front0 - 1.0).is_infinite());
        assert!(path_time_headway_s(&road, &ego, 0, front0 + 500.0).is_infinite());
    }

    #[test]
    fn constant_acceleration_ttc_solves_the_gap_equation() {
        // Closing at 5 m/s, no relative acceleration: 20 m in 4 s.
        assert!((ttc_const_accel_s(20.0, -5.0, 0.0) - 4.0).abs() < 1e-12);
        // The leader brakes at 2 m/s² relative, from equal speeds: 20 = t², t = √20.
        assert!((ttc_const_accel_s(20.0, 0.0, -2.0) - 20f64.sqrt()).abs() < 1e-12);
        // Closing, but the ego brakes harder than needed: the gap never closes.
        assert!(ttc_const_accel_s(20.0, -5.0, 2.0).is_infinite());
        // Closing, ego braking gently: the first root.
        let t = ttc_const_accel_s(20.0, -5.0, 0.5);
        assert!(
            (20.0 - 5.0 * t + 0.25 * t * t).abs() < 1e-9 && t > 4.0,
            "{t}"
        );
        assert!(ttc_const_accel_s(20.0, 3.0, 0.0).is_infinite());
        assert_eq!(ttc_const_accel_s(-0.1, 3.0, 0.0), 0.0);
    }
}
