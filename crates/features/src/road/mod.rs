//! The road frame: a reference line estimated from the log itself and the Frenet coordinates
//! (s along it, d across it, to the left) that features, the proximity precondition, the fault
//! rules, `query`'s lanes and `report`'s pictures all use, so nothing depends on the world x
//! axis or on a chord.
//!
//! # How the reference line is estimated
//! From the path of the vehicle acting as the ego ([`RoadFrame::from_track`]), sampled every
//! ≥ 0.1 s, positions taken relative to a local origin (its first sample) so that map
//! coordinates of 10⁷ m lose no precision:
//! 1. heading ψ (direction of travel; the yaw when slower than 1 m/s), unwrapped;
//! 2. curvature κ over a ±0.5 s baseline, then a **running median over ±5 s**: a lane change is
//!    a +κ/−κ doublet whose lobes are shorter than half the window, so the median keeps the
//!    road's curvature (and its steps from straight to curve) and drops the manoeuvre;
//! 3. ψ_ref = ∫κ ds, corrected by the ±30 s median of ψ − ψ_ref (no drift on long logs; the
//!    median, unlike a mean, is not tilted by the ego's own lane change);
//! 4. positions integrated from ψ_ref, shifted across by the ±30 s mean of the ego's offset d
//!    (the line stays on the ego's lane; after an ego lane change it follows within ≈ 30 s);
//! 5. points closer than 0.5 m merged (a stopped ego); a path shorter than that becomes a
//!    straight line along the ego's yaw. Arcs of the end heading and curvature extend the line
//!    150 m beyond both ends (vehicles ahead of the ego when the log ends still see the curve);
//!    beyond those it continues straight.
//!
//! Projection ([`RoadFrame::project`]) starts from a segment hint (the last one, or the one at
//! a time, [`RoadFrame::seg_at_time`]), jumps by arc length with a galloping search outwards
//! from the hint (never a binary search over the whole line, whose top levels miss the cache)
//! and walks at most a few segments: O(1) per point in the scan's sliding windows. Tangents and curvature are interpolated
//! between vertices, so lateral speeds have no steps at segment joints.
//!
//! Lane width: configured, or estimated from how other traffic is spread across d
//! ([`estimate_lane_width`]).

mod build;
pub mod headway;
mod lanes;
mod search;

pub use build::CONTEXT_S;
pub use lanes::{estimate_lane_width, lane_width_from_tracks, LaneWidthSource};

use mlcp_frame::{ActorTrack, Sample};

/// Lane width used when none is configured and none can be estimated (m).
pub const DEFAULT_LANE_WIDTH: f64 = 3.5;

/// A reference line with its Frenet frame (see the module docs).
#[derive(Clone, Debug)]
pub struct RoadFrame {
    /// Local origin (world m); all points are stored relative to it.
    ox: f64,
    oy: f64,
    px: Vec<f64>,
    py: Vec<f64>,
    /// Unit tangent at each vertex (the mean of the adjacent segments).
    tx: Vec<f64>,
    ty: Vec<f64>,
    /// Signed curvature at each vertex (1/m, > 0 turning left).
    kappa: Vec<f64>,
    /// Arc length at each vertex (m).
    s: Vec<f64>,
    /// Time of the ego sample each vertex came from (s).
    t: Vec<f64>,
    /// Lane width (m).
    pub lane_width: f64,
    /// Where the lane width came from.
    pub lane_width_source: LaneWidthSource,
}

/// A point in road coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frenet {
    /// Along the reference line (m).
    pub s: f64,
    /// Across it, to the left (m).
    pub d: f64,
    /// The segment it was projected on (a hint for the next projection nearby).
    pub seg: usize,
    /// Unit tangent of the road there.
    pub tx: f64,
    pub ty: f64,
    /// Curvature of the road there (1/m).
    pub kappa: f64,
}

/// A vehicle's state in road coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadPose {
    pub s: f64,
    pub d: f64,
    /// Speed along the road (ds/dt) and across it (dd/dt) (m/s).
    pub v_s: f64,
    pub v_d: f64,
    /// Acceleration along the road, and across it without the curve's centripetal part (m/s²).
    pub a_s: f64,
    pub a_d: f64,
    /// cos and sin of the heading relative to the road.
    pub cos_rel: f64,
    pub sin_rel: f64,
    /// Half the box's extent along and across the road (m).
    pub half_s: f64,
    pub half_d: f64,
    pub seg: usize,
}

impl Frenet {
    /// A world vector (x, y) along and across the road here.
    #[inline]
    pub fn rotate(&self, x: f64, y: f64) -> (f64, f64) {
        (x * self.tx + y * self.ty, -x * self.ty + y * self.tx)
    }
}

impl RoadFrame {
    /// The reference line of `track`'s path, with `lane_width` (m).
    pub fn from_track(track: &ActorTrack, lane_width: f64) -> Self {
        build::from_track(track, lane_width)
    }

    /// Sets the lane width: `configured` (m), or with `auto` the estimate from `others`
    /// ([`lane_width_from_tracks`]), or [`DEFAULT_LANE_WIDTH`] when they are too few or do
    /// not cluster on lanes.
    pub fn choose_lane_width(&mut self, configured: f64, auto: bool, others: &[ActorTrack]) {
        (self.lane_width, self.lane_width_source) = if !auto {
            (configured, LaneWidthSource::Configured)
        } else {
            match lane_width_from_tracks(self, others) {
                Some(w) => (w, LaneWidthSource::Estimated),
                None => (DEFAULT_LANE_WIDTH, LaneWidthSource::DefaultTooLittleTraffic),
            }
        };
    }

    /// What the fault evidence says about the lane width (`{"m": …, "source": …}`).
    pub fn lane_width_evidence(&self) -> serde_json::Value {
        serde_json::json!({
            "m": (self.lane_width * 100.0).round() / 100.0,
            "source": self.lane_width_source.as_str(),
        })
    }

    /// A straight line through world (x, y) with heading `yaw`.
    pub fn straight(x: f64, y: f64, yaw: f64, lane_width: f64) -> Self {
        build::straight(x, y, yaw, f64::NAN, lane_width)
    }

    /// Number of vertices (at least 2).
    pub fn len(&self) -> usize {
        self.px.len()
    }

    /// Always false: a road frame has at least two vertices.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Length of the reference line (m).
    pub fn length(&self) -> f64 {
        self.s[self.s.len() - 1]
    }

    /// The segment whose vertices came from the ego samples around time `t`.
    #[inline]
    pub fn seg_at_time(&self, t: f64) -> usize {
        // The first vertex at or after t (the extension before the start shares its time),
        // searched from where t falls if the vertices were evenly spaced in time.
        let n = self.t.len();
        let (t0, t1) = (self.t[0], self.t[n - 1]);
        let guess = if t1 > t0 && t.is_finite() {
            ((t - t0) / (t1 - t0) * (n - 1) as f64).clamp(0.0, (n - 1) as f64) as usize
        } else {
            0
        };
        let i = search::partition_from(&self.t, guess, |ti| ti < t);
        i.saturating_sub(1).min(self.px.len() - 2)
    }

    /// Projects world (x, y) onto the line, starting from segment `hint`.
    #[inline]
    pub fn project(&self, x: f64, y: f64, hint: usize) -> Frenet {
        let (lx, ly) = (x - self.ox, y - self.oy);
        let last = self.px.len() - 2;
        let mut i = hint.min(last);
        let (u, len) = self.along(i, lx, ly);
        if u < 0.0 || u > len {
            let target = self.s[i] + u;
            i = search::partition_from(&self.s, i, |s| s <= target)
                .saturating_sub(1)
                .min(last);
        }
        // The last segment whose start the point is past (u ≥ 0 there, u < 0 on the next):
        // inside a bend two segments reach the point and outside one neither does, and this
        // picks the same one from any hint, so a step's features do not depend on where the
        // search started (the scan's step cache and a lone window agree bit for bit).
        while i < last && self.along(i + 1, lx, ly).0 >= 0.0 {
            i += 1;
        }
        while i > 0 && self.along(i, lx, ly).0 < 0.0 {
            i -= 1;
        }
        self.frenet_on(i, lx, ly)
    }

    /// (projection parameter, length) of local point on segment `i`.
    #[inline]
    fn along(&self, i: usize, lx: f64, ly: f64) -> (f64, f64) {
        let (dx, dy) = (self.px[i + 1] - self.px[i], self.py[i + 1] - self.py[i]);
        let len = self.s[i + 1] - self.s[i];
        (
            (lx - self.px[i]) * dx / len + (ly - self.py[i]) * dy / len,
            len,
        )
    }

    #[inline]
    fn frenet_on(&self, i: usize, lx: f64, ly: f64) -> Frenet {
        let len = self.s[i + 1] - self.s[i];
        let (dx, dy) = (
            (self.px[i + 1] - self.px[i]) / len,
            (self.py[i + 1] - self.py[i]) / len,
        );
        let (rx, ry) = (lx - self.px[i], ly - self.py[i]);
        let u = rx * dx + ry * dy;
        let d = -rx * dy + ry * dx;
        let f = (u / len).clamp(0.0, 1.0);
        let tx = (1.0 - f) * self.tx[i] + f * self.tx[i + 1];
        let ty = (1.0 - f) * self.ty[i] + f * self.ty[i + 1];
        let n = tx.hypot(ty).max(1e-12);
        Frenet {
            s: self.s[i] + u,
            d,
            seg: i,
            tx: tx / n,
            ty: ty / n,
            kappa: (1.0 - f) * self.kappa[i] + f * self.kappa[i + 1],
        }
    }

    /// A vehicle's state in road coordinates, projected from segment `hint`.
    #[inline]
    pub fn pose(&self, s: &Sample, hint: usize) -> RoadPose {
        let f = self.project(s.x, s.y, hint);
        let (v_t, v_d) = f.rotate(s.vx, s.vy);
        // ds/dt: a lane inside the curve covers less ground for the same progress along it.
        let v_s = v_t / (1.0 - f.kappa * f.d).clamp(0.5, 2.0);
        let (a_s, a_n) = f.rotate(s.ax, s.ay);
        let (sy, cy) = s.yaw.sin_cos();
        let (cos_rel, sin_rel) = f.rotate(cy, sy);
        RoadPose {
            s: f.s,
            d: f.d,
            v_s,
            v_d,
            a_s,
            a_d: a_n - f.kappa * v_s * v_s,
            cos_rel,
            sin_rel,
            half_s: 0.5 * (s.length * cos_rel.abs() + s.width * sin_rel.abs()),
            half_d: 0.5 * (s.length * sin_rel.abs() + s.width * cos_rel.abs()),
            seg: f.seg,
        }
    }

    /// World (x, y) of road point (s, d) (for pictures).
    pub fn to_world(&self, s: f64, d: f64) -> (f64, f64) {
        let last = self.px.len() - 2;
        let i = self
            .s
            .partition_point(|&v| v <= s)
            .saturating_sub(1)
            .min(last);
        let len = self.s[i + 1] - self.s[i];
        let (dx, dy) = (
            (self.px[i + 1] - self.px[i]) / len,
            (self.py[i + 1] - self.py[i]) / len,
        );
        let u = s - self.s[i];
        (
            self.ox + self.px[i] + u * dx - d * dy,
            self.oy + self.py[i] + u * dy + d * dx,
        )
    }
}

#[cfg(test)]
mod tests;
