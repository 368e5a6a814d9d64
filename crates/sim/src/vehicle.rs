//! Kinematic bicycle vehicles with acceleration, jerk, steering and steering-rate limits.

use serde::{Deserialize, Serialize};

/// Size and actuation limits of one vehicle type (all actors share them by default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    /// Bounding box length, m.
    pub length: f64,
    /// Bounding box width, m.
    pub width: f64,
    /// Wheelbase, m (the centre of the box sits midway between the axles).
    pub wheelbase: f64,
    /// Largest forward acceleration, m/s².
    pub max_accel: f64,
    /// Largest braking deceleration (positive), m/s².
    pub max_decel: f64,
    /// Largest jerk, m/s³.
    pub max_jerk: f64,
    /// Largest front-wheel steering angle, rad.
    pub max_steer: f64,
    /// Largest steering rate, rad/s.
    pub max_steer_rate: f64,
    /// Largest speed, m/s.
    pub max_speed: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            length: 4.6,
            width: 1.9,
            wheelbase: 2.8,
            max_accel: 3.0,
            max_decel: 9.0,
            max_jerk: 15.0,
            max_steer: 0.5,
            max_steer_rate: 0.6,
            max_speed: 45.0,
        }
    }
}

/// Dynamic state of one vehicle (centre of the box, world frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleState {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    /// Speed along the direction of travel, m/s (never negative).
    pub v: f64,
    /// Current longitudinal acceleration, m/s².
    pub a: f64,
    /// Current front-wheel steering angle, rad.
    pub steer: f64,
    /// World-frame velocity and acceleration of the centre (derived each step).
    pub vx: f64,
    pub vy: f64,
    pub ax: f64,
    pub ay: f64,
}

impl VehicleState {
    /// A vehicle driving straight along +x at speed `v`.
    pub fn straight(x: f64, y: f64, v: f64) -> Self {
        VehicleState {
            x,
            y,
            v,
            vx: v,
            ..Default::default()
        }
    }

    /// Advances by `dt` under commanded acceleration and steering, honouring the limits.
    #[inline]
    pub fn step(&mut self, p: &VehicleParams, accel_cmd: f64, steer_cmd: f64, dt: f64) {
        let a_target = accel_cmd.clamp(-p.max_decel, p.max_accel);
        let da = (a_target - self.a).clamp(-p.max_jerk * dt, p.max_jerk * dt);
        self.a += da;
        let s_target = steer_cmd.clamp(-p.max_steer, p.max_steer);
        let ds = (s_target - self.steer).clamp(-p.max_steer_rate * dt, p.max_steer_rate * dt);
        self.steer += ds;
        // Slip angle of the centre for a centre midway between the axles: tan(beta) = tan(steer)/2.
        let tb = 0.5 * self.steer.tan();
        let inv = 1.0 / (1.0 + tb * tb).sqrt();
        let (sb, cb) = (tb * inv, inv);
        let v0 = self.v;
        let v1 = (v0 + self.a * dt).clamp(0.0, p.max_speed);
        if v1 == 0.0 && self.a < 0.0 {
            self.a = 0.0;
        }
        let vm = 0.5 * (v0 + v1);
        // Semi-implicit update: heading first, then the position along the new course.
        self.yaw += vm * 2.0 / p.wheelbase * sb * dt;
        let (sy, cy) = self.yaw.sin_cos();
        let (s, c) = (sy * cb + cy * sb, cy * cb - sy * sb);
        self.x += vm * c * dt;
        self.y += vm * s * dt;
        self.v = v1;
        let (vx, vy) = (v1 * c, v1 * s);
        self.ax = (vx - self.vx) / dt;
        self.ay = (vy - self.vy) / dt;
        self.vx = vx;
        self.vy = vy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_driving_and_limits() {
        let p = VehicleParams::default();
        let mut s = VehicleState::straight(0.0, 0.0, 20.0);
        for _ in 0..20 {
            s.step(&p, 100.0, 0.0, 0.05);
        }
        // Jerk-limited ramp to max_accel, then capped at it.
        assert!(s.a <= p.max_accel + 1e-12);
        assert!(s.v > 20.0 && s.v < 20.0 + p.max_accel * 1.0);
        assert!(s.y.abs() < 1e-12 && s.yaw.abs() < 1e-12);
        for _ in 0..400 {
            s.step(&p, -100.0, 0.0, 0.05);
        }
        assert_eq!(s.v, 0.0);
        assert!(s.a >= -p.max_decel - 1e-12);
    }

    #[test]
    fn steering_is_rate_limited_and_turns_left() {
        let p = VehicleParams::default();
        let mut s = VehicleState::straight(0.0, 0.0, 10.0);
        s.step(&p, 0.0, 1.0, 0.05);
        assert!((s.steer - p.max_steer_rate * 0.05).abs() < 1e-12);
        for _ in 0..40 {
            s.step(&p, 0.0, 1.0, 0.05);
        }
        assert!(s.steer <= p.max_steer + 1e-12);
        assert!(s.y > 0.0 && s.yaw > 0.0);
    }
}
