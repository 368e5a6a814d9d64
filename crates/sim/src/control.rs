//! Controllers: the ego's ADAS (lane keeping, IDM adaptive cruise, automatic emergency braking)
//! and the lateral tracking controller that steers any vehicle to a target lateral position.

use super::vehicle::{VehicleParams, VehicleState};
use serde::{Deserialize, Serialize};

/// The ego's ADAS settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EgoParams {
    /// Cruise set speed, m/s.
    pub set_speed: f64,
    /// IDM desired time headway, s.
    pub headway: f64,
    /// IDM standstill gap, m.
    pub min_gap: f64,
    /// IDM maximum acceleration, m/s².
    pub accel: f64,
    /// IDM comfortable deceleration (positive), m/s².
    pub comfort_decel: f64,
    /// Deceleration the cruise control may command at most (positive), m/s².
    pub acc_max_decel: f64,
    /// Automatic emergency braking on.
    pub aeb: bool,
    /// AEB triggers when the time to collision with the in-path leader drops below this, s.
    pub aeb_ttc: f64,
    /// AEB braking deceleration (positive), m/s².
    pub aeb_decel: f64,
    /// Only actors whose centre is within this distance are perceived, m.
    pub sensing_range: f64,
    /// Lateral margin added to the ego's half width when deciding that an actor is in its path, m.
    pub path_margin: f64,
}

impl Default for EgoParams {
    fn default() -> Self {
        EgoParams {
            set_speed: 25.0,
            headway: 1.5,
            min_gap: 2.0,
            accel: 1.5,
            comfort_decel: 2.0,
            acc_max_decel: 4.0,
            aeb: true,
            aeb_ttc: 1.2,
            aeb_decel: 8.0,
            sensing_range: 80.0,
            path_margin: 0.2,
        }
    }
}

/// Gains of the lateral tracking controller (shared by all actors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LateralParams {
    /// Heading command per metre of lateral error, rad/m.
    pub k_y: f64,
    /// Largest heading relative to the road the controller asks for, rad. The default, 0.04 rad,
    /// is about 1 m/s of lateral speed at highway speed: a lane change takes 3–4 s, as measured
    /// in naturalistic data. (At 0.12 rad a lane change took under a second, collisions were
    /// decided after the MLCP's window closed, and a forest on X = 1 s windows reached F1 0.27.)
    pub max_heading: f64,
    /// Yaw-rate command per radian of heading error, 1/s.
    pub k_yaw: f64,
}

impl Default for LateralParams {
    fn default() -> Self {
        LateralParams {
            k_y: 0.12,
            max_heading: 0.04,
            k_yaw: 2.5,
        }
    }
}

/// Steering command that brings the vehicle to lateral position `y_target` on a road along +x.
#[inline]
pub fn steer_to(s: &VehicleState, p: &VehicleParams, lat: &LateralParams, y_target: f64) -> f64 {
    let heading_cmd = (lat.k_y * (y_target - s.y)).clamp(-lat.max_heading, lat.max_heading);
    let yaw_rate = lat.k_yaw * (heading_cmd - s.yaw);
    let v = s.v.max(1.0);
    // Kinematic bicycle: yaw rate = v tan(steer) / wheelbase (small slip).
    (yaw_rate * p.wheelbase / v).atan()
}

/// Steering command of a lane change at a chosen lateral speed: the lateral-speed command is
/// 1 m/s per metre of offset from `y_target`, capped at `lat_speed`, and becomes a heading
/// command at the current speed (at least 2 m/s, heading at most 0.5 rad).
#[inline]
pub fn steer_at_speed(
    s: &VehicleState,
    p: &VehicleParams,
    lat: &LateralParams,
    lat_speed: f64,
    y_target: f64,
) -> f64 {
    let vy_cmd = (y_target - s.y).clamp(-lat_speed, lat_speed);
    let v = s.v.max(2.0);
    let heading_cmd = (vy_cmd / v).clamp(-0.5, 0.5).asin();
    let yaw_rate = lat.k_yaw * (heading_cmd - s.yaw);
    (yaw_rate * p.wheelbase / v).atan()
}

/// What the ego perceives of the nearest in-path actor ahead.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leader {
    /// Bumper-to-bumper gap, m.
    pub gap: f64,
    /// The leader's speed along x, m/s.
    pub v: f64,
}

/// The nearest actor ahead of the ego that is within sensing range and laterally in its path.
#[inline]
pub fn find_leader(
    ego: &VehicleState,
    ego_p: &VehicleParams,
    params: &EgoParams,
    others: &[(VehicleState, VehicleParams)],
) -> Option<Leader> {
    let mut best: Option<Leader> = None;
    for (o, op) in others {
        let (dx, dy) = (o.x - ego.x, o.y - ego.y);
        if dx <= 0.0 || dx * dx + dy * dy > params.sensing_range * params.sensing_range {
            continue;
        }
        if dy.abs() > 0.5 * (ego_p.width + op.width) + params.path_margin {
            continue;
        }
        let gap = dx - 0.5 * (ego_p.length + op.length);
        if best.is_none_or(|b| gap < b.gap) {
            best = Some(Leader { gap, v: o.vx });
        }
    }
    best
}

/// The ego's longitudinal command: IDM car following, overridden by AEB when a collision is
/// imminent.
#[inline]
pub fn ego_accel(ego: &VehicleState, params: &EgoParams, leader: Option<Leader>) -> f64 {
    let v = ego.v;
    let free = 1.0 - (v / params.set_speed).powi(4);
    let Some(l) = leader else {
        return params.accel * free;
    };
    let dv = v - l.v;
    let s_star = params.min_gap
        + (v * params.headway + v * dv / (2.0 * (params.accel * params.comfort_decel).sqrt()))
            .max(0.0);
    let gap = l.gap.max(0.1);
    let idm = params.accel * (free - (s_star / gap).powi(2));
    if params.aeb && dv > 0.0 && l.gap / dv < params.aeb_ttc {
        return -params.aeb_decel;
    }
    idm.max(-params.acc_max_decel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idm_free_road_and_following() {
        let p = EgoParams::default();
        let s = VehicleState::straight(0.0, 0.0, 20.0);
        assert!(ego_accel(&s, &p, None) > 0.0);
        let at_set = VehicleState::straight(0.0, 0.0, p.set_speed);
        assert!(ego_accel(&at_set, &p, None).abs() < 1e-12);
        // A slow leader close ahead: brake, capped by the cruise limit.
        let close = Leader { gap: 10.0, v: 10.0 };
        let a = ego_accel(&s, &EgoParams { aeb: false, ..p }, Some(close));
        assert!((a + p.acc_max_decel).abs() < 1e-12);
        // Imminent collision with AEB on: full braking.
        assert_eq!(ego_accel(&s, &p, Some(close)), -p.aeb_decel);
    }

    #[test]
    fn leader_selection_respects_path_and_range() {
        let (vp, ep) = (VehicleParams::default(), EgoParams::default());
        let ego = VehicleState::straight(0.0, 0.0, 20.0);
        let ahead = (VehicleState::straight(30.0, 0.3, 15.0), vp);
        let side = (VehicleState::straight(10.0, 3.5, 15.0), vp);
        let far = (VehicleState::straight(200.0, 0.0, 15.0), vp);
        let behind = (VehicleState::straight(-20.0, 0.0, 15.0), vp);
        let l = find_leader(&ego, &vp, &ep, &[side, far, ahead, behind]).unwrap();
        assert!((l.gap - (30.0 - vp.length)).abs() < 1e-12);
        assert!(find_leader(&ego, &vp, &ep, &[side, far, behind]).is_none());
    }

    #[test]
    fn lateral_controller_converges() {
        let vp = VehicleParams::default();
        let lat = LateralParams::default();
        let mut s = VehicleState::straight(0.0, 0.0, 25.0);
        for _ in 0..200 {
            let st = steer_to(&s, &vp, &lat, 3.5);
            s.step(&vp, 0.0, st, 0.05);
        }
        assert!((s.y - 3.5).abs() < 0.05, "y = {}", s.y);
        assert!(s.yaw.abs() < 0.01);
    }

    #[test]
    fn lane_change_at_a_chosen_lateral_speed() {
        let vp = VehicleParams::default();
        let lat = LateralParams::default();
        for (v, speed) in [(25.0, 2.5), (10.0, 1.5), (30.0, 0.4)] {
            let mut s = VehicleState::straight(0.0, 0.0, v);
            let mut peak: f64 = 0.0;
            for _ in 0..400 {
                let st = steer_at_speed(&s, &vp, &lat, speed, 3.5);
                s.step(&vp, 0.0, st, 0.05);
                peak = peak.max(s.vy);
            }
            assert!((s.y - 3.5).abs() < 0.05, "v {v}: y = {}", s.y);
            assert!(
                peak > 0.8 * speed && peak < 1.15 * speed,
                "v {v}: peak {peak}"
            );
        }
    }
}
