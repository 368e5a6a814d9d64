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

use mlcp_frame::ActorTrack;
use rayon::prelude::*;

/// The first touch of two actors' recorded boxes after they were seen apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// The two actors' ids, the lower first.
    pub a: u64,
    pub b: u64,
    /// The last sample time (of either track) at which the recorded boxes were apart.
    pub t_before: f64,
    /// The first sample time (of either track) at which they overlap.
    pub t_first: f64,
    /// The larger of the two vehicles' change of recorded velocity across it (m/s): the mean
    /// velocity over [`PULSE_WINDOW_S`] after `t_first` + [`PULSE_SKIP_S`] minus the mean over
    /// [`PULSE_WINDOW_S`] up to `t_before`; 0 without samples on both sides.
    pub pulse_mps: f64,
}

/// The window the velocity is averaged over on each side of an impact (s).
pub const PULSE_WINDOW_S: f64 = 0.3;
/// The crash pulse itself, skipped after the first overlapping sample (s).
pub const PULSE_SKIP_S: f64 = 0.1;

/// The change of `tr`'s mean recorded velocity across `[t_before, t_first]` (m/s), `None`
/// without samples on both sides.
fn velocity_change(tr: &ActorTrack, t_before: f64, t_first: f64) -> Option<f64> {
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
    Some((after.0 - before.0).hypot(after.1 - before.1))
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
pub fn first_impact(a: &ActorTrack, b: &ActorTrack) -> Option<Impact> {
    first_impact_at_speeds(a, b, whole_speed(a) + whole_speed(b))
}

/// [`first_impact`] with the two tracks' top speeds summed (`closing`, m/s) given.
fn first_impact_at_speeds(a: &ActorTrack, b: &ActorTrack, closing: f64) -> Option<Impact> {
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
    let mut clear_until = f64::NEG_INFINITY;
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
                    a: a.actor_id.min(b.actor_id),
                    b: a.actor_id.max(b.actor_id),
                    t_before,
                    t_first: next,
                    pulse_mps: pulse(a).max(pulse(b)),
                }
            });
        }
        let free = (oa.cx - ob.cx).hypot(oa.cy - ob.cy) - oa.radius() - ob.radius();
        if free > 0.0 && closing > 0.0 {
            clear_until = next + free / closing;
        }
        prev = Some(next);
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
                .filter_map(move |j| first_impact_at_speeds(a, &tracks[j], top[i] + top[j]))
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
        let i = first_impact(&tr[0], &tr[1]).expect("an impact");
        assert_eq!((i.a, i.b), (0, 1));
        assert!((i.t_before - 1.9).abs() < 1e-9, "{i:?}");
        assert!((i.t_first - 2.0).abs() < 1e-9, "{i:?}");
        assert_eq!(i.split_index(tr[0].t), Some(20));
        assert!((i.pulse_mps - 15.0).abs() < 1e-9, "{i:?}");
        assert_eq!(impacts(&tr, 1.5), vec![i]);
        assert_eq!(impacts(&tr, 20.0), vec![]);
    }

    #[test]
    fn boxes_that_drift_into_each_other_without_a_pulse_are_no_impact() {
        // The leader's box drifts back into the follower's at constant speeds.
        let f = frame(|t| (10.0 * t, 10.0), |t| (6.0 + 9.5 * t, 10.0));
        let tr = f.tracks();
        let i = first_impact(&tr[0], &tr[1]).expect("an overlap");
        assert!(i.pulse_mps < 1e-9, "{i:?}");
        assert_eq!(impacts(&tr, 1.5), vec![]);
    }

    #[test]
    fn boxes_that_overlap_from_the_start_or_never_are_no_impact() {
        let apart = frame(|t| (10.0 * t, 10.0), |t| (30.0 + 10.0 * t, 10.0));
        let tr = apart.tracks();
        assert_eq!(first_impact(&tr[0], &tr[1]), None);
        let together = frame(|t| (10.0 * t, 10.0), |t| (2.0 + 10.0 * t, 10.0));
        let tr = together.tracks();
        assert_eq!(first_impact(&tr[0], &tr[1]), None);
    }
}
