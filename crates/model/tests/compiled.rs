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
