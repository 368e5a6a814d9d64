//! Train / calibration / test split grouped by batch (a vanilla path, its perturbed twin, their
//! variants and rudimentary paths never straddle parts) and stratified by label.

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which part of the split a window belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    Train,
    Calibration,
    Test,
}

impl Part {
    pub const ALL: [Part; 3] = [Part::Train, Part::Calibration, Part::Test];

    pub fn as_str(self) -> &'static str {
        match self {
            Part::Train => "train",
            Part::Calibration => "calibration",
            Part::Test => "test",
        }
    }
}

/// Assigns each window (with group `groups[i]` and label `y[i]`) to a part (`fractions` =
/// train, calibration, test). Groups are sorted by their label make-up (positives, negatives),
/// in a seeded random order within equal make-ups, and dealt out in that order, each to the part
/// furthest below its share of groups dealt so far — so every make-up is split in proportion.
pub fn grouped_split(groups: &[u64], y: &[u8], fractions: [f64; 3], seed: u64) -> Vec<Part> {
    let mut counts: BTreeMap<u64, [usize; 2]> = BTreeMap::new();
    for (&g, &l) in groups.iter().zip(y) {
        counts.entry(g).or_default()[(l == 1) as usize] += 1;
    }
    let mut order: Vec<(u64, [usize; 2])> = counts.into_iter().collect();
    order.shuffle(&mut StdRng::seed_from_u64(seed));
    order.sort_by_key(|(_, c)| (c[1], c[0]));
    let mut dealt = [0usize; 3];
    let mut part_of: BTreeMap<u64, Part> = BTreeMap::new();
    for (k, (g, _)) in order.into_iter().enumerate() {
        let deficit = |p: usize| fractions[p] * (k + 1) as f64 - dealt[p] as f64;
        let mut best = 0;
        for p in 1..3 {
            if deficit(p) > deficit(best) + 1e-12 {
                best = p;
            }
        }
        dealt[best] += 1;
        part_of.insert(g, Part::ALL[best]);
    }
    groups.iter().map(|g| part_of[g]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_never_straddle_and_shares_are_close() {
        // 200 batches: a vanilla/perturbed pair plus 0–3 negatives each.
        let mut groups = Vec::new();
        let mut y = Vec::new();
        for b in 0..200u64 {
            for l in [0, 1] {
                groups.push(b);
                y.push(l);
            }
            for _ in 0..(b % 4) {
                groups.push(b);
                y.push(0);
            }
        }
        let parts = grouped_split(&groups, &y, [0.6, 0.2, 0.2], 3);
        let mut seen: BTreeMap<u64, Part> = BTreeMap::new();
        for (g, p) in groups.iter().zip(&parts) {
            assert_eq!(*seen.entry(*g).or_insert(*p), *p, "batch {g} straddles");
        }
        for (k, part) in Part::ALL.iter().enumerate() {
            let frac = [0.6, 0.2, 0.2][k];
            let pos = parts
                .iter()
                .zip(&y)
                .filter(|(p, &l)| *p == part && l == 1)
                .count();
            let neg = parts
                .iter()
                .zip(&y)
                .filter(|(p, &l)| *p == part && l == 0)
                .count();
            assert!(
                (pos as f64 / 200.0 - frac).abs() < 0.03,
                "{part:?} positives {pos}"
            );
            assert!(
                (neg as f64 / 500.0 - frac).abs() < 0.03,
                "{part:?} negatives {neg}"
            );
        }
        assert_eq!(parts, grouped_split(&groups, &y, [0.6, 0.2, 0.2], 3));
    }
}
