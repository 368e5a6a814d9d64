//! Lane width from how other traffic is spread across the road: vehicles keep to lane centres,
//! so their lateral offsets d cluster on a lattice of spacing w. The estimate is the w in
//! 2.5..4.5 m whose phase coherence |mean(exp(2πi·d/w))| is highest, if that is clearly so.

use super::RoadFrame;
use mlcp_frame::ActorTrack;

/// Where a road frame's lane width came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneWidthSource {
    /// The configuration's value.
    Configured,
    /// Estimated from the other traffic (`lane_width_m = "auto"`).
    Estimated,
    /// `"auto"`, but too little traffic to estimate it: the default.
    DefaultTooLittleTraffic,
}

impl LaneWidthSource {
    pub fn as_str(self) -> &'static str {
        match self {
            LaneWidthSource::Configured => "configured",
            LaneWidthSource::Estimated => "estimated from the other traffic",
            LaneWidthSource::DefaultTooLittleTraffic => {
                "default: too little traffic to estimate it"
            }
        }
    }
}

/// Lane widths considered (m).
const W_MIN: f64 = 2.5;
const W_MAX: f64 = 4.5;
const W_STEP: f64 = 0.01;
/// Coherence needed to trust the estimate (1 = every vehicle on a lane centre).
const MIN_COHERENCE: f64 = 0.6;
/// Fewest offsets needed.
const MIN_SAMPLES: usize = 20;
/// Offsets farther than this from the reference line are ignored (m).
const MAX_OFFSET: f64 = 20.0;

/// The lane width that best explains offsets `d` (m), or `None` when they do not cluster on
/// lanes (too few, or no width stands out).
pub fn estimate_lane_width(d: &[f64]) -> Option<f64> {
    if d.len() < MIN_SAMPLES {
        return None;
    }
    let coherence = |w: f64| {
        let (mut c, mut s) = (0.0, 0.0);
        for &x in d {
            let (sn, cs) = (std::f64::consts::TAU * x / w).sin_cos();
            c += cs;
            s += sn;
        }
        c.hypot(s) / d.len() as f64
    };
    let n = ((W_MAX - W_MIN) / W_STEP).round() as usize;
    let (mut best_w, mut best) = (f64::NAN, 0.0);
    for k in 0..=n {
        let w = W_MIN + k as f64 * W_STEP;
        let c = coherence(w);
        if c > best {
            (best_w, best) = (w, c);
        }
    }
    // Only the ego's own lane seen: every width fits, none is evidence.
    let spread = d.iter().any(|x| x.abs() > 0.5 * W_MIN);
    (best >= MIN_COHERENCE && spread).then_some(best_w)
}

/// The lane width estimated from `others` (every 1 s of each track) on `road`, if any.
pub fn lane_width_from_tracks(road: &RoadFrame, others: &[ActorTrack]) -> Option<f64> {
    let mut d = Vec::new();
    for tr in others {
        let mut next_t = f64::NEG_INFINITY;
        for i in 0..tr.len() {
            if tr.t[i] < next_t {
                continue;
            }
            next_t = tr.t[i] + 1.0;
            let f = road.project(tr.x[i], tr.y[i], road.seg_at_time(tr.t[i]));
            if f.d.abs() <= MAX_OFFSET {
                d.push(f.d);
            }
        }
    }
    estimate_lane_width(&d)
}
