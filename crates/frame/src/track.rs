//! Zero-copy, per-actor view of a frame: parallel slices of one actor's samples in time order.

use super::schema::{ObjectClass, Role, Sample};
use std::ops::Range;

/// Samples [`ActorTrack::locate`] walks from its guess before it falls back to a binary search.
const MAX_WALK: usize = 4;

/// One actor's samples (strictly increasing `t`), borrowed from a [`super::TrajectoryFrame`].
#[derive(Clone, Copy, Debug)]
pub struct ActorTrack<'a> {
    pub actor_id: u64,
    pub role: Role,
    /// The actor's class (the one most of its rows give).
    pub class: ObjectClass,
    pub t: &'a [f64],
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub yaw: &'a [f64],
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    pub ax: &'a [f64],
    pub ay: &'a [f64],
    pub length: &'a [f64],
    pub width: &'a [f64],
}

impl<'a> ActorTrack<'a> {
    /// `cols` in the order of [`super::schema::FLOAT_COLUMNS`].
    pub(crate) fn from_columns(
        actor_id: u64,
        role: Role,
        class: ObjectClass,
        cols: &[&'a [f64]; 10],
        r: Range<usize>,
    ) -> Self {
        ActorTrack {
            actor_id,
            role,
            class,
            t: &cols[0][r.clone()],
            x: &cols[1][r.clone()],
            y: &cols[2][r.clone()],
            yaw: &cols[3][r.clone()],
            vx: &cols[4][r.clone()],
            vy: &cols[5][r.clone()],
            ax: &cols[6][r.clone()],
            ay: &cols[7][r.clone()],
            length: &cols[8][r.clone()],
            width: &cols[9][r],
        }
    }

    /// The samples in `r` (indices into this track) as a track of their own.
    pub fn slice(&self, r: Range<usize>) -> ActorTrack<'a> {
        ActorTrack {
            actor_id: self.actor_id,
            role: self.role,
            class: self.class,
            t: &self.t[r.clone()],
            x: &self.x[r.clone()],
            y: &self.y[r.clone()],
            yaw: &self.yaw[r.clone()],
            vx: &self.vx[r.clone()],
            vy: &self.vy[r.clone()],
            ax: &self.ax[r.clone()],
            ay: &self.ay[r.clone()],
            length: &self.length[r.clone()],
            width: &self.width[r],
        }
    }

    /// The runs of samples with no gap longer than `max_gap_s` between neighbours, as tracks
    /// of their own (one run when there is no such gap). Nothing may interpolate across a gap.
    pub fn segments(&self, max_gap_s: f64) -> Vec<ActorTrack<'a>> {
        let mut out = Vec::new();
        let mut start = 0;
        for i in 1..self.len() {
            if self.t[i] - self.t[i - 1] > max_gap_s {
                out.push(self.slice(start..i));
                start = i;
            }
        }
        if start < self.len() {
            out.push(self.slice(start..self.len()));
        }
        out
    }

    /// The number of gaps longer than `max_gap_s` between neighbouring samples.
    pub fn n_gaps(&self, max_gap_s: f64) -> usize {
        self.t
            .windows(2)
            .filter(|w| w[1] - w[0] > max_gap_s)
            .count()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when the track has no samples (never for tracks of a valid frame).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// First and last sample time.
    pub fn time_range(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The i-th sample.
    pub fn sample(&self, i: usize) -> Sample {
        Sample {
            t: self.t[i],
            actor_id: self.actor_id,
            role: self.role,
            x: self.x[i],
            y: self.y[i],
            yaw: self.yaw[i],
            vx: self.vx[i],
            vy: self.vy[i],
            ax: self.ax[i],
            ay: self.ay[i],
            length: self.length[i],
            width: self.width[i],
        }
    }

    /// Index `i` and weight `w` such that the state at `t` is `(1-w)*s[i] + w*s[i+1]`; `None`
    /// outside the track's time range.
    pub fn locate(&self, t: f64) -> Option<(usize, f64)> {
        let n = self.t.len();
        if n == 0 || t < self.t[0] || t > self.t[n - 1] {
            return None;
        }
        if n == 1 {
            return Some((0, 0.0));
        }
        let i = self.segment_of(t);
        let dt = self.t[i + 1] - self.t[i];
        let w = if dt > 0.0 { (t - self.t[i]) / dt } else { 0.0 };
        Some((i, w.clamp(0.0, 1.0)))
    }

    /// The sample index `i ≤ n − 2` that `locate` interpolates from, for `t` inside the track:
    /// the last sample at or before `t`. Starts where `t` would fall if the samples were evenly
    /// spaced and walks a few samples (O(1) for regular sampling; this runs for every window
    /// step of every scanned pair); a time equal to a sample's, or a guess farther off than
    /// [`MAX_WALK`] samples, takes the binary search, so the answer is always the search's.
    fn segment_of(&self, t: f64) -> usize {
        let tt = self.t;
        let n = tt.len();
        let search = || match tt.binary_search_by(|v| v.total_cmp(&t)) {
            Ok(i) => i.min(n - 2),
            Err(i) => i - 1,
        };
        let span = tt[n - 1] - tt[0];
        if !(span > 0.0 && t.is_finite()) {
            return search();
        }
        let mut i = (((t - tt[0]) / span) * (n - 1) as f64).clamp(0.0, (n - 1) as f64) as usize;
        for _ in 0..MAX_WALK {
            if tt[i] > t {
                i -= 1; // t ≥ tt[0], so i > 0 here
            } else if i + 1 < n && tt[i + 1] <= t {
                i += 1;
            } else if tt[i] < t {
                return i; // tt[i] < t < tt[i + 1]: the search's Err(i + 1)
            } else if tt[i].total_cmp(&t).is_eq() && (i == 0 || tt[i - 1] < t) {
                return i.min(n - 2); // the only sample at t: the search's Ok(i)
            } else {
                break;
            }
        }
        search()
    }

    /// The state at time `t`, linearly interpolated between samples (heading along the shorter
    /// arc); `None` outside the track's time range.
    pub fn at(&self, t: f64) -> Option<Sample> {
        let (i, w) = self.locate(t)?;
        if w == 0.0 || i + 1 >= self.len() {
            let mut s = self.sample(i);
            s.t = t;
            return Some(s);
        }
        let lerp = |a: &[f64]| a[i] + w * (a[i + 1] - a[i]);
        let dyaw = wrap_angle(self.yaw[i + 1] - self.yaw[i]);
        Some(Sample {
            t,
            actor_id: self.actor_id,
            role: self.role,
            x: lerp(self.x),
            y: lerp(self.y),
            yaw: wrap_angle(self.yaw[i] + w * dyaw),
            vx: lerp(self.vx),
            vy: lerp(self.vy),
            ax: lerp(self.ax),
            ay: lerp(self.ay),
            length: lerp(self.length),
            width: lerp(self.width),
        })
    }

    /// Distance travelled along the samples (metres), skipping jumps longer than `max_gap_s`.
    pub fn distance_m(&self, max_gap_s: f64) -> f64 {
        let mut d = 0.0;
        for i in 1..self.len() {
            if self.t[i] - self.t[i - 1] <= max_gap_s {
                d += (self.x[i] - self.x[i - 1]).hypot(self.y[i] - self.y[i - 1]);
            }
        }
        d
    }
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a <= -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FrameBuilder, RawSample};

    #[test]
    fn interpolates_between_samples_and_refuses_outside() {
        let mut b = FrameBuilder::new();
        for i in 0..5 {
            let t = i as f64 * 0.5;
            b.push(RawSample {
                t,
                actor_id: 2,
                role: Role::Other,
                x: 10.0 * t,
                y: 1.0,
                yaw: Some(if i < 3 { 3.1 } else { -3.1 }),
                vx: 10.0,
                vy: 0.0,
                ax: Some(0.0),
                ay: Some(0.0),
                length: 4.0,
                width: 2.0,
                class: Default::default(),
            });
        }
        let (f, _) = b.finish().unwrap();
        let tr = f.track(2).unwrap();
        let s = tr.at(0.75).unwrap();
        assert!((s.x - 7.5).abs() < 1e-12);
        // Heading interpolates across ±pi along the short arc.
        let s = tr.at(1.25).unwrap();
        assert!(s.yaw.abs() > 3.1, "yaw {}", s.yaw);
        assert!(tr.at(-0.1).is_none() && tr.at(2.01).is_none());
        assert_eq!(tr.at(2.0).unwrap().x, 20.0);
        assert!((tr.distance_m(1.0) - 20.0).abs() < 1e-12);
    }

    #[test]
    fn wraps_angles() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }

    proptest::proptest! {
        /// The guessed-and-walked segment is the binary search's, for regular, jittered,
        /// gappy and repeated sample times, at sample times and between them.
        #[test]
        fn locate_agrees_with_the_binary_search(
            dts in proptest::collection::vec(0.0f64..2.0, 1..80),
            q in 0.0f64..1.0,
            on_sample in 0usize..100,
        ) {
            let mut t = vec![0.0];
            for dt in dts {
                // Some repeated times (dt = 0), mostly regular, a few gaps.
                let dt = if dt < 0.1 { 0.0 } else if dt < 1.8 { 0.05 } else { dt * 5.0 };
                t.push(t[t.len() - 1] + dt);
            }
            let n = t.len();
            let z = vec![0.0; n];
            let tr = ActorTrack {
                actor_id: 0, role: Role::Other, class: Default::default(),
                t: &t, x: &z, y: &z, yaw: &z, vx: &z, vy: &z, ax: &z, ay: &z,
                length: &z, width: &z,
            };
            let reference = |x: f64| match t.binary_search_by(|v| v.total_cmp(&x)) {
                Ok(i) => i.min(n.saturating_sub(2)),
                Err(i) => i - 1,
            };
            let between = t[0] + q * (t[n - 1] - t[0]);
            let at_sample = t[on_sample % n];
            for x in [between, at_sample] {
                if n >= 2 {
                    proptest::prop_assert_eq!(tr.locate(x).map(|l| l.0), Some(reference(x)));
                }
            }
        }
    }
}
