//! Fixtures shared by the tests of several crates (a dev-dependency only): scripted frames and
//! a small trained model.

pub mod scripted;

use mlcp_features::FeatureSpec;
use mlcp_model::{ForestParams, Mlcp, ModelCard};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A 10-tree forest on random windows (threshold 0.3) and those windows.
pub fn small_model() -> (Mlcp, Vec<f64>) {
    let spec = FeatureSpec::default();
    let nf = spec.n_features();
    let mut r = StdRng::seed_from_u64(5);
    let n = 200;
    let x: Vec<f64> = (0..n * nf).map(|_| r.gen::<f64>()).collect();
    let y: Vec<u8> = (0..n).map(|i| (x[i * nf + 3] > 0.5) as u8).collect();
    let p = ForestParams {
        n_trees: 10,
        ..Default::default()
    };
    let forest = mlcp_train::fit_forest(&x, &y, nf, &p).unwrap();
    let card = ModelCard {
        name: "test".into(),
        params: Some(p),
        ..Default::default()
    };
    (Mlcp::new(spec, forest, 0.3, card).unwrap(), x)
}
