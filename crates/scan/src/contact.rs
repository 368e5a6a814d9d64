//! A touch in the data is not a crash: the figures of a first contact (penetration depth,
//! overlap duration, each vehicle's change in speed and yaw rate around it) and the decision
//! between a `collision` and a `contact` (a shallow, brief overlap with no dynamic signature,
//! e.g. two recorded boxes that overlap by millimetres for one sample while both drive on).
//!
//! A contact needs all of: depth ≤ `max_depth_m`, overlap ≤ `max_overlap_s`, and for both
//! vehicles |Δspeed| ≤ `max_speed_change_mps` and |Δyaw rate| ≤ `max_yaw_rate_change_radps`
//! between the `window_s` before and the `window_s` after the contact (mean over each side).
//! A log (track segment) that ends less than `window_s` after the contact has no "after": it
//! stays a collision, flagged `ends_at_contact`.
//!
//! # Track artefacts
//! Some overlaps are in the data but are no crash; each is reported as an `artefact` event with
//! its reason ([`Artefact`]) and figures, never as a collision:
//! - the boxes touch within `raw_margin_s` of the first moment both tracks exist (a tracker's
//!   boxes that start overlapping: no approach to a contact was ever seen);
//! - the boxes overlap for at least `artefact_overlap_s` with no change in either vehicle's
//!   motion (the contact thresholds on speed and yaw rate) and met closing slower than
//!   `max_speed_change_mps`: vehicles that crash change their motion, boxes that only overlap
//!   drive on (boxes that meet fast and run on through each other, as in a simulator without
//!   impacts, stay a collision);
//! - the conditioned (smoothed) boxes overlap but the recorded ones never do within
//!   `raw_margin_s` of the overlap: the smoother made the touch, the data has none (not for a
//!   touch that ends the log: a recording cut at the impact may stop a few centimetres short
//!   of it in noisy data).
//!
//! # The end of a log
//! A log that ends with the two boxes apart by no more than `end_gap_m` and closing fast enough
//! to touch within `end_horizon_s` is an `ends_close` event with `gap_at_end_m`: the recording
//! stops before it shows a contact, so no collision is reported; unless the recorded boxes
//! touch in its last `raw_margin_s` (a crash recording cut at the impact, the smoother's boxes a
//! few millimetres short of it), which is a collision flagged `ends_at_contact`.

use super::cursor::Cursor;
use mlcp_frame::ActorTrack;
use serde::{Deserialize, Serialize};

/// Thresholds between `contact` and `collision` (`[contact]` in the scan configuration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactConfig {
    /// Deepest overlap a contact may have (m).
    pub max_depth_m: f64,
    /// Longest overlap a contact may have (s).
    pub max_overlap_s: f64,
    /// Largest change in either vehicle's speed (m/s).
    pub max_speed_change_mps: f64,
    /// Largest change in either vehicle's yaw rate (rad/s).
    pub max_yaw_rate_change_radps: f64,
    /// The time before and after the contact the changes are measured over (s).
    pub window_s: f64,
    /// A log ending with the boxes at most this far apart (m)…
    pub end_gap_m: f64,
    /// …and closing so that they would touch within this time (s) is an `ends_close` event.
    pub end_horizon_s: f64,
    /// An overlap this long (s) with no change in either vehicle's motion is a track artefact.
    pub artefact_overlap_s: f64,
    /// A smoothed overlap is a collision only when the recorded boxes overlap within this time
    /// (s) of it; a touch this soon after both tracks begin is a track artefact.
    pub raw_margin_s: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        ContactConfig {
            max_depth_m: 0.1,
            max_overlap_s: 0.3,
            max_speed_change_mps: 1.0,
            max_yaw_rate_change_radps: 0.1,
            window_s: 0.5,
            end_gap_m: 0.3,
            end_horizon_s: 0.25,
            artefact_overlap_s: 1.0,
            raw_margin_s: 0.2,
        }
    }
}

impl ContactConfig {
    /// The first setting that is not positive and finite.
    pub fn invalid(&self) -> Option<(&'static str, f64)> {
        [
            ("contact.max_depth_m", self.max_depth_m),
            ("contact.max_overlap_s", self.max_overlap_s),
            ("contact.max_speed_change_mps", self.max_speed_change_mps),
            (
                "contact.max_yaw_rate_change_radps",
                self.max_yaw_rate_change_radps,
            ),
            ("contact.window_s", self.window_s),
            ("contact.end_gap_m", self.end_gap_m),
            ("contact.end_horizon_s", self.end_horizon_s),
            ("contact.artefact_overlap_s", self.artefact_overlap_s),
            ("contact.raw_margin_s", self.raw_margin_s),
        ]
        .into_iter()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }
}

/// Why an overlap in the data is no crash (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Artefact {
    /// The boxes overlap at the first moment both tracks exist.
    OverlapAtFirstSample,
    /// The boxes overlap for seconds with no change in either vehicle's motion.
    OverlapWithoutMotionChange,
    /// The smoothed boxes overlap, the recorded ones never do.
    SmoothingOnly,
}

impl Artefact {
    pub fn as_str(self) -> &'static str {
        match self {
            Artefact::OverlapAtFirstSample => "overlap_at_first_sample",
            Artefact::OverlapWithoutMotionChange => "overlap_without_motion_change",
            Artefact::SmoothingOnly => "smoothing_only",
        }
    }
}

/// What a touch is, as [`ContactFigures::touch`] decides it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Touch {
    Collision,
    Contact,
    Artefact(Artefact),
    /// The log ends with the boxes close and closing, not touching.
    EndsClose,
}

/// What a first contact looked like.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ContactFigures {
    /// Deepest overlap of the boxes while they overlap (m; the smallest SAT penetration).
    pub penetration_m: f64,
    /// How long the boxes overlap from the first contact (s; to the end of the data when they
    /// never separate).
    pub overlap_s: f64,
    /// Speed after − speed before (m/s), the ego's and the other's; `None` without an "after".
    pub ego_speed_change_mps: Option<f64>,
    pub other_speed_change_mps: Option<f64>,
    /// Yaw rate after − yaw rate before (rad/s).
    pub ego_yaw_rate_change_radps: Option<f64>,
    pub other_yaw_rate_change_radps: Option<f64>,
    /// The data ends less than `window_s` after the contact.
    pub ends_at_contact: bool,
    /// The decision: `true` for a contact, `false` for a collision.
    pub is_contact: bool,
    /// For a log that ends just before the boxes touch: the gap left at the end (m).
    pub gap_at_end_m: Option<f64>,
    /// Why the overlap is a track artefact, when it is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub artefact: Option<Artefact>,
    /// The deepest overlap of the recorded (unconditioned) boxes within `raw_margin_s` of the
    /// smoothed overlap (m; negative: the smallest gap, they never touch), when the recorded
    /// tracks were given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub raw_depth_m: Option<f64>,
    /// Both vehicles' motion at the touch ([`impact_figures`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub impact: Option<ImpactFigures>,
}

/// The two vehicles' motion at a touch, the ego's first. At a recorded impact (the tracks split
/// there, [`mlcp_features::condition::impact`]) "before" is each vehicle's last sample before
/// it, smoothed from pre-impact samples only, and "after" its first sample at it, smoothed
/// from post-impact samples only; elsewhere both are the conditioned state interpolated at the
/// touch and there is no change across it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImpactFigures {
    /// Speed (m/s) and heading (rad, world frame) just before the touch.
    pub ego_speed_mps: f64,
    pub other_speed_mps: f64,
    pub ego_heading_rad: f64,
    pub other_heading_rad: f64,
    /// How fast the boxes' centres approached each other just before the touch (m/s).
    pub closing_speed_mps: f64,
    /// The magnitude of the relative velocity just before the touch (m/s).
    pub relative_speed_mps: f64,
    /// The largest |velocity − velocity before| of each vehicle over its post-impact samples
    /// within 0.25 s of the touch (m/s; delta-v, over the event data recorders' 250 ms of
    /// 49 CFR 563); `None` without a recorded impact or without two samples after it.
    pub ego_delta_v_mps: Option<f64>,
    pub other_delta_v_mps: Option<f64>,
    /// Whether "before" and "after" come from a recorded impact.
    pub recorded_impact: bool,
    /// Whether that impact lies between two samples: no sample shows the boxes overlapping,
    /// the touch and the exchange of momentum are measured across the interval
    /// ([`mlcp_features::condition::impact::Impact::between_samples`]).
    pub between_samples: bool,
}

/// How long after a touch its delta-v is measured (s).
const DELTA_V_WINDOW_S: f64 = 0.25;

/// The figures of the touch of `a` (ego) and `b` at `tc` ([`ImpactFigures`]); `impact`: the
/// recorded impact it belongs to, if any.
pub fn impact_figures(
    a: &ActorTrack,
    b: &ActorTrack,
    tc: f64,
    impact: Option<&mlcp_features::condition::impact::Impact>,
) -> ImpactFigures {
    use mlcp_frame::Sample;
    // (last sample before the impact, the largest velocity change over the post-impact
    // samples within `DELTA_V_WINDOW_S` of the touch, when there are at least two of them).
    let split = |tr: &ActorTrack| -> Option<(Sample, Option<f64>)> {
        let i = impact?;
        let k = i.split_index(tr.t)?;
        let p = tr.sample(k - 1);
        let post = (k..tr.len()).take_while(|&j| tr.t[j] <= tc + DELTA_V_WINDOW_S);
        let dv = (k + 1 < tr.len()).then(|| {
            post.map(|j| (tr.vx[j] - p.vx).hypot(tr.vy[j] - p.vy))
                .fold(0.0, f64::max)
        });
        Some((p, dv))
    };
    let (sa, sb) = (split(a), split(b));
    let recorded = sa.is_some() && sb.is_some();
    let before = |tr: &ActorTrack, s: Option<(Sample, Option<f64>)>| match s {
        Some((p, _)) if recorded => Some(p),
        _ => tr.at(tc),
    };
    let (Some(pa), Some(pb)) = (before(a, sa), before(b, sb)) else {
        return ImpactFigures {
            ego_speed_mps: f64::NAN,
            other_speed_mps: f64::NAN,
            ego_heading_rad: f64::NAN,
            other_heading_rad: f64::NAN,
            closing_speed_mps: f64::NAN,
            relative_speed_mps: f64::NAN,
            ego_delta_v_mps: None,
            other_delta_v_mps: None,
            recorded_impact: false,
            between_samples: false,
        };
    };
    // Centres at the touch, each moved on from its "before" state at its velocity.
    let at = |p: &Sample| (p.x + p.vx * (tc - p.t), p.y + p.vy * (tc - p.t));
    let ((xa, ya), (xb, yb)) = (at(&pa), at(&pb));
    let (dx, dy) = (xb - xa, yb - ya);
    let (dvx, dvy) = (pb.vx - pa.vx, pb.vy - pa.vy);
    let d = dx.hypot(dy);
    let closing = if d > 1e-9 {
        (-(dx * dvx + dy * dvy) / d).max(0.0)
    } else {
        dvx.hypot(dvy)
    };
    let delta = |s: Option<(Sample, Option<f64>)>| s.filter(|_| recorded)?.1;
    ImpactFigures {
        ego_speed_mps: pa.vx.hypot(pa.vy),
        other_speed_mps: pb.vx.hypot(pb.vy),
        ego_heading_rad: pa.yaw,
        other_heading_rad: pb.yaw,
        closing_speed_mps: closing,
        relative_speed_mps: dvx.hypot(dvy),
        ego_delta_v_mps: delta(sa),
        other_delta_v_mps: delta(sb),
        recorded_impact: recorded,
        between_samples: recorded && impact.is_some_and(|i| i.between_samples),
    }
}

impl ContactFigures {
    /// The decision.
    pub fn touch(&self) -> Touch {
        if let Some(a) = self.artefact {
            Touch::Artefact(a)
        } else if self.gap_at_end_m.is_some() && !self.raw_depth_m.is_some_and(|d| d > 0.0) {
            Touch::EndsClose
        } else if self.is_contact {
            Touch::Contact
        } else {
            Touch::Collision
        }
    }

    /// A collision: a touch that is neither a contact, an artefact nor a log's close end.
    pub fn is_collision(&self) -> bool {
        self.touch() == Touch::Collision
    }
}

/// Sampling step of the overlap and the before/after means (s).
const STEP_S: f64 = 0.01;

/// The figures of the contact at `tc` between `a` (ego) and `b`, and the decision. `raw`: the
/// same two vehicles' recorded (unconditioned) tracks, for the smoothing-only test.
pub fn assess(
    a: &ActorTrack,
    b: &ActorTrack,
    tc: f64,
    raw: Option<(&ActorTrack, &ActorTrack)>,
    cfg: &ContactConfig,
) -> ContactFigures {
    let start = a.time_range().0.max(b.time_range().0);
    let end = a.time_range().1.min(b.time_range().1);
    let (depth, overlap) = overlap_extent(a, b, tc, end);
    let ends = end - tc < cfg.window_s;
    let change = |tr: &ActorTrack| (!ends).then(|| dynamics_change(tr, tc, cfg.window_s));
    let (ca, cb) = (change(a), change(b));
    let calm = |c: Option<(f64, f64)>| {
        c.is_some_and(|(dv, dw)| {
            dv.abs() <= cfg.max_speed_change_mps && dw.abs() <= cfg.max_yaw_rate_change_radps
        })
    };
    let is_contact =
        !ends && depth <= cfg.max_depth_m && overlap <= cfg.max_overlap_s && calm(ca) && calm(cb);
    let raw_depth_m = raw.map(|(ra, rb)| {
        recorded_depth(
            ra,
            rb,
            tc - cfg.raw_margin_s,
            tc + overlap + cfg.raw_margin_s,
        )
    });
    // A touch within `raw_margin_s` of the first moment both tracks exist: no approach was
    // ever seen.
    let artefact = if tc - start <= cfg.raw_margin_s {
        Some(Artefact::OverlapAtFirstSample)
    } else if !ends
        && overlap >= cfg.artefact_overlap_s
        && calm(ca)
        && calm(cb)
        && closing_speed(a, b, tc) < cfg.max_speed_change_mps
    {
        Some(Artefact::OverlapWithoutMotionChange)
    } else if !is_contact && !ends && raw_depth_m.is_some_and(|d| d <= 0.0) {
        Some(Artefact::SmoothingOnly)
    } else {
        None
    };
    ContactFigures {
        penetration_m: depth,
        overlap_s: overlap,
        ego_speed_change_mps: ca.map(|c| c.0),
        other_speed_change_mps: cb.map(|c| c.0),
        ego_yaw_rate_change_radps: ca.map(|c| c.1),
        other_yaw_rate_change_radps: cb.map(|c| c.1),
        ends_at_contact: ends,
        is_contact,
        gap_at_end_m: None,
        artefact,
        raw_depth_m,
        impact: None,
    }
}

/// How fast (m/s) the two centres approach each other at `t` (0 when they do not).
fn closing_speed(a: &ActorTrack, b: &ActorTrack, t: f64) -> f64 {
    let (Some(sa), Some(sb)) = (a.at(t), b.at(t)) else {
        return 0.0;
    };
    let (dx, dy) = (sb.x - sa.x, sb.y - sa.y);
    let d = dx.hypot(dy);
    if d <= 1e-9 {
        return 0.0;
    }
    (-(dx * (sb.vx - sa.vx) + dy * (sb.vy - sa.vy)) / d).max(0.0)
}

/// The deepest overlap (m; negative: the smallest gap) of the recorded boxes of `a` and `b`
/// over `[from, to]`, at every recorded sample of either track there and every `STEP_S` in
/// between (linear interpolation); `-inf` when the tracks share no time there.
pub fn recorded_depth(a: &ActorTrack, b: &ActorTrack, from: f64, to: f64) -> f64 {
    let lo = from.max(a.time_range().0).max(b.time_range().0);
    let hi = to.min(a.time_range().1).min(b.time_range().1);
    let mut deepest = f64::NEG_INFINITY;
    if hi < lo {
        return deepest;
    }
    let (mut ca, mut cb) = (Cursor::new(*a), Cursor::new(*b));
    let n = ((hi - lo) / STEP_S).ceil().max(0.0) as usize;
    let times = (0..=n)
        .map(|k| (lo + k as f64 * STEP_S).min(hi))
        .chain(a.t.iter().chain(b.t.iter()).copied());
    let mut sorted: Vec<f64> = times.filter(|t| (lo..=hi).contains(t)).collect();
    sorted.sort_by(f64::total_cmp);
    for t in sorted {
        if let (Some(x), Some(y)) = (ca.pose(t), cb.pose(t)) {
            deepest = deepest.max(-x.obb().separation(&y.obb()));
        }
    }
    deepest
}

/// The collision at the end of the data when the boxes end up to `end_gap_m` apart and
/// closing to touch within `end_horizon_s` (see the module docs): (log end, figures).
pub fn at_log_end(
    a: &ActorTrack,
    b: &ActorTrack,
    cfg: &ContactConfig,
) -> Option<(f64, ContactFigures)> {
    let end = a.time_range().1.min(b.time_range().1);
    let (sa, sb) = (a.at(end)?, b.at(end)?);
    let oa = mlcp_frame::geom::Obb::new(sa.x, sa.y, sa.yaw, sa.length, sa.width);
    let ob = mlcp_frame::geom::Obb::new(sb.x, sb.y, sb.yaw, sb.length, sb.width);
    let gap = oa.separation(&ob);
    if !(gap > 0.0 && gap <= cfg.end_gap_m) {
        return None;
    }
    let (dx, dy) = (sb.x - sa.x, sb.y - sa.y);
    let d = dx.hypot(dy);
    let closing = if d > 0.0 {
        -(dx * (sb.vx - sa.vx) + dy * (sb.vy - sa.vy)) / d
    } else {
        0.0
    };
    if !(closing > 0.0 && gap / closing <= cfg.end_horizon_s) {
        return None;
    }
    Some((
        end,
        ContactFigures {
            penetration_m: 0.0,
            overlap_s: 0.0,
            ego_speed_change_mps: None,
            other_speed_change_mps: None,
            ego_yaw_rate_change_radps: None,
            other_yaw_rate_change_radps: None,
            ends_at_contact: true,
            is_contact: false,
            gap_at_end_m: Some(gap),
            artefact: None,
            raw_depth_m: None,
            impact: None,
        },
    ))
}

/// Deepest penetration and duration of the overlap that starts at `tc`.
fn overlap_extent(a: &ActorTrack, b: &ActorTrack, tc: f64, end: f64) -> (f64, f64) {
    let (mut ca, mut cb) = (Cursor::new(*a), Cursor::new(*b));
    let mut depth: f64 = 0.0;
    let mut t = tc;
    let mut last = tc;
    while t <= end {
        let (Some(x), Some(y)) = (ca.pose(t), cb.pose(t)) else {
            break;
        };
        let sep = x.obb().separation(&y.obb());
        if sep > 0.0 {
            break;
        }
        depth = depth.max(-sep);
        last = t;
        t += STEP_S;
    }
    (depth, last - tc)
}

/// (speed after − speed before, yaw rate after − yaw rate before) around `tc`: means over
/// `[tc − w, tc)` and `(tc, tc + w]`, yaw rate from the heading change over each half.
fn dynamics_change(tr: &ActorTrack, tc: f64, w: f64) -> (f64, f64) {
    let (t0, t1) = tr.time_range();
    let side = |from: f64, to: f64| {
        let (from, to) = (from.max(t0), to.min(t1));
        let n = (((to - from) / STEP_S).round() as usize).max(1);
        let mut speed = 0.0;
        for k in 0..=n {
            let s = tr.at(from + (to - from) * k as f64 / n as f64);
            speed += s.map_or(0.0, |s| s.vx.hypot(s.vy));
        }
        let yaw = |t: f64| tr.at(t).map_or(0.0, |s| s.yaw);
        let dyaw = mlcp_frame::wrap_angle(yaw(to) - yaw(from));
        let rate = if to > from { dyaw / (to - from) } else { 0.0 };
        (speed / (n + 1) as f64, rate)
    };
    let before = side(tc - w, tc);
    let after = side(tc, tc + w);
    (after.0 - before.0, after.1 - before.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn a_long_shallow_overlap_is_no_brief_touch() {
        // The other is 1.79 m to the left of a 1.8 m wide ego: 10 mm of overlap all along,
        // shallow enough for the depth test but far too long for the duration test.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 10.0),
                Script::new(1, 0.0, 1.79, 10.0),
            ],
            0.1,
            4.0,
        );
        let (a, b) = (f.track(0).unwrap(), f.track(1).unwrap());
        let c = assess(&a, &b, 0.0, None, &ContactConfig::default());
        assert!((c.penetration_m - 0.01).abs() < 1e-6, "{c:?}");
        assert!(!c.is_contact, "a 4 s overlap is no brief touch: {c:?}");
    }

    #[test]
    fn a_crash_that_ends_the_log_is_a_collision() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 20.0),
                Script::new(1, 10.0, 0.0, 10.0),
            ],
            0.05,
            0.61,
        );
        let (a, b) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = super::super::collision::first_contact(&a, &b, 0.05).unwrap();
        let c = assess(&a, &b, tc, None, &ContactConfig::default());
        assert!(c.ends_at_contact && !c.is_contact, "{c:?}");
        assert_eq!(c.ego_speed_change_mps, None);
    }

    #[test]
    fn a_brief_touch_is_a_contact_and_a_hard_one_is_not() {
        // The other drifts 9 mm into the ego's side for about 0.1 s and back (a Gaussian
        // bump), both at 10 m/s throughout.
        let bump = |depth: f64| {
            let mut b = mlcp_frame::FrameBuilder::new();
            for k in 0..80 {
                let t = k as f64 * 0.05;
                let y = 1.85 - (0.05 + depth) * (-((t - 2.0) / 0.12).powi(2)).exp();
                for (id, y) in [(0u64, 0.0), (1, y)] {
                    let mut s = Script::new(id, 0.0, y, 10.0).sample(t);
                    s.y = y;
                    b.push_sample(s);
                }
            }
            b.finish().unwrap().0
        };
        let f = bump(0.009);
        let (a, b) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = super::super::collision::first_contact(&a, &b, 0.05).unwrap();
        let c = assess(&a, &b, tc, None, &ContactConfig::default());
        assert!((c.penetration_m - 0.009).abs() < 1e-3, "{c:?}");
        assert!(c.overlap_s > 0.0 && c.overlap_s < 0.15, "{c:?}");
        assert!(c.is_contact && !c.ends_at_contact, "{c:?}");
        assert!(c.ego_speed_change_mps.unwrap().abs() < 0.05, "{c:?}");
        // 30 cm deep is a crash even without a change in speed.
        let f = bump(0.3);
        let (a, b) = (f.track(0).unwrap(), f.track(1).unwrap());
        let tc = super::super::collision::first_contact(&a, &b, 0.05).unwrap();
        assert!(!assess(&a, &b, tc, None, &ContactConfig::default()).is_contact);
    }

    #[test]
    fn a_log_cut_just_before_the_impact_ends_in_a_collision() {
        // Closing at 10 m/s, the log ends with 0.1 m left (0.01 s before contact).
        let run = |t_end: f64, v: f64| {
            let f = frame(
                &[
                    Script::new(0, 0.0, 0.0, 10.0 + v),
                    Script::new(1, 10.0, 0.0, 10.0),
                ],
                0.01,
                t_end,
            );
            let (a, b) = (f.track(0).unwrap(), f.track(1).unwrap());
            at_log_end(&a, &b, &ContactConfig::default())
        };
        let (t, c) = run(0.54, 10.0).expect("a collision at the end");
        assert!((t - 0.54).abs() < 1e-9 && c.ends_at_contact && !c.is_contact);
        assert!((c.gap_at_end_m.unwrap() - 0.1).abs() < 1e-6, "{c:?}");
        // Too far, or not closing: nothing.
        assert!(run(0.4, 10.0).is_none());
        assert!(run(0.54, 0.0).is_none());
    }

    #[test]
    fn a_smoothed_overlap_the_recorded_boxes_never_show_is_no_collision() {
        // Conditioned: the ego runs into a stopped car (a crash by every other test). Recorded:
        // the stopped car 20 m further on, never reached.
        let run = |gap: f64| {
            frame(
                &[
                    Script::new(0, 0.0, 0.0, 10.0).brake(0.9, 8.0),
                    Script::new(1, 9.0 + gap, 0.0, 0.0),
                ],
                0.05,
                3.0,
            )
        };
        let (smoothed, recorded) = (run(0.0), run(20.0));
        let (a, b) = (smoothed.track(0).unwrap(), smoothed.track(1).unwrap());
        let (ra, rb) = (recorded.track(0).unwrap(), recorded.track(1).unwrap());
        let tc = super::super::collision::first_contact(&a, &b, 0.05).expect("a touch");
        let cfg = ContactConfig::default();
        let alone = assess(&a, &b, tc, None, &cfg);
        assert!(alone.is_collision(), "{alone:?}");
        let checked = assess(&a, &b, tc, Some((&ra, &rb)), &cfg);
        assert_eq!(
            checked.touch(),
            Touch::Artefact(Artefact::SmoothingOnly),
            "{checked:?}"
        );
        assert!(checked.raw_depth_m.unwrap() < 0.0, "{checked:?}");
        // Recorded boxes that touch too: a collision, with the recorded depth.
        let same = assess(&a, &b, tc, Some((&a, &b)), &cfg);
        assert!(
            same.is_collision() && same.raw_depth_m.unwrap() > 0.0,
            "{same:?}"
        );
    }
}
