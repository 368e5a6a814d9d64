//! Responsibility-Sensitive Safety distances (Shalev-Shwartz, Shammah, Shashua 2017): the safe
//! longitudinal distance between a rear and a front vehicle driving the same way, and the safe
//! lateral distance between two vehicles side by side. Pure functions of speeds and parameters.

use super::FaultConfig;

/// The safe longitudinal distance (m, bumper to bumper) behind a front vehicle:
///
/// `d_min = [ v_r ρ + ½ a_max,accel ρ² + (v_r + ρ a_max,accel)² / (2 a_min,brake) − v_f² / (2 a_max,brake) ]₊`
///
/// with `v_r`, `v_f` the rear and front speeds along the road (m/s, negative speeds count as 0).
pub fn safe_longitudinal_distance(v_rear: f64, v_front: f64, p: &FaultConfig) -> f64 {
    let rho = p.response_time_s;
    let vr = v_rear.max(0.0);
    let vf = v_front.max(0.0);
    let vr_rho = vr + rho * p.a_max_accel;
    let d = vr * rho + 0.5 * p.a_max_accel * rho * rho + vr_rho * vr_rho / (2.0 * p.a_min_brake)
        - vf * vf / (2.0 * p.a_max_brake);
    d.max(0.0)
}

/// The worst-case lateral displacement (m) towards the other vehicle of a vehicle whose lateral
/// speed towards it is `u` (m/s): it accelerates towards the other at `lat_a_max_accel` for ρ,
/// then brakes its lateral motion at `lat_a_min_brake` (signed, so moving away counts negative).
fn lateral_reach(u: f64, p: &FaultConfig) -> f64 {
    let rho = p.response_time_s;
    let u_rho = u + rho * p.lat_a_max_accel;
    u * rho + 0.5 * p.lat_a_max_accel * rho * rho + u_rho * u_rho.abs() / (2.0 * p.lat_a_min_brake)
}

/// The safe lateral distance (m, side to side) between two vehicles whose lateral speeds
/// towards each other are `u1` and `u2` (m/s, positive = approaching):
///
/// `d_min,lat = μ + [ (2u₁ + ρa)/2·ρ + u₁,ρ|u₁,ρ|/(2b) + (2u₂ + ρa)/2·ρ + u₂,ρ|u₂,ρ|/(2b) ]₊`
///
/// with `a = lat_a_max_accel`, `b = lat_a_min_brake`, `uᵢ,ρ = uᵢ + ρa`: RSS's lateral formula
/// written with approach speeds.
pub fn safe_lateral_distance(u1: f64, u2: f64, p: &FaultConfig) -> f64 {
    p.lat_margin_m + (lateral_reach(u1, p) + lateral_reach(u2, p)).max(0.0)
}

/// Distance (m) a vehicle at speed `v` needs to stop when braking at `a`.
pub fn stopping_distance(v: f64, a: f64) -> f64 {
    let v = v.max(0.0);
    v * v / (2.0 * a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn longitudinal_matches_hand_computation() {
        let p = FaultConfig::default();
        // v_r = v_f = 30 m/s, ρ = 0.5, a_acc = 3.5, a_min = 4, a_max = 8:
        // 15 + 0.4375 + 31.75² / 8 − 900 / 16 = 15.4375 + 126.0078 − 56.25
        let d = safe_longitudinal_distance(30.0, 30.0, &p);
        assert!(
            (d - (15.4375 + 31.75f64.powi(2) / 8.0 - 56.25)).abs() < 1e-9,
            "{d}"
        );
        // A much faster front vehicle needs no distance.
        assert_eq!(safe_longitudinal_distance(10.0, 40.0, &p), 0.0);
    }

    #[test]
    fn lateral_at_rest_is_margin_plus_drift() {
        let p = FaultConfig::default();
        let d = safe_lateral_distance(0.0, 0.0, &p);
        // Each side: 0.5·0.2·0.25 + 0.1² / 1.6 = 0.025 + 0.00625.
        assert!((d - (0.1 + 2.0 * 0.03125)).abs() < 1e-12, "{d}");
        // Moving apart fast enough needs only the margin.
        assert_eq!(safe_lateral_distance(-2.0, -2.0, &p), p.lat_margin_m);
        assert!(safe_lateral_distance(1.0, 0.0, &p) > 1.0);
    }

    proptest! {
        #[test]
        fn longitudinal_is_monotone(vr in 0.0..60.0f64, vf in 0.0..60.0f64, dv in 0.0..10.0f64) {
            let p = FaultConfig::default();
            let d = safe_longitudinal_distance(vr, vf, &p);
            prop_assert!(d >= 0.0);
            prop_assert!(safe_longitudinal_distance(vr + dv, vf, &p) >= d);
            prop_assert!(safe_longitudinal_distance(vr, vf + dv, &p) <= d);
        }

        #[test]
        fn lateral_is_monotone(u1 in -3.0..3.0f64, u2 in -3.0..3.0f64, du in 0.0..2.0f64) {
            let p = FaultConfig::default();
            let d = safe_lateral_distance(u1, u2, &p);
            prop_assert!(d >= p.lat_margin_m);
            prop_assert!(safe_lateral_distance(u1 + du, u2, &p) >= d);
            prop_assert!((safe_lateral_distance(u2, u1, &p) - d).abs() < 1e-12);
        }
    }
}
