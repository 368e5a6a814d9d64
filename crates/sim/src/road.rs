//! The multi-lane highway in road coordinates (along +x; recorded frames are bent onto curves by
//! [`super::curve`]) and the paper's Fig. 5 position grid over it.
//!
//! Lanes are numbered from the right (`0` is the rightmost, y grows to the left); lane `k` has its
//! centre at `y = k * lane_width`. The grid's lateral cells are half a lane wide and centred on the
//! lane centres and on the lane lines: cell `j` has its centre at `y = j * lane_width / 2`, so even
//! cells are lane centres and odd cells straddle a lane line. Longitudinal cells are
//! `cell_length` (about one vehicle length) long: cell `i` covers `[i * L, (i + 1) * L)`.

use super::curve::CurveConfig;
use serde::{Deserialize, Serialize};

/// Road geometry and grid resolution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Road {
    /// Number of lanes (at least 3).
    pub lanes: usize,
    /// Lane width in metres.
    pub lane_width: f64,
    /// Longitudinal grid cell length in metres (about one vehicle length).
    pub cell_length: f64,
    /// Curvature of recorded paths (the rollout itself runs in road coordinates; see
    /// [`super::curve`]).
    pub curve: CurveConfig,
}

impl Default for Road {
    fn default() -> Self {
        Road {
            lanes: 5,
            lane_width: 3.5,
            cell_length: 5.0,
            curve: CurveConfig::default(),
        }
    }
}

impl Road {
    /// Centre line of lane `k`.
    pub fn lane_y(&self, lane: usize) -> f64 {
        lane as f64 * self.lane_width
    }

    /// Number of lateral grid cells (lane centres and the lane lines between them).
    pub fn lateral_cells(&self) -> usize {
        2 * self.lanes - 1
    }

    /// Lateral centre of grid cell `j`.
    pub fn cell_y(&self, j: usize) -> f64 {
        j as f64 * 0.5 * self.lane_width
    }

    /// The lateral cell whose centre is nearest to `y` (clamped to the road).
    pub fn cell_of_y(&self, y: f64) -> usize {
        let j = (y / (0.5 * self.lane_width)).round();
        j.clamp(0.0, (self.lateral_cells() - 1) as f64) as usize
    }

    /// The longitudinal grid cell containing `x`.
    pub fn cell_of_x(&self, x: f64) -> i64 {
        (x / self.cell_length).floor() as i64
    }

    /// The lane whose centre is nearest to `y` (clamped to the road).
    pub fn lane_of_y(&self, y: f64) -> usize {
        let k = (y / self.lane_width).round();
        k.clamp(0.0, (self.lanes - 1) as f64) as usize
    }

    /// Right and left road edges (y of the outer lane lines).
    pub fn edges(&self) -> (f64, f64) {
        (
            -0.5 * self.lane_width,
            (self.lanes as f64 - 0.5) * self.lane_width,
        )
    }

    /// True when a vehicle centred at `y` has its centre off the paved road.
    pub fn off_road(&self, y: f64) -> bool {
        let (lo, hi) = self.edges();
        y < lo || y > hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_cells_are_half_lanes() {
        let r = Road::default();
        assert_eq!(r.lateral_cells(), 9);
        assert_eq!(r.cell_y(4), r.lane_y(2));
        assert!((r.cell_y(1) - 1.75).abs() < 1e-12);
        assert_eq!(r.cell_of_y(7.0), 4);
        assert_eq!(r.cell_of_y(8.0), 5);
        assert_eq!(r.cell_of_y(-3.0), 0);
        assert_eq!(r.cell_of_x(-0.1), -1);
        assert_eq!(r.cell_of_x(12.0), 2);
        assert_eq!(r.lane_of_y(5.4), 2);
        assert!(r.off_road(-2.0) && !r.off_road(0.0) && r.off_road(16.0));
    }
}
