//! Two vehicles in road coordinates: the road axis (straight-road assumption), each vehicle's
//! position, speed and acceleration along and across it, and the RSS distances between them.

use super::rss::{safe_lateral_distance, safe_longitudinal_distance};
use super::FaultConfig;
use crate::frame::{ActorTrack, Sample};

/// Speeds below this (m/s) say nothing about the direction of the road.
const MIN_SPEED_FOR_AXIS: f64 = 1.0;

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

/// A pair of tracks seen along one road axis.
#[derive(Clone, Copy, Debug)]
pub struct PairView<'a, 'c> {
    pub a: ActorTrack<'a>,
    pub b: ActorTrack<'a>,
    /// Unit vector along the road.
    ux: f64,
    uy: f64,
    cfg: &'c FaultConfig,
}

impl<'a, 'c> PairView<'a, 'c> {
    /// The road axis is the median direction of travel of both vehicles over `[t0, t1]` (a
    /// straight road is assumed; on curved roads the rules see a chord). The median, unlike the
    /// mean, is not tilted by a lane change as long as most samples keep their lane. Headings
    /// stand in for the velocity of slow vehicles.
    pub fn new(
        a: ActorTrack<'a>,
        b: ActorTrack<'a>,
        t0: f64,
        t1: f64,
        cfg: &'c FaultConfig,
    ) -> Self {
        let mut angles: Vec<f64> = Vec::new();
        for tr in [&a, &b] {
            for i in 0..tr.len() {
                if tr.t[i] < t0 || tr.t[i] > t1 {
                    continue;
                }
                let sp = tr.vx[i].hypot(tr.vy[i]);
                angles.push(if sp > MIN_SPEED_FOR_AXIS {
                    tr.vy[i].atan2(tr.vx[i])
                } else {
                    tr.yaw[i]
                });
            }
        }
        let (cx, cy) = angles
            .iter()
            .fold((0.0, 0.0), |(x, y), a| (x + a.cos(), y + a.sin()));
        let mean = if cx.hypot(cy) > 1e-9 {
            cy.atan2(cx)
        } else {
            0.0
        };
        let mut dev: Vec<f64> = angles.iter().map(|a| wrap_angle(a - mean)).collect();
        dev.sort_by(f64::total_cmp);
        let axis = mean + dev.get(dev.len() / 2).copied().unwrap_or(0.0);
        let (uy, ux) = axis.sin_cos();
        PairView { a, b, ux, uy, cfg }
    }

    fn road(&self, s: &Sample) -> RoadState {
        let (ux, uy) = (self.ux, self.uy);
        let rel = s.yaw - uy.atan2(ux);
        let (sn, cs) = rel.sin_cos();
        RoadState {
            id: s.actor_id,
            s: s.x * ux + s.y * uy,
            d: -s.x * uy + s.y * ux,
            v_s: s.vx * ux + s.vy * uy,
            v_d: -s.vx * uy + s.vy * ux,
            a_s: s.ax * ux + s.ay * uy,
            half_s: 0.5 * (s.length * cs.abs() + s.width * sn.abs()),
            half_d: 0.5 * (s.length * sn.abs() + s.width * cs.abs()),
        }
    }

    /// The pair's state at `t`; `None` outside either track.
    pub fn state(&self, t: f64) -> Option<PairState> {
        let a = self.road(&self.a.at(t)?);
        let b = self.road(&self.b.at(t)?);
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

    /// The unit vector along the road axis (x, y).
    pub fn axis(&self) -> (f64, f64) {
        (self.ux, self.uy)
    }

    /// The common time range of both tracks.
    pub fn overlap(&self) -> Option<(f64, f64)> {
        let (a0, a1) = self.a.time_range();
        let (b0, b1) = self.b.time_range();
        let (lo, hi) = (a0.max(b0), a1.min(b1));
        (hi >= lo).then_some((lo, hi))
    }
}

/// Wraps an angle into (-π, π].
fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}
