//! The proximity precondition: a window is scored only where the other vehicle is in a box
//! around the ego in road coordinates (ahead, behind, and a number of lanes to either side).
//! Training and scanning both apply it, through this one function.

use crate::road::RoadFrame;
use mlcp_frame::Sample;
use serde::Serialize;

/// The proximity precondition (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Proximity {
    pub ahead_m: f64,
    pub behind_m: f64,
    pub lateral_lanes: f64,
    /// The configured lane width (m), used unless `lane_width_auto`.
    pub lane_width_m: f64,
    /// Estimate the lane width per ego from the other traffic
    /// ([`crate::road::RoadFrame::choose_lane_width`]; fault config `lane_width_m = "auto"`).
    pub lane_width_auto: bool,
}

impl Default for Proximity {
    fn default() -> Self {
        Proximity {
            ahead_m: 60.0,
            behind_m: 30.0,
            lateral_lanes: 1.5,
            lane_width_m: 3.5,
            lane_width_auto: false,
        }
    }
}

/// Whether `other` is in the proximity box `p` of `ego` in `road`.
#[inline]
pub fn in_proximity(road: &RoadFrame, ego: &Sample, other: &Sample, p: &Proximity) -> bool {
    let hint = road.seg_at_time(ego.t);
    near(road, (ego.x, ego.y), (other.x, other.y), [hint, hint], p).0
}

/// The proximity test in road coordinates, projecting from and updating segment `hints`.
#[inline]
pub fn near(
    road: &RoadFrame,
    e: (f64, f64),
    o: (f64, f64),
    hints: [usize; 2],
    p: &Proximity,
) -> (bool, [usize; 2]) {
    let fe = road.project(e.0, e.1, hints[0]);
    let fo = road.project(o.0, o.1, hints[1]);
    let (lon, lat) = (fo.s - fe.s, fo.d - fe.d);
    // The road frame's lane width: the configured one, or its estimate from the traffic.
    let close =
        lon >= -p.behind_m && lon <= p.ahead_m && lat.abs() < p.lateral_lanes * road.lane_width;
    (close, [fe.seg, fo.seg])
}
