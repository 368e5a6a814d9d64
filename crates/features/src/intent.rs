//! The intent features of one window step: what the third actors around the pair say about
//! what the other is about to do — its gap, closing speed and the acceleration of its own
//! leader, and the room in the ego's adjacent lanes — in the ego's road frame.

use super::traffic::{Neighbour, Traffic};
use crate::road::{RoadFrame, RoadPose};

/// Names of the intent features, in order (see [`intent_features`]).
pub const INTENT_FEATURES: [&str; 5] = [
    "lead_gap",
    "lead_closing",
    "lead_accel",
    "room_left",
    "room_right",
];

/// A lane of the features (m): fixed, so that the features do not depend on the configured or
/// estimated lane width; lanes of 3.0–3.9 m still put a neighbour in the right lane.
pub const LANE_M: f64 = 3.5;
/// `lead_gap` when the other has no leader within it (m).
pub const LEAD_GAP_CAP_M: f64 = 100.0;
/// `room_left` / `room_right` when the lane is free within it (m).
pub const ROOM_CAP_M: f64 = 50.0;
/// Third actors farther than this from the ego along the road are ignored (m).
const SCOPE_S_M: f64 = 200.0;

/// Writes the [`INTENT_FEATURES`] at time `t` into `out` (length 5): the ego at road pose `re`,
/// the other (id `other_id`) at `ro`, the third actors from `traffic` (any actor with the ego's
/// or the other's id is skipped).
///
/// | feature | meaning (road frame, lanes of [`LANE_M`]) |
/// |---|---|
/// | `lead_gap` | bumper gap from the other to the nearest third actor ahead of it in its lane (\|Δd\| < half a lane), capped at [`LEAD_GAP_CAP_M`] (m) |
/// | `lead_closing` | the other's speed along the road minus that leader's (m/s, > 0 closing; 0 without a leader) |
/// | `lead_accel` | that leader's acceleration along the road (m/s²; 0 without a leader) |
/// | `room_left`, `room_right` | free gap along the road between the ego and the nearest third actor in the ego's left / right adjacent lane (ahead or behind; 0 when one is alongside), capped at [`ROOM_CAP_M`] (m) |
#[allow(clippy::too_many_arguments)]
pub fn intent_features(
    road: &RoadFrame,
    traffic: &Traffic,
    t: f64,
    ego_id: u64,
    other_id: u64,
    re: &RoadPose,
    ro: &RoadPose,
    out: &mut [f64],
) {
    let mut lead: Option<(f64, Neighbour)> = None;
    let (mut left, mut right) = (ROOM_CAP_M, ROOM_CAP_M);
    traffic.for_each_at(road, t, |n| {
        if n.actor_id == ego_id || n.actor_id == other_id || (n.s - re.s).abs() > SCOPE_S_M {
            return;
        }
        if (n.d - ro.d).abs() < 0.5 * LANE_M && n.s > ro.s {
            let gap = n.s - ro.s - n.half_s - ro.half_s;
            if lead.is_none_or(|(g, _)| gap < g) {
                lead = Some((gap, *n));
            }
        }
        let clear = ((n.s - re.s).abs() - n.half_s - re.half_s).max(0.0);
        let side = n.d - re.d;
        if (side - LANE_M).abs() < 0.5 * LANE_M {
            left = left.min(clear);
        } else if (side + LANE_M).abs() < 0.5 * LANE_M {
            right = right.min(clear);
        }
    });
    let (gap, closing, accel) = match lead {
        Some((g, n)) if g < LEAD_GAP_CAP_M => (g, ro.v_s - n.v_s, n.a_s),
        _ => (LEAD_GAP_CAP_M, 0.0, 0.0),
    };
    out.copy_from_slice(&[gap, closing, accel, left, right]);
}

#[cfg(test)]
#[path = "intent_tests.rs"]
mod tests;
