//! The third actors around an ego–other pair ([`Traffic`]): their road-frame states at a window
//! step, interpolated from their tracks, or read from a grid built once per ego for the
//! scanner's R grid (the same function fills the grid, so training and scanning agree).

use crate::road::RoadFrame;
use mlcp_frame::{ActorTrack, ObjectClass};
use rayon::prelude::*;

/// A time within this of a grid time (s) reads the grid.
const GRID_TOL_S: f64 = 1e-6;

/// A third actor's state at one time, in the ego's road frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    pub actor_id: u64,
    /// Along and across the road (m).
    pub s: f64,
    pub d: f64,
    /// Speed along the road (m/s).
    pub v_s: f64,
    /// Acceleration along the road (m/s²).
    pub a_s: f64,
    /// Half the box's extent along the road (m).
    pub half_s: f64,
}

/// The state of `track` at `t` in `road`, if `t` is inside the track. The projection starts
/// from the ego's segment at `t` (neighbours are near the ego), so the answer does not depend on
/// the order of the queries.
pub fn neighbour_at(road: &RoadFrame, track: &ActorTrack, t: f64) -> Option<Neighbour> {
    let x = track.at(t)?;
    let p = road.pose(&x, road.seg_at_time(t));
    Some(Neighbour {
        actor_id: track.actor_id,
        s: p.s,
        d: p.d,
        v_s: p.v_s,
        a_s: p.a_s,
        half_s: p.half_s,
    })
}

/// One track's states on the grid indices `k_start..k_start + states.len()`.
#[derive(Clone, Debug)]
struct Column {
    k_start: i64,
    states: Vec<Neighbour>,
}

/// Grid steps per block of the grid's time index.
const BLOCK: i64 = 64;

/// The states of every track on the grid `k · step_s`, and per block of [`BLOCK`] grid steps
/// from `k_lo` the columns that have a state in it (in column order), so a query visits only
/// the tracks present around its time.
#[derive(Clone, Debug)]
struct Grid {
    step_s: f64,
    columns: Vec<Column>,
    k_lo: i64,
    blocks: Vec<Vec<u32>>,
}

impl Grid {
    fn new(step_s: f64, columns: Vec<Column>) -> Grid {
        let k_lo = columns.iter().map(|c| c.k_start).min().unwrap_or(0);
        let k_hi = columns
            .iter()
            .map(|c| c.k_start + c.states.len() as i64 - 1)
            .max()
            .unwrap_or(k_lo);
        let n = ((k_hi - k_lo) / BLOCK + 1).max(0) as usize;
        let mut blocks = vec![Vec::new(); n];
        for (i, c) in columns.iter().enumerate() {
            let (b0, b1) = (
                (c.k_start - k_lo) / BLOCK,
                (c.k_start + c.states.len() as i64 - 1 - k_lo) / BLOCK,
            );
            for b in &mut blocks[b0 as usize..=b1 as usize] {
                b.push(i as u32);
            }
        }
        Grid {
            step_s,
            columns,
            k_lo,
            blocks,
        }
    }
}

/// The actors other than the ego (tracks or gap-free segments of them; the window's `other` is
/// skipped by id when the features are computed). Without a grid every query interpolates the
/// tracks; [`Traffic::with_grid`] precomputes the states on the scanner's R grid.
#[derive(Clone, Debug, Default)]
pub struct Traffic<'a> {
    tracks: Vec<ActorTrack<'a>>,
    grid: Option<Grid>,
}

impl<'a> Traffic<'a> {
    /// No third actors.
    pub fn empty() -> Self {
        Traffic::default()
    }

    /// The third actors `tracks`, interpolated at every query.
    pub fn new(tracks: Vec<ActorTrack<'a>>) -> Self {
        Traffic { tracks, grid: None }
    }

    /// The traffic around the ego `ego_id` as the scanner sees it: the gap-free segments
    /// (gaps over `max_gap_s` split a track) of the actors of `classes` other than the ego.
    pub fn around(
        tracks: &[ActorTrack<'a>],
        ego_id: u64,
        classes: &[ObjectClass],
        max_gap_s: f64,
    ) -> Self {
        let others = tracks
            .iter()
            .filter(|t| t.actor_id != ego_id && classes.contains(&t.class));
        Traffic::new(others.flat_map(|t| t.segments(max_gap_s)).collect())
    }

    /// The same tracks with their states precomputed on the grid `k · step_s` over
    /// `[t0, t1]` (each track in parallel). Queries off the grid still interpolate.
    pub fn with_grid(mut self, road: &RoadFrame, step_s: f64, t0: f64, t1: f64) -> Self {
        if !(step_s > 0.0 && t1 >= t0) {
            return self;
        }
        let columns = self
            .tracks
            .par_iter()
            .filter_map(|tr| {
                let (a, b) = tr.time_range();
                let (a, b) = (a.max(t0), b.min(t1));
                let k0 = (a / step_s - 1e-9).ceil() as i64;
                let k1 = (b / step_s + 1e-9).floor() as i64;
                let mut states = Vec::with_capacity((k1 - k0 + 1).max(0) as usize);
                for k in k0..=k1 {
                    match neighbour_at(road, tr, k as f64 * step_s) {
                        Some(n) => states.push(n),
                        None => break,
                    }
                }
                (!states.is_empty()).then_some(Column {
                    k_start: k0,
                    states,
                })
            })
            .collect();
        self.grid = Some(Grid::new(step_s, columns));
        self
    }

    /// The number of third-actor tracks.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// True when there are no third actors.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// Calls `f` with the state at `t` of every track present at `t`.
    #[inline]
    pub fn for_each_at(&self, road: &RoadFrame, t: f64, mut f: impl FnMut(&Neighbour)) {
        if let Some(g) = &self.grid {
            let kf = t / g.step_s;
            let k = kf.round();
            if ((k - kf) * g.step_s).abs() <= GRID_TOL_S {
                let k = k as i64;
                let b = (k - g.k_lo).div_euclid(BLOCK);
                if k < g.k_lo || b as usize >= g.blocks.len() {
                    return;
                }
                for &ci in &g.blocks[b as usize] {
                    let c = &g.columns[ci as usize];
                    let i = k - c.k_start;
                    if i >= 0 && (i as usize) < c.states.len() {
                        f(&c.states[i as usize]);
                    }
                }
                return;
            }
        }
        for tr in &self.tracks {
            if let Some(n) = neighbour_at(road, tr, t) {
                f(&n);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn the_grid_agrees_with_interpolation_on_and_off_the_grid() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 30.0, 3.5, 20.0),
                Script::new(2, -20.0, -3.5, 27.0),
            ],
            0.05,
            8.0,
        );
        let ego = f.track(0).unwrap();
        let road = RoadFrame::from_track(&ego, 3.5);
        let tracks = vec![f.track(1).unwrap(), f.track(2).unwrap()];
        let plain = Traffic::new(tracks.clone());
        let grid = Traffic::new(tracks).with_grid(&road, 0.2, 0.0, 8.0);
        for t in [0.0, 0.2, 1.4, 3.0000000001, 3.1, 7.8, 8.0] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            plain.for_each_at(&road, t, |n| a.push(*n));
            grid.for_each_at(&road, t, |n| b.push(*n));
            assert_eq!(a.len(), 2, "t = {t}");
            assert_eq!(a.len(), b.len());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.actor_id, y.actor_id);
                assert!(
                    (x.s - y.s).abs() < 1e-6 && (x.d - y.d).abs() < 1e-6,
                    "{x:?} {y:?}"
                );
            }
        }
        let mut n = 0;
        grid.for_each_at(&road, 8.2, |_| n += 1);
        assert_eq!(n, 0, "outside the tracks");
    }

    /// Tracks that live at different times (a long log of short scenarios): the grid's blocks
    /// give each query exactly the tracks present, in the same order as interpolation.
    #[test]
    fn the_grid_finds_short_tracks_across_a_long_log() {
        let f = frame(&[Script::new(0, 0.0, 0.0, 25.0)], 0.05, 120.0);
        let ego = f.track(0).unwrap();
        let road = RoadFrame::from_track(&ego, 3.5);
        // Three others, each present for 20-30 s at other times (the grid step 0.2 s: blocks of
        // 64 steps are 12.8 s).
        let mut b = mlcp_frame::FrameBuilder::new().trusted();
        for (id, t0, t1, y) in [
            (1u64, 0.0, 30.0, 3.5),
            (2, 25.0, 50.0, -3.5),
            (3, 80.0, 100.0, 3.5),
        ] {
            let mut k = 0;
            loop {
                let t = t0 + k as f64 * 0.05;
                if t > t1 {
                    break;
                }
                let mut s = Script::new(id, 10.0, y, 25.0).sample(t);
                s.t = t;
                b.push_sample(s);
                k += 1;
            }
        }
        let others = b.finish().unwrap().0;
        let tracks = others.tracks();
        let plain = Traffic::new(tracks.clone());
        let grid = Traffic::new(tracks).with_grid(&road, 0.2, 0.0, 120.0);
        for k in 0..600 {
            let t = k as f64 * 0.2;
            let (mut a, mut b) = (Vec::new(), Vec::new());
            plain.for_each_at(&road, t, |n| a.push(n.actor_id));
            grid.for_each_at(&road, t, |n| b.push(n.actor_id));
            assert_eq!(a, b, "t = {t}");
        }
    }
}
