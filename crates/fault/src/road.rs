//! Two vehicles in road coordinates — the Frenet frame of the ego's path ([`mlcp_features::road`]), so
//! curves and map frames change nothing: each vehicle's position, speed and acceleration along
//! and across the road, and the RSS distances between them.

use super::rss::{safe_lateral_distance, safe_longitudinal_distance};
use super::FaultConfig;
use mlcp_features::road::RoadFrame;
use mlcp_frame::{ActorTrack, Sample};

/// One vehicle's state in road coordinates at one time.
#[derive(Clone, Copy, Debug)]
pub struct RoadState {
    pub id: u64,
    /// Along the road (m).
    pub s: f64,
    /// Across the road, to the left (m).
    pub d: f64,
    pub v_s: f64,
    pub v_d: f64,
    pub a_s: f64,
    /// Half the box's extent along and across the road (m).
    pub half_s: f64,
    pub half_d: f64,
}

/// The pair's RSS quantities at one time.
#[derive(Clone, Copy, Debug)]
pub struct PairState {
    pub t: f64,
    pub a: RoadState,
    pub b: RoadState,
    /// Bumper-to-bumper gap along the road (m, negative when side by side).
    pub gap_long: f64,
    /// Side-to-side gap across the road (m, negative when in the same lane slot).
    pub gap_lat: f64,
    pub d_min_long: f64,
    pub d_min_lat: f64,
    /// Lateral speeds of `a` and `b` towards each other (m/s).
    pub u_a: f64,
    pub u_b: f64,
}

impl PairState {
    pub fn long_unsafe(&self) -> bool {
        self.gap_long <= 0.0 || self.gap_long < self.d_min_long
    }
    pub fn lat_unsafe(&self) -> bool {
        self.gap_lat <= 0.0 || self.gap_lat < self.d_min_lat
    }
    /// RSS's dangerous situation: both distances unsafe.
    pub fn dangerous(&self) -> bool {
        self.long_unsafe() && self.lat_unsafe()
    }
    /// The rear and front vehicle (by position along the road).
    pub fn rear_front(&self) -> (&RoadState, &RoadState) {
        if self.a.s <= self.b.s {
            (&self.a, &self.b)
        } else {
            (&self.b, &self.a)
        }
    }
}

/// A pair of tracks seen in one road frame (the ego's, [`mlcp_features::road::RoadFrame`]).
#[derive(Clone, Copy, Debug)]
pub struct PairView<'a, 'c> {
    pub a: ActorTrack<'a>,
    pub b: ActorTrack<'a>,
    road: &'c RoadFrame,
    cfg: &'c FaultConfig,
}

impl<'a, 'c> PairView<'a, 'c> {
    /// The pair `a` (the ego) and `b` in `road`, the road frame of the ego's path.
    pub fn new(
        a: ActorTrack<'a>,
        b: ActorTrack<'a>,
        road: &'c RoadFrame,
        cfg: &'c FaultConfig,
    ) -> Self {
        PairView { a, b, road, cfg }
    }

    fn road_state(&self, s: &Sample) -> RoadState {
        let p = self.road.pose(s, self.road.seg_at_time(s.t));
        RoadState {
            id: s.actor_id,
            s: p.s,
            d: p.d,
            v_s: p.v_s,
            v_d: p.v_d,
            a_s: p.a_s,
            half_s: p.half_s,
            half_d: p.half_d,
        }
    }

    /// The pair's state at `t`; `None` outside either track.
    pub fn state(&self, t: f64) -> Option<PairState> {
        let a = self.road_state(&self.a.at(t)?);
        let b = self.road_state(&self.b.at(t)?);
        let gap_long = (a.s - b.s).abs() - a.half_s - b.half_s;
        let gap_lat = (a.d - b.d).abs() - a.half_d - b.half_d;
        let side = if b.d >= a.d { 1.0 } else { -1.0 };
        let u_a = a.v_d * side;
        let u_b = -b.v_d * side;
        let (rear, front) = if a.s <= b.s { (&a, &b) } else { (&b, &a) };
        Some(PairState {
            t,
            a,
            b,
            gap_long,
            gap_lat,
            d_min_long: safe_longitudinal_distance(rear.v_s, front.v_s, self.cfg),
            d_min_lat: safe_lateral_distance(u_a, u_b, self.cfg),
            u_a,
            u_b,
        })
    }

    /// The road frame the pair is seen in.
    pub fn road(&self) -> &'c RoadFrame {
        self.road
    }

    /// The common time range of both tracks.
    pub fn overlap(&self) -> Option<(f64, f64)> {
        let (a0, a1) = self.a.time_range();
        let (b0, b1) = self.b.time_range();
        let (lo, hi) = (a0.max(b0), a1.min(b1));
        (hi >= lo).then_some((lo, hi))
    }
}
