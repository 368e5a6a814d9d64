//! The fitted forest as flat arrays (pre-order nodes; left child = next node), its validation
//! on load, and single-row scoring (batches go through [`crate::CompiledForest`]).

use serde::{Deserialize, Serialize};

/// `feature` value marking a leaf.
pub const LEAF: u32 = u32::MAX;

/// A forest of binary decision trees. Node `i` is a split when `feature[i] != LEAF`: rows with
/// `x[feature[i]] <= value[i]` go to node `i + 1`, the others to `right[i]`. At a leaf, `value[i]`
/// is the tree's vote (1 = collision, 0 = none, 0.5 for a tied leaf).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlatForest {
    pub n_features: usize,
    /// Index of each tree's root node.
    pub roots: Vec<u32>,
    pub feature: Vec<u32>,
    /// Stored as IEEE-754 bit patterns so that thresholds survive the JSON round trip exactly.
    #[serde(with = "f64_bits")]
    pub value: Vec<f64>,
    pub right: Vec<u32>,
}

/// Why a forest's arrays are inconsistent (a corrupt or hand-edited model file).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ForestError {
    #[error("the forest has no trees")]
    NoTrees,
    #[error("node arrays differ in length (feature {feature}, value {value}, right {right})")]
    Lengths {
        feature: usize,
        value: usize,
        right: usize,
    },
    #[error("node {node}: {what}")]
    BadNode { node: usize, what: String },
}

impl FlatForest {
    /// An empty forest for rows of `n_features`.
    pub fn new(n_features: usize) -> Self {
        FlatForest {
            n_features,
            roots: Vec::new(),
            feature: Vec::new(),
            value: Vec::new(),
            right: Vec::new(),
        }
    }

    /// Number of trees.
    pub fn n_trees(&self) -> usize {
        self.roots.len()
    }

    /// Number of nodes over all trees.
    pub fn n_nodes(&self) -> usize {
        self.feature.len()
    }

    /// Starts a new tree; its nodes follow with [`FlatForest::push_leaf`] / [`FlatForest::push_split`].
    pub fn begin_tree(&mut self) {
        self.roots.push(self.feature.len() as u32);
    }

    /// Appends a leaf voting `vote`; returns its index.
    pub fn push_leaf(&mut self, vote: f64) -> u32 {
        self.push(LEAF, vote)
    }

    /// Appends a split on `feature <= threshold` whose right child is set later with
    /// [`FlatForest::set_right`]; returns its index.
    pub fn push_split(&mut self, feature: u32, threshold: f64) -> u32 {
        self.push(feature, threshold)
    }

    /// Points split `node`'s right branch at the next node to be pushed.
    pub fn set_right(&mut self, node: u32) {
        let next = self.feature.len() as u32;
        self.right[node as usize] = next;
    }

    fn push(&mut self, feature: u32, value: f64) -> u32 {
        let i = self.feature.len() as u32;
        self.feature.push(feature);
        self.value.push(value);
        self.right.push(0);
        i
    }

    /// Appends all trees of `other` (same feature count).
    pub fn extend(&mut self, other: &FlatForest) {
        let base = self.feature.len() as u32;
        self.roots.extend(other.roots.iter().map(|r| r + base));
        self.feature.extend_from_slice(&other.feature);
        self.value.extend_from_slice(&other.value);
        self.right
            .extend(other.feature.iter().zip(&other.right).map(|(&f, &r)| {
                if f == LEAF {
                    0
                } else {
                    r + base
                }
            }));
    }

    /// Checks the arrays so that inference can never index out of bounds or loop.
    pub fn validate(&self) -> Result<(), ForestError> {
        let n = self.feature.len();
        if self.roots.is_empty() {
            return Err(ForestError::NoTrees);
        }
        if self.value.len() != n || self.right.len() != n {
            return Err(ForestError::Lengths {
                feature: n,
                value: self.value.len(),
                right: self.right.len(),
            });
        }
        let bad = |node: usize, what: String| Err(ForestError::BadNode { node, what });
        for (t, &r) in self.roots.iter().enumerate() {
            let end = self.roots.get(t + 1).map_or(n, |&e| e as usize);
            if (r as usize) >= end || end > n {
                return bad(
                    r as usize,
                    format!("tree {t} has a bad root range {r}..{end}"),
                );
            }
            for i in r as usize..end {
                let f = self.feature[i];
                let v = self.value[i];
                if f == LEAF {
                    if !(0.0..=1.0).contains(&v) {
                        return bad(i, format!("leaf vote {v} is not in [0, 1]"));
                    }
                    continue;
                }
                if (f as usize) >= self.n_features {
                    return bad(i, format!("feature {f} >= {} features", self.n_features));
                }
                let rc = self.right[i] as usize;
                if i + 1 >= end || rc <= i + 1 || rc >= end {
                    return bad(i, format!("children {} / {rc} outside tree {t}", i + 1));
                }
                if v.is_nan() {
                    return bad(i, "threshold is NaN".into());
                }
            }
        }
        Ok(())
    }

    /// The vote of one tree for one row (`row.len() == n_features`, checked by callers).
    #[inline]
    fn tree_vote(&self, root: u32, row: &[f64]) -> f64 {
        let mut i = root as usize;
        loop {
            let f = self.feature[i];
            if f == LEAF {
                return self.value[i];
            }
            i = if row[f as usize] <= self.value[i] {
                i + 1
            } else {
                self.right[i] as usize
            };
        }
    }

    /// Vote share for one row: the mean vote of the trees, in [0, 1].
    pub fn score(&self, row: &[f64]) -> f64 {
        let sum: f64 = self.roots.iter().map(|&r| self.tree_vote(r, row)).sum();
        sum / self.roots.len().max(1) as f64
    }

    /// How often each feature is split on, over all trees.
    pub fn split_counts(&self) -> Vec<usize> {
        let mut c = vec![0; self.n_features];
        for &f in &self.feature {
            if f != LEAF {
                if let Some(x) = c.get_mut(f as usize) {
                    *x += 1;
                }
            }
        }
        c
    }
}

/// Serialises `Vec<f64>` as the `u64` bit patterns (JSON decimal round trips can be off by one
/// unit in the last place, which would move split thresholds).
mod f64_bits {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let bits: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
        bits.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let bits = Vec::<u64>::deserialize(d)?;
        Ok(bits.into_iter().map(f64::from_bits).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tree 1: x0 <= 0.5 ? 0 : 1.  Tree 2: x1 <= 2 ? (x0 <= 0.2 ? 1 : 0) : 1.
    fn two_trees() -> FlatForest {
        let mut f = FlatForest::new(2);
        f.begin_tree();
        let s = f.push_split(0, 0.5);
        f.push_leaf(0.0);
        f.set_right(s);
        f.push_leaf(1.0);
        f.begin_tree();
        let s = f.push_split(1, 2.0);
        let s2 = f.push_split(0, 0.2);
        f.push_leaf(1.0);
        f.set_right(s2);
        f.push_leaf(0.0);
        f.set_right(s);
        f.push_leaf(1.0);
        f
    }

    #[test]
    fn votes_follow_the_splits() {
        let f = two_trees();
        f.validate().unwrap();
        assert_eq!(f.score(&[0.1, 0.0]), 0.5);
        assert_eq!(f.score(&[0.9, 0.0]), 0.5);
        assert_eq!(f.score(&[0.9, 5.0]), 1.0);
        assert_eq!(f.score(&[0.3, 1.0]), 0.0);
        let rows: Vec<f64> = (0..1000)
            .flat_map(|i| [i as f64 / 1000.0, (i % 4) as f64])
            .collect();
        let batch = f.score_rows(&rows);
        for (i, s) in batch.iter().enumerate() {
            assert_eq!(*s, f.score(&rows[2 * i..2 * i + 2]));
        }
    }

    #[test]
    fn corrupt_arrays_are_rejected() {
        let mut f = two_trees();
        f.feature[0] = 7;
        assert!(matches!(
            f.validate(),
            Err(ForestError::BadNode { node: 0, .. })
        ));
        let mut f = two_trees();
        f.right[0] = 0;
        assert!(f.validate().is_err());
        let mut f = two_trees();
        f.value.pop();
        assert!(matches!(f.validate(), Err(ForestError::Lengths { .. })));
        let mut f = two_trees();
        f.value[1] = 3.0;
        assert!(f.validate().is_err());
        assert_eq!(FlatForest::new(2).validate(), Err(ForestError::NoTrees));
    }

    #[test]
    fn extend_rebases_indices() {
        let mut a = two_trees();
        a.extend(&two_trees());
        a.validate().unwrap();
        assert_eq!(a.n_trees(), 4);
        assert_eq!(a.score(&[0.9, 5.0]), 1.0);
    }
}
