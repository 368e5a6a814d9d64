//! Collision detection from the frames: the first time two actors' oriented boxes overlap,
//! checked on a fine time grid (≤ `step_s`, independent of the log's sample rate) between
//! interpolated states and refined by bisection.

use super::cursor::Cursor;
use mlcp_features::condition::impact::{max_segment_speed, Impact};
use mlcp_frame::geom::Obb;
use mlcp_frame::ActorTrack;

/// Bisection stops when the contact time is known to this precision (s).
const CONTACT_PRECISION_S: f64 = 1e-3;

fn obb(tr: &ActorTrack, t: f64) -> Option<Obb> {
    Some(tr.at(t)?.obb())
}

fn overlap_at(a: &ActorTrack, b: &ActorTrack, t: f64) -> bool {
    match (obb(a, t), obb(b, t)) {
        (Some(x), Some(y)) => x.overlaps(&y),
        _ => false,
    }
}

/// The first time (s) at which the boxes of `a` and `b` touch, or `None`. States are linearly
/// interpolated between samples and checked at most `step_s` apart (plus both ends of the
/// common time range); the first contact is then refined by bisection to 1 ms. Far apart, the
/// check advances conservatively: by the time the gap between the boxes' circumscribed circles
/// needs to close at the two actors' top speeds, so no contact is skipped. Two boxes whose
/// overlap lasts less than `step_s` can be missed: at 0.05 s that takes a closing speed above
/// ~90 m/s for cars.
pub fn first_contact(a: &ActorTrack, b: &ActorTrack, step_s: f64) -> Option<f64> {
    first_contact_from(a, b, step_s, f64::NEG_INFINITY)
}

/// [`first_contact`] at or after `from`.
pub fn first_contact_from(a: &ActorTrack, b: &ActorTrack, step_s: f64, from: f64) -> Option<f64> {
    let (a0, a1) = a.time_range();
    let (b0, b1) = b.time_range();
    let (lo, hi) = (a0.max(b0).max(from), a1.min(b1));
    if hi < lo {
        return None;
    }
    let closing = max_segment_speed(a, lo, hi) + max_segment_speed(b, lo, hi);
    let (mut ca, mut cb) = (Cursor::new(*a), Cursor::new(*b));
    let mut prev = lo;
    let mut t = lo;
    loop {
        let (x, y) = (ca.pose(t)?.obb(), cb.pose(t)?.obb());
        if x.overlaps(&y) {
            return Some(if t == lo { lo } else { refine(a, b, prev, t) });
        }
        if t >= hi {
            return None;
        }
        let (dx, dy) = (x.cx - y.cx, x.cy - y.cy);
        let free = (dx * dx + dy * dy).sqrt() - x.radius() - y.radius();
        let skip = if free > 0.0 && closing > 0.0 {
            free / closing
        } else {
            0.0
        };
        prev = t;
        t = (t + skip.max(step_s)).min(hi);
    }
}

/// The recorded tracks of the `e`-th and `o`-th of `tracks` (the conditioned ones, which keep
/// the recorded rows, ids and order), or `None` when they do not line up.
pub fn recorded_pair<'r, 'a>(
    raw: &'r [ActorTrack<'a>],
    tracks: &[ActorTrack],
    e: usize,
    o: usize,
) -> Option<(&'r ActorTrack<'a>, &'r ActorTrack<'a>)> {
    let of = |i: usize| raw.get(i).filter(|r| r.actor_id == tracks[i].actor_id);
    of(e).zip(of(o))
}

/// At most this many touches per pair are listed before the scan stops looking.
const MAX_CONTACTS: usize = 100;

/// Every touch of `a` and `b` in time order, up to and including the first that is a
/// collision ([`super::contact::assess`]): after a contact or a track artefact the search goes
/// on from the moment the boxes separate; with no further touch, a log that ends with the boxes
/// close and closing adds an `ends_close` touch ([`super::contact::at_log_end`]). `raw`: the two
/// vehicles' recorded tracks, for the smoothing-only test. `impact`: where their recorded boxes
/// first touch ([`Impact`]): a touch found between the last sample before it and the first at
/// it is timed on the pre-impact motion ([`pre_impact_contact`]), and every touch carries the
/// figures of the impact ([`super::contact::ImpactFigures`]).
pub fn contacts(
    a: &ActorTrack,
    b: &ActorTrack,
    raw: Option<(&ActorTrack, &ActorTrack)>,
    impact: Option<&Impact>,
    step_s: f64,
    cfg: &super::contact::ContactConfig,
) -> Vec<(f64, super::contact::ContactFigures)> {
    let mut out = Vec::new();
    let mut from = f64::NEG_INFINITY;
    let mut recorded = impact.filter(|i| i.is_pair(a.actor_id, b.actor_id));
    while out.len() < MAX_CONTACTS {
        let conditioned = first_contact_from(a, b, step_s, from);
        // The recorded impact, timed on the pre-impact motion, stands for a touch of the
        // conditioned boxes at it, and for none at all (the smoother may pull a one-sample
        // overlap apart).
        let at_impact = recorded
            .filter(|i| i.t_first >= from)
            .map(|i| (i, pre_impact_contact(a, b, i).unwrap_or(i.t_first)));
        let (tc, at_impact) = match (conditioned, at_impact) {
            // The smoothed boxes may touch a little before the last sample seen apart: within
            // one sample interval of it, the touch is still this impact's.
            (Some(t), Some((i, ti))) if t >= 2.0 * i.t_before - i.t_first - 1e-9 => {
                (ti.min(t), Some(i))
            }
            (None, Some((i, ti))) => (ti, Some(i)),
            (Some(t), _) => (t, None),
            (None, _) => {
                out.extend(super::contact::at_log_end(a, b, cfg).map(|(t, mut f)| {
                    f.raw_depth_m = raw.map(|(ra, rb)| {
                        super::contact::recorded_depth(ra, rb, t - cfg.raw_margin_s, t)
                    });
                    f.impact = Some(super::contact::impact_figures(a, b, t, None));
                    (t, f)
                }));
                break;
            }
        };
        let mut figs = super::contact::assess(a, b, tc, raw, cfg);
        // An impact between two samples is measured from the recorded motion (a touch on the
        // pre-impact motion and an exchange of momentum), not from overlapping recorded boxes:
        // that the recording shows none is what it is, not a sign of smoothing.
        if at_impact.is_some_and(|i| i.between_samples)
            && figs.artefact == Some(super::contact::Artefact::SmoothingOnly)
        {
            figs.artefact = None;
        }
        // The recorded impact is this touch's when it falls inside its overlap.
        if at_impact.is_some()
            || recorded.is_some_and(|i| i.t_first <= tc + figs.overlap_s + step_s)
        {
            recorded = None;
        }
        figs.impact = Some(super::contact::impact_figures(a, b, tc, at_impact));
        out.push((tc, figs));
        if figs.is_collision() {
            break;
        }
        from = tc + figs.overlap_s + step_s;
    }
    out
}

/// The pre-impact motion of `tr` carried on past its last sample before `impact`: the
/// parabola through its last three (smoothed) positions before it, the heading carried on at
/// the last two samples' rate (with two samples: a straight line; with one: its velocity).
/// Positions, not the log's velocities, so a log whose velocities are those of another
/// reference point than the box centre (a front bumper while the vehicle turns) times the
/// touch as its boxes show it.
struct PreImpact {
    t: [f64; 3],
    x: [f64; 3],
    y: [f64; 3],
    n: usize,
    yaw: f64,
    yaw_rate: f64,
    length: f64,
    width: f64,
    vx: f64,
    vy: f64,
}

impl PreImpact {
    fn new(tr: &ActorTrack, impact: &Impact) -> Option<PreImpact> {
        let k = impact.split_index(tr.t)?;
        let n = k.min(3);
        let first = k - n;
        let mut p = PreImpact {
            t: [0.0; 3],
            x: [0.0; 3],
            y: [0.0; 3],
            n,
            yaw: tr.yaw[k - 1],
            yaw_rate: 0.0,
            length: tr.length[k - 1],
            width: tr.width[k - 1],
            vx: tr.vx[k - 1],
            vy: tr.vy[k - 1],
        };
        for j in 0..n {
            p.t[j] = tr.t[first + j];
            p.x[j] = tr.x[first + j];
            p.y[j] = tr.y[first + j];
        }
        if k >= 2 {
            let dt = tr.t[k - 1] - tr.t[k - 2];
            if dt > 0.0 {
                p.yaw_rate = mlcp_frame::wrap_angle(tr.yaw[k - 1] - tr.yaw[k - 2]) / dt;
            }
        }
        Some(p)
    }

    fn last_t(&self) -> f64 {
        self.t[self.n - 1]
    }

    /// Lagrange interpolation through the kept samples, evaluated at `t`.
    fn position(&self, t: f64) -> (f64, f64) {
        let n = self.n;
        if n == 1 {
            let dt = t - self.t[0];
            return (self.x[0] + self.vx * dt, self.y[0] + self.vy * dt);
        }
        let (mut x, mut y) = (0.0, 0.0);
        for i in 0..n {
            let mut w = 1.0;
            for j in (0..n).filter(|&j| j != i) {
                w *= (t - self.t[j]) / (self.t[i] - self.t[j]);
            }
            x += w * self.x[i];
            y += w * self.y[i];
        }
        (x, y)
    }

    fn obb(&self, t: f64) -> Obb {
        let (x, y) = self.position(t);
        let yaw = self.yaw + self.yaw_rate * (t - self.last_t());
        Obb::new(x, y, yaw, self.length, self.width)
    }
}

/// When the boxes touch if both vehicles carry on their motion before the recorded impact
/// ([`PreImpact`], each smoothed from pre-impact samples only): checked on a grid of at most
/// 2 ms from the later of the two samples to the impact's first overlapping sample, then
/// refined by bisection. `None` when they would not touch by then: that motion does not explain
/// the recorded overlap, and the interpolated contact stands.
pub fn pre_impact_contact(a: &ActorTrack, b: &ActorTrack, impact: &Impact) -> Option<f64> {
    let pa = PreImpact::new(a, impact)?;
    let pb = PreImpact::new(b, impact)?;
    let touch = |t: f64| pa.obb(t).overlaps(&pb.obb(t));
    let (lo, hi) = (pa.last_t().max(pb.last_t()), impact.t_first);
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        return None;
    }
    if touch(lo) {
        return Some(lo);
    }
    let n = ((hi - lo) / 0.002).ceil().clamp(1.0, 10_000.0) as usize;
    let mut prev = lo;
    for k in 1..=n {
        let t = lo + (hi - lo) * k as f64 / n as f64;
        if touch(t) {
            let (mut l, mut h) = (prev, t);
            while h - l > CONTACT_PRECISION_S / 10.0 {
                let m = 0.5 * (l + h);
                if touch(m) {
                    h = m;
                } else {
                    l = m;
                }
            }
            return Some(h);
        }
        prev = t;
    }
    None
}

/// Bisection between a free time `lo` and a contact time `hi`.
fn refine(a: &ActorTrack, b: &ActorTrack, mut lo: f64, mut hi: f64) -> f64 {
    while hi - lo > CONTACT_PRECISION_S {
        let mid = 0.5 * (lo + hi);
        if overlap_at(a, b, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    fn contact_at_rate(dt: f64) -> Option<f64> {
        // Ego closes at 5 m/s on a stopped-ish leader 20 m ahead: gap 15.5 m -> contact at 3.1 s.
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 20.0, 0.0, 20.0),
            ],
            dt,
            8.0,
        );
        first_contact(&f.track(0).unwrap(), &f.track(1).unwrap(), 0.05)
    }

    #[test]
    fn contact_time_is_independent_of_the_sample_rate() {
        for dt in [0.01, 0.05, 0.1, 0.5, 1.0] {
            let t = contact_at_rate(dt).unwrap();
            assert!((t - 3.1).abs() < 2e-3, "dt {dt}: {t}");
        }
    }

    #[test]
    fn passing_in_the_next_lane_is_no_contact() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 30.0),
                Script::new(1, 20.0, 3.5, 20.0),
            ],
            0.1,
            8.0,
        );
        assert_eq!(
            first_contact(&f.track(0).unwrap(), &f.track(1).unwrap(), 0.05),
            None
        );
    }

    #[test]
    fn brief_crossing_between_samples_is_found() {
        // At 1 Hz the other crosses the ego's path between two samples (a side impact that
        // sampled states alone would miss: at t=2 it is 6 m right, at t=3 6 m left).
        let mut a = Script::new(0, 0.0, 0.0, 0.0);
        a.v0 = 0.0;
        let mut b = Script::new(1, 0.0, -30.0, 0.0);
        b.lane_change = Some((0.0, 5.0, 60.0));
        let f = frame(&[a, b], 1.0, 5.0);
        let t = first_contact(&f.track(0).unwrap(), &f.track(1).unwrap(), 0.05).unwrap();
        assert!(t > 2.0 && t < 3.0, "{t}");
    }

    #[test]
    fn disjoint_time_ranges_never_touch() {
        let mut b = mlcp_frame::FrameBuilder::new().trusted();
        for (id, t0) in [(0u64, 0.0), (1, 5.0)] {
            for k in 0..20 {
                let mut s = Script::new(id, 0.0, 0.0, 0.0).sample(0.0);
                s.t = t0 + k as f64 * 0.1;
                b.push_sample(s);
            }
        }
        let f = b.finish().unwrap().0;
        assert_eq!(
            first_contact(&f.track(0).unwrap(), &f.track(1).unwrap(), 0.05),
            None
        );
    }
}
