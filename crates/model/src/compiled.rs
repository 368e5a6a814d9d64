//! The inference layout of a forest: 16-byte nodes (threshold or vote, feature, right child) in
//! one array, so each level of a walk is one load; rows are scored in parallel blocks. (Walking
//! several trees or rows in lock-step was measured slower here: see `benches/forest.rs`.)

use super::forest::{FlatForest, LEAF};
use rayon::prelude::*;

/// Rows per parallel task.
const BLOCK: usize = 256;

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
        CompiledForest {
            n_features: f.n_features,
            nodes,
            roots: f.roots.clone(),
        }
    }

    /// Vote share of one row: each tree walked root to leaf, one 16-byte node load per level.
    #[inline]
    pub fn score_row(&self, row: &[f64]) -> f64 {
        let mut sum = 0.0;
        for &root in &self.roots {
            let mut i = root as usize;
            loop {
                let node = self.nodes[i];
                if node.feat == LEAF {
                    sum += node.thr;
                    break;
                }
                i = if row[node.feat as usize] <= node.thr {
                    i + 1
                } else {
                    node.right as usize
                };
            }
        }
        sum / self.roots.len().max(1) as f64
    }

    /// Vote shares of row-major `rows` into `out` (one per row), single-threaded.
    pub fn score_block(&self, rows: &[f64], out: &mut [f64]) {
        let nf = self.n_features.max(1);
        for (o, row) in out.iter_mut().zip(rows.chunks_exact(nf)) {
            *o = self.score_row(row);
        }
    }

    /// Vote shares of row-major `rows` (length a multiple of the feature count), in parallel.
    pub fn score_rows(&self, rows: &[f64]) -> Vec<f64> {
        let nf = self.n_features.max(1);
        let n = rows.len() / nf;
        let mut out = vec![0.0; n];
        out.par_chunks_mut(BLOCK)
            .zip(rows[..n * nf].par_chunks(BLOCK * nf))
            .for_each(|(o, r)| self.score_block(r, o));
        out
    }
}

impl FlatForest {
    /// Vote shares of row-major `rows`, in parallel (through a [`CompiledForest`]).
    pub fn score_rows(&self, rows: &[f64]) -> Vec<f64> {
        CompiledForest::new(self).score_rows(rows)
    }
}
