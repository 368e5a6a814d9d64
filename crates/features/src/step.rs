//! The per-step features: the other actor's state relative to the ego, in the road frame, and
//! the derived gap, closing-speed, lane-offset and time-to-collision quantities.

use crate::road::RoadPose;
use mlcp_frame::Sample;

/// The pair's per-step feature names, in order (see [`step_features`] for their definitions).
pub const PAIR_FEATURES: [&str; 15] = [
    "rel_x",
    "rel_y",
    "rel_vx",
    "rel_vy",
    "rel_ax",
    "rel_ay",
    "ego_speed",
    "ego_accel",
    "rel_yaw",
    "gap_long",
    "gap_lat",
    "closing_speed",
    "lane_offset",
    "lat_vel_toward",
    "ttc",
];

/// The ego's lateral offset from the road's reference line at the window's first step: the
/// ego's lane for `lane_offset` (assuming it drives in its lane at the start of the window).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepAnchor {
    pub d: f64,
}

impl StepAnchor {
    pub fn from_ego(e: &RoadPose) -> Self {
        StepAnchor { d: e.d }
    }
}

/// Writes the [`PAIR_FEATURES`] of the other (road pose `ro`) relative to the ego (sample `e`,
/// road pose `re`) into `out` (length 15). Both are in the
/// road frame ([`crate::road`]: s along the reference line, d across it to the left), so a
/// curve is not a lateral motion and nothing depends on the world axes:
///
/// | feature | meaning (road frame) |
/// |---|---|
/// | `rel_x`, `rel_y` | other minus ego in s and d (m) |
/// | `rel_vx`, `rel_vy` | difference of the speeds along (ds/dt) and across (dd/dt) the road (m/s) |
/// | `rel_ax`, `rel_ay` | difference of the accelerations along and across the road, the curve's centripetal part removed (m/s²) |
/// | `ego_speed` | ego speed (m/s) |
/// | `ego_accel` | ego acceleration along its heading (m/s²) |
/// | `rel_yaw` | other's heading relative to the road minus the ego's, wrapped to (-π, π] (rad) |
/// | `gap_long` | bumper gap along the road: `|rel_x|` minus both half extents along it (m, < 0 when the boxes overlap in s) |
/// | `gap_lat` | side gap across the road, likewise (m) |
/// | `closing_speed` | rate at which the road-frame distance shrinks (m/s, > 0 closing) |
/// | `lane_offset` | the other's d minus the ego's d at the window's first step (m) |
/// | `lat_vel_toward` | lateral relative velocity toward the ego (m/s, > 0 approaching) |
/// | `ttc` | time until both the longitudinal and the lateral gap close at constant relative velocity, capped at `ttc_cap` (s; 0 when the boxes overlap) |
pub fn step_features(
    e: &Sample,
    re: &RoadPose,
    ro: &RoadPose,
    anchor: &StepAnchor,
    ttc_cap: f64,
    out: &mut [f64],
) {
    let (s, c) = e.yaw.sin_cos();
    let rel_x = ro.s - re.s;
    let rel_y = ro.d - re.d;
    let rel_vx = ro.v_s - re.v_s;
    let rel_vy = ro.v_d - re.v_d;
    let ego_speed = e.vx.hypot(e.vy);
    let ego_accel = c * e.ax + s * e.ay;
    // sin/cos of (other's relative heading − ego's relative heading).
    let sr = ro.sin_rel * re.cos_rel - ro.cos_rel * re.sin_rel;
    let cr = ro.cos_rel * re.cos_rel + ro.sin_rel * re.sin_rel;
    let rel_yaw = sr.atan2(cr);
    let gap_long = rel_x.abs() - re.half_s - ro.half_s;
    let gap_lat = rel_y.abs() - re.half_d - ro.half_d;
    let dist = rel_x.hypot(rel_y).max(1e-9);
    let closing_speed = -(rel_x * rel_vx + rel_y * rel_vy) / dist;
    let lane_offset = ro.d - anchor.d;
    let lat_vel_toward = -rel_y.signum() * rel_vy;
    let long_closing = -rel_x.signum() * rel_vx;
    let t_long = time_to_close(gap_long, long_closing);
    let t_lat = time_to_close(gap_lat, lat_vel_toward);
    let ttc = t_long.max(t_lat).min(ttc_cap);
    let vals = [
        rel_x,
        rel_y,
        rel_vx,
        rel_vy,
        ro.a_s - re.a_s,
        ro.a_d - re.a_d,
        ego_speed,
        ego_accel,
        rel_yaw,
        gap_long,
        gap_lat,
        closing_speed,
        lane_offset,
        lat_vel_toward,
        ttc,
    ];
    out.copy_from_slice(&vals);
}

/// Seconds until a gap closes at `closing` m/s (0 when already closed, infinite when opening).
fn time_to_close(gap: f64, closing: f64) -> f64 {
    if gap <= 0.0 {
        0.0
    } else if closing > 1e-6 {
        gap / closing
    } else {
        f64::INFINITY
    }
}
