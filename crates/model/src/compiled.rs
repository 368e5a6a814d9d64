//! The inference layout of a forest: 16-byte nodes (threshold or vote, feature, right child) in
//! one array, so each level of a walk is one load; rows are scored in parallel blocks. (Walking
//! several trees or rows in lock-step was measured slower here: see `benches/forest.rs`.)

use super::forest::{FlatForest, LEAF};
use rayon::prelude::*;

/// Rows per parallel task.
const BLOCK: usize = 256;

/// How far below a level [`CompiledForest::score_row_above`]'s bound must be to stop.
const BOUND_MARGIN: f64 = 1e-9;

#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
struct Node {
    /// Split threshold; the tree's vote at a leaf.
    thr: f64,
    /// Feature index; [`LEAF`] at a leaf.
    feat: u32,
    /// Right child (the left child is the next node).
    right: u32,
}

/// A forest compiled for fast batch scoring.
#[derive(Clone, Debug, PartialEq)]
pub struct CompiledForest {
    n_features: usize,
    nodes: Vec<Node>,
    roots: Vec<u32>,
    /// The largest vote of any leaf (0 for an empty forest).
    max_leaf: f64,
}

impl CompiledForest {
    /// Compiles a validated forest.
    pub fn new(f: &FlatForest) -> CompiledForest {
        let n = f.feature.len();
        let mut nodes = Vec::with_capacity(n);
        for i in 0..n {
            if f.feature[i] == LEAF {
                nodes.push(Node {
                    thr: f.value[i],
                    feat: LEAF,
                    right: i as u32,
                });
            } else {
                nodes.push(Node {
                    thr: f.value[i],
                    feat: f.feature[i],
                    right: f.right[i],
                });
            }
        }
        let max_leaf = nodes
            .iter()
            .filter(|n| n.feat == LEAF)
            .map(|n| n.thr)
            .fold(0.0, f64::max);
        CompiledForest {
            n_features: f.n_features,
            nodes,
            roots: f.roots.clone(),
            max_leaf,
        }
    }

    /// The leaf vote tree `root` gives `row`.
    #[inline]
    fn walk(&self, root: u32, row: &[f64]) -> f64 {
        let mut i = root as usize;
        loop {
            let node = self.nodes[i];
            if node.feat == LEAF {
                return node.thr;
            }
            i = if row[node.feat as usize] <= node.thr {
                i + 1
            } else {
                node.right as usize
            };
        }
    }

    /// Vote share of one row: each tree walked root to leaf, one 16-byte node load per level.
    #[inline]
    pub fn score_row(&self, row: &[f64]) -> f64 {
        let mut sum = 0.0;
        for &root in &self.roots {
            sum += self.walk(root, row);
        }
        sum / self.roots.len().max(1) as f64
    }

    /// The vote share of one row where it is at least `level` (bit for bit
    /// [`score_row`](Self::score_row)'s), otherwise some value below `level`: the walk stops
    /// once the trees left cannot lift the share to `level` (every eighth tree it checks), and
    /// returns that bound.
    #[inline]
    pub fn score_row_above(&self, row: &[f64], level: f64) -> f64 {
        let n = self.roots.len().max(1) as f64;
        let mut sum = 0.0;
        for (k, &root) in self.roots.iter().enumerate() {
            sum += self.walk(root, row);
            if k % 8 == 7 {
                let left = (self.roots.len() - k - 1) as f64;
                let bound = (sum + left * self.max_leaf) / n;
                // The margin covers the rounding of the bound against the exact sum.
                if bound < level - BOUND_MARGIN {
                    return bound;
                }
            }
        }
        sum / n
    }

    /// [`score_rows`](Self::score_rows) where a share is at least `level`, a value below
    /// `level` elsewhere ([`score_row_above`](Self::score_row_above)), in parallel.
    pub fn score_rows_above(&self, rows: &[f64], level: f64) -> Vec<f64> {
        self.par_rows(rows, |row| self.score_row_above(row, level))
    }

    /// Vote shares of row-major `rows` (length a multiple of the feature count), in parallel.
    pub fn score_rows(&self, rows: &[f64]) -> Vec<f64> {
        self.par_rows(rows, |row| self.score_row(row))
    }

    /// `score` of every row of row-major `rows`, in parallel blocks of [`BLOCK`] rows.
    fn par_rows(&self, rows: &[f64], score: impl Fn(&[f64]) -> f64 + Sync) -> Vec<f64> {
        let nf = self.n_features.max(1);
        let n = rows.len() / nf;
        let mut out = vec![0.0; n];
        out.par_chunks_mut(BLOCK)
            .zip(rows[..n * nf].par_chunks(BLOCK * nf))
            .for_each(|(o, r)| {
                for (o, row) in o.iter_mut().zip(r.chunks_exact(nf)) {
                    *o = score(row);
                }
            });
        out
    }
}

impl FlatForest {
    /// Vote shares of row-major `rows`, in parallel (through a [`CompiledForest`]).
    pub fn score_rows(&self, rows: &[f64]) -> Vec<f64> {
        CompiledForest::new(self).score_rows(rows)
    }
}
