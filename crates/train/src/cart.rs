//! Our own CART trees for the forest: features binned once into ≤ 256 quantile bins (shared by
//! all trees), Gini splits chosen among `mtry` features drawn per split (Breiman's forest), two
//! class counts instead of hash maps. Deterministic for a given seed.

use mlcp_model::forest::FlatForest;
use rand::rngs::StdRng;
use rand::Rng;

/// Most bins per feature (bin ids fit a `u8`).
pub const MAX_BINS: usize = 256;

/// The training matrix binned per feature: `bins[f * n + i]` is row `i`'s bin for feature `f`;
/// a row with `x <= edges[f][b]` has bin `<= b`.
#[derive(Clone, Debug)]
pub struct Binned {
    pub n_rows: usize,
    pub n_features: usize,
    pub bins: Vec<u8>,
    pub edges: Vec<Vec<f64>>,
}

impl Binned {
    /// Bins row-major `x` (`n_rows × n_features`).
    pub fn new(x: &[f64], n_rows: usize, n_features: usize) -> Self {
        let mut bins = vec![0u8; n_rows * n_features];
        let mut edges = Vec::with_capacity(n_features);
        let mut col = vec![0.0; n_rows];
        for f in 0..n_features {
            for (i, c) in col.iter_mut().enumerate() {
                *c = x[i * n_features + f];
            }
            let e = quantile_edges(&col);
            for (i, &v) in col.iter().enumerate() {
                bins[f * n_rows + i] = e.partition_point(|&edge| edge < v) as u8;
            }
            edges.push(e);
        }
        Binned {
            n_rows,
            n_features,
            bins,
            edges,
        }
    }
}

/// Split points (midpoints between neighbouring distinct values) so that each of at most
/// [`MAX_BINS`] bins holds about the same number of rows.
fn quantile_edges(col: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = col.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let mut edges = Vec::new();
    let step = n as f64 / MAX_BINS as f64;
    let mut next = step;
    for i in 1..n {
        if v[i] > v[i - 1] && i as f64 >= next - 1e-9 {
            edges.push(0.5 * (v[i - 1] + v[i]));
            if edges.len() == MAX_BINS - 1 {
                break;
            }
            while next <= i as f64 {
                next += step;
            }
        }
    }
    edges
}

/// Per-tree settings of the CART learner.
#[derive(Clone, Copy, Debug)]
pub struct CartParams {
    pub max_depth: usize,
    pub min_samples_split: u32,
    pub min_samples_leaf: u32,
    /// Features tried per split.
    pub mtry: usize,
}

/// Grows one tree on the rows with `weight[i] > 0` (bootstrap multiplicities) and appends it to
/// `out`. `y[i]` is 1 for a collision window.
pub fn grow_tree(
    data: &Binned,
    y: &[u8],
    weight: &[u32],
    params: &CartParams,
    rng: &mut StdRng,
    out: &mut FlatForest,
) {
    let mut idx: Vec<u32> = (0..data.n_rows as u32)
        .filter(|&i| weight[i as usize] > 0)
        .collect();
    let (mut pos, mut neg) = (0u64, 0u64);
    for &i in &idx {
        let w = weight[i as usize] as u64;
        if y[i as usize] == 1 {
            pos += w
        } else {
            neg += w
        }
    }
    let mut g = Grower {
        data,
        y,
        weight,
        params,
        rng,
        out,
        perm: (0..data.n_features as u32).collect(),
        hist: vec![[0u64; 2]; MAX_BINS],
    };
    g.out.begin_tree();
    let n = idx.len();
    g.grow(&mut idx[..n], 0, pos, neg);
}

struct Grower<'a> {
    data: &'a Binned,
    y: &'a [u8],
    weight: &'a [u32],
    params: &'a CartParams,
    rng: &'a mut StdRng,
    out: &'a mut FlatForest,
    perm: Vec<u32>,
    hist: Vec<[u64; 2]>,
}

struct Split {
    feature: usize,
    bin: usize,
    score: f64,
}

impl Grower<'_> {
    fn grow(&mut self, idx: &mut [u32], depth: usize, pos: u64, neg: u64) {
        let total = pos + neg;
        let stop = pos == 0
            || neg == 0
            || depth >= self.params.max_depth
            || total < self.params.min_samples_split as u64;
        let split = if stop {
            None
        } else {
            self.best_split(idx, pos, neg)
        };
        let Some(split) = split else {
            let vote = match (2 * pos).cmp(&total) {
                std::cmp::Ordering::Greater => 1.0,
                std::cmp::Ordering::Equal => 0.5,
                std::cmp::Ordering::Less => 0.0,
            };
            self.out.push_leaf(vote);
            return;
        };
        let n = self.data.n_rows;
        let col = &self.data.bins[split.feature * n..(split.feature + 1) * n];
        let b = split.bin as u8;
        // Partition in place: rows with bin <= b first.
        let mut mid = 0;
        let (mut lp, mut ln) = (0u64, 0u64);
        for k in 0..idx.len() {
            let i = idx[k] as usize;
            if col[i] <= b {
                idx.swap(k, mid);
                mid += 1;
                let w = self.weight[i] as u64;
                if self.y[i] == 1 {
                    lp += w
                } else {
                    ln += w
                }
            }
        }
        let thr = self.data.edges[split.feature][split.bin];
        let node = self.out.push_split(split.feature as u32, thr);
        let (left, right) = idx.split_at_mut(mid);
        self.grow(left, depth + 1, lp, ln);
        self.out.set_right(node);
        self.grow(right, depth + 1, pos - lp, neg - ln);
    }

    /// The best Gini split among `mtry` features (drawn without replacement; features that are
    /// constant in this node do not count, as in scikit-learn and Breiman's forest).
    fn best_split(&mut self, idx: &[u32], pos: u64, neg: u64) -> Option<Split> {
        let nf = self.data.n_features;
        let parent = purity(pos, neg);
        let mut best: Option<Split> = None;
        let mut tried = 0;
        for k in 0..nf {
            if tried >= self.params.mtry {
                break;
            }
            let j = self.rng.gen_range(k..nf);
            self.perm.swap(k, j);
            let f = self.perm[k] as usize;
            // A feature constant over the node is skipped without counting.
            if let Some(s) = self.best_bin(f, idx, pos, neg) {
                tried += 1;
                if s.score > parent + 1e-12 && best.as_ref().is_none_or(|b| s.score > b.score) {
                    best = Some(s);
                }
            }
        }
        best
    }

    /// Best bin boundary of feature `f` (maximising the children's summed `p²/n` purity), or
    /// `None` when the feature is constant over the node.
    fn best_bin(&mut self, f: usize, idx: &[u32], pos: u64, neg: u64) -> Option<Split> {
        let n = self.data.n_rows;
        let nb = self.data.edges[f].len() + 1;
        if nb < 2 {
            return None;
        }
        let col = &self.data.bins[f * n..(f + 1) * n];
        let hist = &mut self.hist[..nb];
        hist.iter_mut().for_each(|h| *h = [0, 0]);
        for &i in idx {
            let i = i as usize;
            hist[col[i] as usize][self.y[i] as usize] += self.weight[i] as u64;
        }
        if hist.iter().filter(|h| h[0] + h[1] > 0).count() < 2 {
            return None;
        }
        let min_leaf = self.params.min_samples_leaf as u64;
        let (mut lp, mut ln) = (0u64, 0u64);
        let mut best: Option<Split> = None;
        for (b, h) in hist.iter().enumerate().take(nb - 1) {
            if h[0] + h[1] == 0 {
                continue;
            }
            ln += h[0];
            lp += h[1];
            let (rp, rn) = (pos - lp, neg - ln);
            if lp + ln < min_leaf || rp + rn < min_leaf || rp + rn == 0 {
                continue;
            }
            let score = purity(lp, ln) + purity(rp, rn);
            if best.as_ref().is_none_or(|s| score > s.score) {
                best = Some(Split {
                    feature: f,
                    bin: b,
                    score,
                });
            }
        }
        best.or(Some(Split {
            feature: f,
            bin: 0,
            score: f64::NEG_INFINITY,
        }))
    }
}

/// `(p² + q²) / (p + q)`: the weighted-Gini purity of a node (larger is purer).
fn purity(p: u64, q: u64) -> f64 {
    let t = (p + q) as f64;
    if t == 0.0 {
        return 0.0;
    }
    let (p, q) = (p as f64, q as f64);
    (p * p + q * q) / t
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn edges_split_distinct_values() {
        let e = quantile_edges(&[3.0, 1.0, 2.0, 2.0]);
        assert_eq!(e, vec![1.5, 2.5]);
        assert!(quantile_edges(&[5.0; 10]).is_empty());
        let many: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let e = quantile_edges(&many);
        assert_eq!(e.len(), MAX_BINS - 1);
        assert!(e.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn bins_agree_with_thresholds() {
        let x: Vec<f64> = (0..500).map(|i| ((i * 37) % 101) as f64 * 0.3).collect();
        let b = Binned::new(&x, 500, 1);
        for (i, &v) in x.iter().enumerate() {
            for (k, &edge) in b.edges[0].iter().enumerate() {
                assert_eq!(v <= edge, b.bins[i] as usize <= k);
            }
        }
    }

    #[test]
    fn a_tree_separates_a_threshold_rule() {
        // y = 1 iff x1 > 0.6; x0 is noise.
        let n = 400;
        let mut r = StdRng::seed_from_u64(1);
        let x: Vec<f64> = (0..n * 2).map(|_| r.gen::<f64>()).collect();
        let y: Vec<u8> = (0..n).map(|i| (x[i * 2 + 1] > 0.6) as u8).collect();
        let data = Binned::new(&x, n, 2);
        let params = CartParams {
            max_depth: 8,
            min_samples_split: 2,
            min_samples_leaf: 1,
            mtry: 2,
        };
        let mut forest = FlatForest::new(2);
        grow_tree(
            &data,
            &y,
            &vec![1; n],
            &params,
            &mut StdRng::seed_from_u64(2),
            &mut forest,
        );
        forest.validate().unwrap();
        for i in 0..n {
            assert_eq!(forest.score(&x[i * 2..i * 2 + 2]), y[i] as f64);
        }
        assert_eq!(forest.score(&[0.5, 0.9]), 1.0);
        assert_eq!(forest.score(&[0.5, 0.1]), 0.0);
    }
}
