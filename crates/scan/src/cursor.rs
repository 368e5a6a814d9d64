//! A forward-only interpolating cursor over one track: the pose (position, heading, size) at
//! non-decreasing times in amortised O(1), for the scanner's sequential sweeps (collision
//! checks, proximity) instead of a binary search per query.

use mlcp_frame::geom::Obb;
use mlcp_frame::ActorTrack;
use std::f64::consts::{PI, TAU};

/// The interpolated pose of an actor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
    pub length: f64,
    pub width: f64,
}

impl Pose {
    pub fn obb(&self) -> Obb {
        Obb::new(self.x, self.y, self.yaw, self.length, self.width)
    }
}

/// Forward-only cursor over a track; queries must not go back in time.
#[derive(Clone, Copy, Debug)]
pub struct Cursor<'a> {
    tr: ActorTrack<'a>,
    i: usize,
}

fn shortest_arc(d: f64) -> f64 {
    let w = (d + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

impl<'a> Cursor<'a> {
    pub fn new(tr: ActorTrack<'a>) -> Self {
        Cursor { tr, i: 0 }
    }

    /// The pose at `t` (linear between samples, heading along the shorter arc), `None` outside
    /// the track. Agrees with [`ActorTrack::at`].
    #[inline]
    pub fn pose(&mut self, t: f64) -> Option<Pose> {
        let tr = &self.tr;
        let n = tr.t.len();
        if n == 0 || t < tr.t[0] || t > tr.t[n - 1] {
            return None;
        }
        while self.i + 1 < n && tr.t[self.i + 1] <= t {
            self.i += 1;
        }
        let i = self.i;
        if i + 1 >= n {
            return Some(Pose {
                x: tr.x[i],
                y: tr.y[i],
                yaw: tr.yaw[i],
                length: tr.length[i],
                width: tr.width[i],
            });
        }
        let w = ((t - tr.t[i]) / (tr.t[i + 1] - tr.t[i])).clamp(0.0, 1.0);
        let lerp = |a: &[f64]| a[i] + w * (a[i + 1] - a[i]);
        Some(Pose {
            x: lerp(tr.x),
            y: lerp(tr.y),
            yaw: tr.yaw[i] + w * shortest_arc(tr.yaw[i + 1] - tr.yaw[i]),
            length: lerp(tr.length),
            width: lerp(tr.width),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn agrees_with_the_tracks_own_interpolation() {
        let f = frame(
            &[Script::new(0, 0.0, 0.0, 20.0)
                .lane_change(1.0, 2.0, 3.5)
                .brake(2.0, 3.0)],
            0.1,
            5.0,
        );
        let tr = f.track(0).unwrap();
        let mut c = Cursor::new(tr);
        assert_eq!(c.pose(-0.1), None);
        for k in 0..=500 {
            let t = k as f64 * 0.01;
            let (p, s) = (c.pose(t).unwrap(), tr.at(t).unwrap());
            assert!((p.x - s.x).abs() < 1e-9 && (p.y - s.y).abs() < 1e-9, "{t}");
            assert!(shortest_arc(p.yaw - s.yaw).abs() < 1e-9, "{t}");
        }
        assert_eq!(c.pose(5.01), None);
    }

    #[test]
    fn heading_interpolates_across_the_wrap() {
        assert!((shortest_arc(2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((shortest_arc(-PI) - PI).abs() < 1e-12);
    }
}

/// Forward-only slicing of a track to the samples around a time span, so that per-window work
/// (features, the TTC rule) searches a few samples instead of the whole log. The slice keeps one
/// sample beyond each end of the span, so interpolation inside the span is unchanged.
#[derive(Clone, Copy, Debug)]
pub struct Slicer<'a> {
    tr: ActorTrack<'a>,
    lo: usize,
    hi: usize,
}

impl<'a> Slicer<'a> {
    pub fn new(tr: ActorTrack<'a>) -> Self {
        Slicer { tr, lo: 0, hi: 0 }
    }

    /// The samples covering `[t0, t1]` (spans must not move back in time).
    pub fn slice(&mut self, t0: f64, t1: f64) -> ActorTrack<'a> {
        let t = self.tr.t;
        let n = t.len();
        while self.lo + 1 < n && t[self.lo + 1] <= t0 {
            self.lo += 1;
        }
        self.hi = self.hi.max(self.lo);
        while self.hi + 1 < n && t[self.hi] < t1 {
            self.hi += 1;
        }
        let r = self.lo..(self.hi + 1).min(n);
        self.tr.slice(r)
    }
}

#[cfg(test)]
mod slicer_tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn slices_cover_the_span_with_one_sample_either_side() {
        let f = frame(&[Script::new(0, 0.0, 0.0, 20.0).brake(3.0, 2.0)], 0.1, 10.0);
        let tr = f.track(0).unwrap();
        let mut s = Slicer::new(tr);
        for k in 0..80 {
            let t1 = 2.0 + k as f64 * 0.1;
            let sub = s.slice(t1 - 2.0, t1);
            assert!(sub.t[0] <= t1 - 2.0 + 1e-12 && *sub.t.last().unwrap() >= t1 - 1e-12);
            assert!(sub.len() <= 23, "{}", sub.len());
            for j in 0..=20 {
                let t = t1 - 2.0 + j as f64 * 0.1;
                assert_eq!(sub.at(t), tr.at(t), "{t}");
            }
        }
        // Spans reaching past the end clamp to the track.
        assert_eq!(s.slice(9.5, 11.0).t.last(), tr.t.last());
    }
}
