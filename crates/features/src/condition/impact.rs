//! Impacts in the recorded data: the first sample at which two vehicles' recorded boxes
//! overlap after being apart, where the recorded velocities show a crash pulse. Conditioning
//! splits both tracks there (as at a gap), so the smoother never carries the crash's abrupt
//! change of motion back into the approach, and a contact that the recording shows for one
//! sample only (a bounce) survives smoothing.
//!
//! The pulse ([`Impact::pulse_mps`]) tells a crash from boxes that only overlap: vehicles that
//! hit change their velocity within a fraction of a second; tracker boxes that drift into each
//! other (recorded traffic's overlapping boxes) drive on unchanged. A log that ends at the
//! overlap has no "after", so no pulse and no split.
//!
//! A bounce can be over between two samples: the recorded boxes are apart at both, yet carried
//! on at their recorded velocities from the first they overlap before the second, and the
//! second shows an exchange of momentum (see [`Impact::between_samples`]). That too is an
//! impact; without the exchange it is not (two cars that close fast and brake leave no such
//! trace on the other vehicle).

use mlcp_frame::geom::Obb;
use mlcp_frame::{ActorTrack, Sample};
use rayon::prelude::*;

/// The first touch of two actors' recorded boxes after they were seen apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// The two actors' ids, the lower first.
    pub a: u64,
    pub b: u64,
    /// The last sample time (of either track) at which the recorded boxes were apart.
    pub t_before: f64,
    /// The first sample time (of either track) at which they overlap; for an impact
    /// [`between_samples`](Self::between_samples), the first sample after the touch.
    pub t_first: f64,
    /// The larger of the two vehicles' change of recorded velocity across it (m/s): the mean
    /// velocity over [`PULSE_WINDOW_S`] after `t_first` + [`PULSE_SKIP_S`] minus the mean over
    /// [`PULSE_WINDOW_S`] up to `t_before`; 0 without samples on both sides.
    pub pulse_mps: f64,
    /// True when no recorded sample shows the boxes overlapping: apart at `t_before` and at
    /// `t_first`, they overlap when carried on at constant velocity from `t_before` before
    /// `t_first`, and across the interval each vehicle's velocity changes by at least the pulse
    /// threshold, away from the other (the one behind pushed back, the other pushed on), the
    /// closing speed along the line between them falling by at least as much.
    pub between_samples: bool,
}

/// The window the velocity is averaged over on each side of an impact (s).
pub const PULSE_WINDOW_S: f64 = 0.3;
/// The crash pulse itself, skipped after the first overlapping sample (s).
pub const PULSE_SKIP_S: f64 = 0.1;

/// `tr`'s mean recorded velocity before `t_before` and after `t_first` (m/s, x and y), over
/// [`PULSE_WINDOW_S`] each side ([`PULSE_SKIP_S`] skipped after `t_first`); `None` without
/// samples on both sides.
fn velocity_across(
    tr: &ActorTrack,
    t_before: f64,
    t_first: f64,
) -> Option<((f64, f64), (f64, f64))> {
    let mean = |lo: f64, hi: f64| {
        let (mut n, mut vx, mut vy) = (0usize, 0.0, 0.0);
        let from = tr.t.partition_point(|&t| t < lo - 1e-9);
        for i in (from..tr.len()).take_while(|&i| tr.t[i] <= hi + 1e-9) {
            n += 1;
            vx += tr.vx[i];
            vy += tr.vy[i];
        }
        (n > 0).then(|| (vx / n as f64, vy / n as f64))
    };
    let before = mean(t_before - PULSE_WINDOW_S, t_before)?;
    let after_from = t_first + PULSE_SKIP_S;
    let after = mean(after_from, after_from + PULSE_WINDOW_S)?;
    Some((before, after))
}

/// The change of `tr`'s mean recorded velocity across `[t_before, t_first]` (m/s), `None`
/// without samples on both sides.
fn velocity_change(tr: &ActorTrack, t_before: f64, t_first: f64) -> Option<f64> {
    let (b, a) = velocity_across(tr, t_before, t_first)?;
    Some((a.0 - b.0).hypot(a.1 - b.1))
}

/// The step of the constant-velocity check between two samples (s).
const BETWEEN_STEP_S: f64 = 0.005;

/// Whether `a` and `b`, apart at the sample states `sa`, `sb` (time `t0`) and `ea`, `eb` (time
/// `t1`), touched in between ([`Impact::between_samples`]); the pulse (the larger velocity
/// change) when so.
fn touch_between(
    a: &ActorTrack,
    b: &ActorTrack,
    [sa, sb, ea, eb]: [&Sample; 4],
    (t0, t1): (f64, f64),
    min_pulse_mps: f64,
) -> Option<f64> {
    let dt = t1 - t0;
    if dt <= 0.0 {
        return None;
    }
    let n = ((dt / BETWEEN_STEP_S).ceil() as usize).clamp(1, 400);
    let box_at = |s: &Sample, tau: f64| {
        Obb::new(s.x + s.vx * tau, s.y + s.vy * tau, s.yaw, s.length, s.width)
    };
    let touched = (1..=n).any(|k| {
        let tau = dt * k as f64 / n as f64;
        box_at(sa, tau).overlaps(&box_at(sb, tau))
    });
    if !touched {
        return None;
    }
    let (ba, aa) = velocity_across(a, t0, t1)?;
    let (bb, ab) = velocity_across(b, t0, t1)?;
    let (dx, dy) = (sb.x - sa.x, sb.y - sa.y);
    let d = dx.hypot(dy);
    if d <= 0.0 {
        return None;
    }
    let (nx, ny) = (dx / d, dy / d);
    let along = |v: (f64, f64)| v.0 * nx + v.1 * ny;
    let (dva, dvb) = ((aa.0 - ba.0, aa.1 - ba.1), (ab.0 - bb.0, ab.1 - bb.1));
    let closing = |va: (f64, f64), vb: (f64, f64)| along(va) - along(vb);
    let before = closing(ba, bb);
    // The exchange is over by `t1`: its sample already moves apart (not a touch still to come
    // that carrying on at constant velocity from `t0` only anticipated).
    let at_t1 = closing((ea.vx, ea.vy), (eb.vx, eb.vy));
    let (pa, pb) = (dva.0.hypot(dva.1), dvb.0.hypot(dvb.1));
    let exchange = pa >= min_pulse_mps
        && pb >= min_pulse_mps
        && along(dva) < 0.0
        && along(dvb) > 0.0
        && before - closing(aa, ab) >= min_pulse_mps
        && before - at_t1 >= min_pulse_mps;
    exchange.then_some(pa.max(pb))
}

impl Impact {
    /// Whether this is the impact of actors `x` and `y` (in either order).
    pub fn is_pair(&self, x: u64, y: u64) -> bool {
        (self.a, self.b) == (x.min(y), x.max(y))
    }

    /// Whether a touch at `t` belongs to this impact: it falls between the last sample with the
    /// boxes apart and the first with them overlapping.
    pub fn spans(&self, t: f64) -> bool {
        t >= self.t_before - 1e-9 && t <= self.t_first + 1e-9
    }

    /// The index at which a track of one of the two actors splits: its first sample at or
    /// after `t_first`, when it has samples on both sides.
    pub fn split_index(&self, t: &[f64]) -> Option<usize> {
        let k = t.partition_point(|&s| s < self.t_first - 1e-9);
        (k > 0 && k < t.len()).then_some(k)
    }
}

/// The largest speed (m/s) of the linearly interpolated motion over the sample segments of `tr`
/// that reach into `[lo, hi]` (all of them for an unbounded range): a bound on how fast a box
/// can close on another there, for skipping ahead in contact searches.
pub fn max_segment_speed(tr: &ActorTrack, lo: f64, hi: f64) -> f64 {
    if tr.is_empty() {
        return 0.0;
    }
    let first = tr.t.partition_point(|&t| t < lo).max(1);
    let last = tr.t.partition_point(|&t| t <= hi).min(tr.len() - 1);
    (first..=last)
        .map(|i| {
            let dt = tr.t[i] - tr.t[i - 1];
            let (dx, dy) = (tr.x[i] - tr.x[i - 1], tr.y[i] - tr.y[i - 1]);
            if dt > 0.0 {
                (dx * dx + dy * dy).sqrt() / dt
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max)
}

/// [`max_segment_speed`] over the whole track.
fn whole_speed(tr: &ActorTrack) -> f64 {
    max_segment_speed(tr, f64::NEG_INFINITY, f64::INFINITY)
}

/// The first impact of `a` and `b` ([`Impact`]): their boxes are checked at every sample time
/// of either track inside their common time range (the other track linearly interpolated),
/// skipping ahead while the boxes' circumscribed circles are farther apart than the two can
/// close at their top speeds until the next check. Boxes that overlap at the first common
/// sample give `None`: no approach was recorded.
/// A touch between two samples counts only with an exchange of momentum of at least
/// `min_pulse_mps` ([`Impact::between_samples`]).
pub fn first_impact(a: &ActorTrack, b: &ActorTrack, min_pulse_mps: f64) -> Option<Impact> {
    first_impact_at_speeds(a, b, whole_speed(a) + whole_speed(b), min_pulse_mps)
}

/// [`first_impact`] with the two tracks' top speeds summed (`closing`, m/s) given.
fn first_impact_at_speeds(
    a: &ActorTrack,
    b: &ActorTrack,
    closing: f64,
    min_pulse_mps: f64,
) -> Option<Impact> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let (a0, a1) = a.time_range();
    let (b0, b1) = b.time_range();
    let (lo, hi) = (a0.max(b0), a1.min(b1));
    if hi < lo {
        return None;
    }
    let (mut i, mut j) = (
        a.t.partition_point(|&t| t < lo),
        b.t.partition_point(|&t| t < lo),
    );
    let mut prev: Option<f64> = None;
    // The states at `prev` when they were looked at (not skipped).
    let mut prev_states: Option<(Sample, Sample)> = None;
    let mut clear_until = f64::NEG_INFINITY;
    let id = (a.actor_id.min(b.actor_id), a.actor_id.max(b.actor_id));
    loop {
        let next = match (a.t.get(i), b.t.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => return None,
        };
        if next > hi {
            return None;
        }
        while a.t.get(i).is_some_and(|&x| x <= next) {
            i += 1;
        }
        while b.t.get(j).is_some_and(|&y| y <= next) {
            j += 1;
        }
        if next < clear_until {
            prev = Some(next);
            prev_states = None;
            continue;
        }
        let (Some(sa), Some(sb)) = (a.at(next), b.at(next)) else {
            return None;
        };
        let (oa, ob) = (sa.obb(), sb.obb());
        if oa.overlaps(&ob) {
            return prev.map(|t_before| {
                let pulse = |tr: &ActorTrack| velocity_change(tr, t_before, next).unwrap_or(0.0);
                Impact {
                    a: id.0,
                    b: id.1,
                    t_before,
                    t_first: next,
                    pulse_mps: pulse(a).max(pulse(b)),
                    between_samples: false,
                }
            });
        }
        let free = (oa.cx - ob.cx).hypot(oa.cy - ob.cy) - oa.radius() - ob.radius();
        // Apart at both samples: a touch in between? After a skipped sample the states at `t0`
        // are looked up only when the boxes are now near enough to have touched since (they
        // part no faster than `closing`).
        let near = |t0: f64| prev_states.is_some() || free <= closing * (next - t0);
        if let Some(t0) = prev.filter(|&t0| near(t0)) {
            let states = prev_states.or_else(|| Some((a.at(t0)?, b.at(t0)?)));
            if let Some((pa, pb)) = states {
                // Carried on at constant velocity, the boxes move by the relative velocity.
                let reach = (pa.vx - pb.vx).hypot(pa.vy - pb.vy) * (next - t0);
                let (qa, qb) = (pa.obb(), pb.obb());
                // The circles first, then (side by side they overlap) the boxes' own distance.
                let circles = (qa.cx - qb.cx).hypot(qa.cy - qb.cy) - qa.radius() - qb.radius();
                if circles < reach && qa.distance(&qb) < reach {
                    if let Some(pulse) =
                        touch_between(a, b, [&pa, &pb, &sa, &sb], (t0, next), min_pulse_mps)
                    {
                        return Some(Impact {
                            a: id.0,
                            b: id.1,
                            t_before: t0,
                            t_first: next,
                            pulse_mps: pulse,
                            between_samples: true,
                        });
                    }
                }
            }
        }
        if free > 0.0 && closing > 0.0 {
            clear_until = next + free / closing;
        }
        prev = Some(next);
        prev_states = Some((sa, sb));
    }
}

/// Every pair's first touch among `tracks` (recorded tracks) with a pulse of at least
/// `min_pulse_mps`, sorted by time then ids.
pub fn impacts(tracks: &[ActorTrack], min_pulse_mps: f64) -> Vec<Impact> {
    let top: Vec<f64> = tracks.par_iter().map(whole_speed).collect();
    let top = &top;
    let mut out: Vec<Impact> = (0..tracks.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            let a = &tracks[i];
            (i + 1..tracks.len())
                .filter(move |&j| {
                    let (b0, b1) = tracks[j].time_range();
                    !a.is_empty() && a.t[0] <= b1 && b0 <= a.t[a.len() - 1]
                })
                .filter_map(move |j| {
                    first_impact_at_speeds(a, &tracks[j], top[i] + top[j], min_pulse_mps)
                })
                .filter(move |i| i.pulse_mps >= min_pulse_mps)
        })
        .collect();
    out.sort_by(|x, y| {
        x.t_first
            .total_cmp(&y.t_first)
            .then((x.a, x.b).cmp(&(y.a, y.b)))
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_frame::{FrameBuilder, ObjectClass, RawSample, Role, TrajectoryFrame};

    /// Two 4.5 × 1.8 m cars on a line at 10 Hz for 4 s: `follow(t)` and `lead(t)` give their
    /// centres and speeds.
    fn frame(
        follow: impl Fn(f64) -> (f64, f64),
        lead: impl Fn(f64) -> (f64, f64),
    ) -> TrajectoryFrame {
        let mut b = FrameBuilder::new();
        for k in 0..40 {
            let t = k as f64 * 0.1;
            for (id, (x, v)) in [(0, follow(t)), (1, lead(t))] {
                b.push(RawSample {
                    t,
                    actor_id: id,
                    role: if id == 0 { Role::Ego } else { Role::Other },
                    x,
                    y: 0.0,
                    yaw: Some(0.0),
                    vx: v,
                    vy: 0.0,
                    ax: Some(0.0),
                    ay: Some(0.0),
                    length: 4.5,
                    width: 1.8,
                    class: ObjectClass::Car,
                });
            }
        }
        b.finish().unwrap().0
    }

    #[test]
    fn a_one_sample_overlap_is_an_impact() {
        // The follower, 10 m/s faster, reaches the leader's rear at 1.9975 s; at 2.0 s the
        // boxes overlap by 5 cm; from 2.1 s on they are apart again (a bounce, the follower
        // at 5 m/s).
        let f = frame(
            |t| {
                if t <= 2.05 {
                    (5.55 + 20.0 * t, 20.0)
                } else {
                    (45.05 + 5.0 * (t - 2.0), 5.0)
                }
            },
            |t| (30.0 + 10.0 * t, 10.0),
        );
        let tr = f.tracks();
        let i = first_impact(&tr[0], &tr[1], 1.5).expect("an impact");
        assert_eq!((i.a, i.b), (0, 1));
        assert!((i.t_before - 1.9).abs() < 1e-9, "{i:?}");
        assert!((i.t_first - 2.0).abs() < 1e-9, "{i:?}");
        assert_eq!(i.split_index(tr[0].t), Some(20));
        assert!((i.pulse_mps - 15.0).abs() < 1e-9, "{i:?}");
        assert_eq!(impacts(&tr, 1.5), vec![i]);
        assert_eq!(impacts(&tr, 20.0), vec![]);
    }

    /// The follower (20 m/s) hits the leader (10 m/s) at 1.95 s, between two 10 Hz samples;
    /// equal masses, restitution 0.3: 13.5 and 16.5 m/s after. No sample shows the boxes
    /// overlapping (0.5 m apart at 1.9 s, 0.15 m at 2.0 s).
    fn bounce_between(lead_pushed: bool) -> TrajectoryFrame {
        let follow_after = if lead_pushed { 13.5 } else { 8.0 };
        frame(
            move |t| {
                if t <= 1.95 {
                    (20.0 * t, 20.0)
                } else {
                    (39.0 + follow_after * (t - 1.95), follow_after)
                }
            },
            move |t| {
                let after = if lead_pushed { 16.5 } else { 10.0 };
                if t <= 1.95 {
                    (24.0 + 10.0 * t, 10.0)
                } else {
                    (43.5 + after * (t - 1.95), after)
                }
            },
        )
    }

    #[test]
    fn a_bounce_between_two_samples_is_an_impact() {
        let f = bounce_between(true);
        let tr = f.tracks();
        let i = first_impact(&tr[0], &tr[1], 1.5).expect("an impact");
        assert!(i.between_samples, "{i:?}");
        assert!((i.t_before - 1.9).abs() < 1e-9, "{i:?}");
        assert!((i.t_first - 2.0).abs() < 1e-9, "{i:?}");
        assert!((i.pulse_mps - 6.5).abs() < 1e-9, "{i:?}");
        assert_eq!(impacts(&tr, 1.5), vec![i]);
        // A pulse smaller than asked for is no impact.
        assert_eq!(first_impact(&tr[0], &tr[1], 7.0), None);
    }

    #[test]
    fn hard_braking_close_behind_without_a_push_on_the_other_is_no_impact() {
        // The same approach, but only the follower's speed changes (it brakes to 8 m/s, an
        // impossible 120 m/s² in one step, and stays 0.1 m behind): the leader is not pushed
        // on, so no exchange of momentum, and the boxes are never seen overlapping.
        let f = bounce_between(false);
        let tr = f.tracks();
        assert_eq!(first_impact(&tr[0], &tr[1], 1.5), None);
        assert_eq!(impacts(&tr, 1.5), vec![]);
    }

    #[test]
    fn boxes_that_drift_into_each_other_without_a_pulse_are_no_impact() {
        // The leader's box drifts back into the follower's at constant speeds.
        let f = frame(|t| (10.0 * t, 10.0), |t| (6.0 + 9.5 * t, 10.0));
        let tr = f.tracks();
        let i = first_impact(&tr[0], &tr[1], 1.5).expect("an overlap");
        assert!(i.pulse_mps < 1e-9, "{i:?}");
        assert_eq!(impacts(&tr, 1.5), vec![]);
    }

    #[test]
    fn boxes_that_overlap_from_the_start_or_never_are_no_impact() {
        let apart = frame(|t| (10.0 * t, 10.0), |t| (30.0 + 10.0 * t, 10.0));
        let tr = apart.tracks();
        assert_eq!(first_impact(&tr[0], &tr[1], 1.5), None);
        let together = frame(|t| (10.0 * t, 10.0), |t| (2.0 + 10.0 * t, 10.0));
        let tr = together.tracks();
        assert_eq!(first_impact(&tr[0], &tr[1], 1.5), None);
    }
}
