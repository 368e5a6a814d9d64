//! The compiled forest scores as the plain tree walk does, on a fitted forest.

use mlcp_model::{CompiledForest, ForestParams};
use mlcp_train::fit_forest;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[test]
fn compiled_scores_equal_the_plain_walk() {
    let mut r = StdRng::seed_from_u64(3);
    let (n, nf) = (700, 9);
    let x: Vec<f64> = (0..n * nf).map(|_| r.gen::<f64>()).collect();
    let y: Vec<u8> = (0..n)
        .map(|i| (x[i * nf] * x[i * nf + 1] > 0.2) as u8)
        .collect();
    let f = fit_forest(
        &x,
        &y,
        nf,
        &ForestParams {
            n_trees: 25,
            ..Default::default()
        },
    )
    .unwrap();
    let c = CompiledForest::new(&f);
    let fast = c.score_rows(&x);
    for i in 0..n {
        assert_eq!(fast[i], f.score(&x[i * nf..(i + 1) * nf]), "row {i}");
    }
    // NaN features go right in both.
    let mut odd = x[..nf].to_vec();
    odd[0] = f64::NAN;
    assert_eq!(c.score_rows(&odd)[0], f.score(&odd));
}

/// `score_rows_above` gives the exact share wherever it reaches the level, and a value below
/// the level elsewhere, at every level (leaves of 10 give fractional votes).
#[test]
fn scores_above_a_level_are_exact_and_the_rest_stay_below() {
    let mut r = StdRng::seed_from_u64(5);
    let (n, nf) = (600, 7);
    let x: Vec<f64> = (0..n * nf).map(|_| r.gen::<f64>()).collect();
    let y: Vec<u8> = (0..n)
        .map(|i| (x[i * nf] + 0.3 * x[i * nf + 2] > 0.8) as u8)
        .collect();
    for leaf in [1, 10] {
        let f = fit_forest(
            &x,
            &y,
            nf,
            &ForestParams {
                n_trees: 100,
                min_samples_leaf: leaf,
                ..Default::default()
            },
        )
        .unwrap();
        let c = CompiledForest::new(&f);
        let exact = c.score_rows(&x);
        let mut stopped = 0;
        for level in [0.0, 0.05, 0.3, 0.55, 0.5500001, 0.9, 1.0, 1.5] {
            let above = c.score_rows_above(&x, level);
            for i in 0..n {
                if exact[i] >= level {
                    assert_eq!(above[i], exact[i], "row {i} at {level}");
                } else {
                    assert!(above[i] < level, "row {i} at {level}: {}", above[i]);
                    stopped += usize::from(above[i] != exact[i]);
                }
            }
        }
        assert!(stopped > 0, "the early stop is taken");
    }
}
