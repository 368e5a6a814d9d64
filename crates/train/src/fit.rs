//! Fitting the random forest: hyperparameters, bootstrap, and three learners that all produce a
//! [`FlatForest`] — our CART (default), linfa-trees decision trees in our ensemble, and
//! linfa-ensemble's `RandomForestParams` (kept for comparison; see the module docs of `mlcp`).

use crate::cart::{grow_tree, Binned, CartParams};
use crate::linfa_tree::push_linfa_tree;
use linfa::prelude::*;
use linfa_ensemble::RandomForestParams;
use linfa_trees::DecisionTree;
use mlcp_model::{Backend, FlatForest, ForestParams, ModelError};
use ndarray::{Array1, Array2};
use rand::rngs::StdRng;
use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// A per-tree seed derived from the forest seed (splitmix64), so that results do not depend on
/// how rayon schedules the trees.
pub fn tree_seed(seed: u64, tree: usize) -> u64 {
    let mut z = seed
        ^ (tree as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Fits a forest on row-major `x` (`y.len()` rows of `n_features`), `y[i]` = 1 for collision.
pub fn fit_forest(
    x: &[f64],
    y: &[u8],
    n_features: usize,
    p: &ForestParams,
) -> Result<FlatForest, ModelError> {
    p.check()?;
    let n = y.len();
    if n == 0 || n_features == 0 || x.len() != n * n_features {
        return Err(ModelError::Training(format!(
            "need a non-empty matrix: {} values for {n} rows × {n_features} features",
            x.len()
        )));
    }
    if let Some(&bad) = y.iter().find(|&&v| v > 1) {
        return Err(ModelError::Training(format!(
            "labels must be 0 or 1, found {bad}"
        )));
    }
    let pos = y.iter().filter(|&&v| v == 1).count();
    if pos == 0 || pos == n {
        return Err(ModelError::Training(format!(
            "training data has only one class ({pos} collision windows of {n})"
        )));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(ModelError::Training(format!(
            "feature value {} at row {}, column {} is not finite",
            x[i],
            i / n_features,
            i % n_features
        )));
    }
    match p.backend {
        Backend::Cart => Ok(fit_cart(x, y, n_features, p)),
        Backend::LinfaTrees => fit_linfa_trees(x, y, n_features, p),
        Backend::LinfaEnsemble => fit_linfa_ensemble(x, y, n_features, p),
    }
}

/// Bootstrap multiplicities: `n` draws with replacement.
fn bootstrap(n: usize, rng: &mut StdRng) -> Vec<u32> {
    let mut w = vec![0u32; n];
    for _ in 0..n {
        w[rng.gen_range(0..n)] += 1;
    }
    w
}

fn fit_cart(x: &[f64], y: &[u8], n_features: usize, p: &ForestParams) -> FlatForest {
    let data = Binned::new(x, y.len(), n_features);
    let cp = CartParams {
        max_depth: p.max_depth,
        min_samples_split: 2 * p.min_samples_leaf,
        min_samples_leaf: p.min_samples_leaf,
        mtry: p.mtry_for(n_features),
    };
    let trees: Vec<FlatForest> = (0..p.n_trees)
        .into_par_iter()
        .map(|t| {
            let mut rng = StdRng::seed_from_u64(tree_seed(p.seed, t));
            let w = bootstrap(y.len(), &mut rng);
            let mut f = FlatForest::new(n_features);
            grow_tree(&data, y, &w, &cp, &mut rng, &mut f);
            f
        })
        .collect();
    merge(n_features, &trees)
}

fn merge(n_features: usize, trees: &[FlatForest]) -> FlatForest {
    let mut forest = FlatForest::new(n_features);
    for t in trees {
        forest.extend(t);
    }
    forest
}

fn fit_linfa_trees(
    x: &[f64],
    y: &[u8],
    n_features: usize,
    p: &ForestParams,
) -> Result<FlatForest, ModelError> {
    let n = y.len();
    let k = ((n_features as f64 * p.feature_proportion).ceil() as usize).clamp(1, n_features);
    let tree_params = DecisionTree::<f64, usize>::params()
        .max_depth(Some(p.max_depth))
        .min_weight_leaf(p.min_samples_leaf as f32);
    let trees: Result<Vec<FlatForest>, ModelError> = (0..p.n_trees)
        .into_par_iter()
        .map(|t| {
            let mut rng = StdRng::seed_from_u64(tree_seed(p.seed, t));
            let rows: Vec<usize> = (0..n).map(|_| rng.gen_range(0..n)).collect();
            let mut cols = sample(&mut rng, n_features, k).into_vec();
            cols.sort_unstable();
            let mut sub = Vec::with_capacity(n * k);
            for &r in &rows {
                sub.extend(cols.iter().map(|&c| x[r * n_features + c]));
            }
            let xs = Array2::from_shape_vec((n, k), sub)
                .map_err(|e| ModelError::Training(e.to_string()))?;
            let ys: Array1<usize> = rows.iter().map(|&r| y[r] as usize).collect();
            let tree = tree_params
                .fit(&Dataset::new(xs, ys))
                .map_err(|e| ModelError::Training(format!("linfa-trees: {e}")))?;
            let mut f = FlatForest::new(n_features);
            push_linfa_tree(&mut f, &tree, &cols);
            Ok(f)
        })
        .collect();
    Ok(merge(n_features, &trees?))
}

fn fit_linfa_ensemble(
    x: &[f64],
    y: &[u8],
    n_features: usize,
    p: &ForestParams,
) -> Result<FlatForest, ModelError> {
    let xs = Array2::from_shape_vec((y.len(), n_features), x.to_vec())
        .map_err(|e| ModelError::Training(e.to_string()))?;
    let ys: Array1<usize> = y.iter().map(|&v| v as usize).collect();
    let data = Dataset::new(xs, ys);
    let tree_params = DecisionTree::<f64, usize>::params().max_depth(Some(p.max_depth));
    let params = RandomForestParams::new_fixed_rng(tree_params, StdRng::seed_from_u64(p.seed))
        .ensemble_size(p.n_trees)
        .bootstrap_proportion(1.0)
        .feature_proportion(p.feature_proportion);
    // linfa-ensemble 0.8.1 unwraps each tree's fit internally: turn a panic into an error.
    let fitted = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| params.fit(&data)))
        .map_err(|_| ModelError::Training("linfa-ensemble panicked while fitting a tree".into()))?
        .map_err(|e| ModelError::Training(format!("linfa-ensemble: {e}")))?;
    let mut forest = FlatForest::new(n_features);
    for (tree, cols) in fitted.models.iter().zip(&fitted.model_features) {
        push_linfa_tree(&mut forest, tree, cols);
    }
    Ok(forest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two noisy clusters in 12 dimensions; class 1 when x0 + x1 > 1.
    pub(crate) fn toy(n: usize, seed: u64) -> (Vec<f64>, Vec<u8>) {
        let mut r = StdRng::seed_from_u64(seed);
        let x: Vec<f64> = (0..n * 12).map(|_| r.gen::<f64>()).collect();
        let y = (0..n)
            .map(|i| (x[i * 12] + x[i * 12 + 1] > 1.0) as u8)
            .collect();
        (x, y)
    }

    fn accuracy(f: &FlatForest, x: &[f64], y: &[u8]) -> f64 {
        let s = f.score_rows(x);
        s.iter()
            .zip(y)
            .filter(|(s, &y)| (**s > 0.5) == (y == 1))
            .count() as f64
            / y.len() as f64
    }

    #[test]
    fn every_backend_learns_and_is_deterministic() {
        let (x, y) = toy(600, 1);
        let (xt, yt) = toy(400, 2);
        for backend in [Backend::Cart, Backend::LinfaTrees, Backend::LinfaEnsemble] {
            let p = ForestParams {
                n_trees: 15,
                max_depth: 8,
                seed: 7,
                backend,
                ..Default::default()
            };
            let a = fit_forest(&x, &y, 12, &p).unwrap();
            a.validate().unwrap();
            assert_eq!(a.n_trees(), 15);
            let acc = accuracy(&a, &xt, &yt);
            assert!(acc > 0.8, "{backend:?}: held-out accuracy {acc}");
            // linfa-trees picks a tied leaf's class (and so prunes) in HashMap order, so only
            // our CART is bit-for-bit repeatable.
            if backend == Backend::Cart {
                let b = fit_forest(&x, &y, 12, &p).unwrap();
                assert_eq!(a, b, "{backend:?} is not deterministic");
            }
        }
    }

    #[test]
    fn a_different_seed_gives_a_different_forest() {
        let (x, y) = toy(300, 1);
        let p = ForestParams {
            n_trees: 5,
            ..Default::default()
        };
        let a = fit_forest(&x, &y, 12, &p).unwrap();
        let b = fit_forest(&x, &y, 12, &ForestParams { seed: 1, ..p }).unwrap();
        assert_ne!(a, b);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let (x, y) = toy(50, 1);
        let p = ForestParams::default();
        assert!(matches!(
            fit_forest(&x, &y, 11, &p),
            Err(ModelError::Training(_))
        ));
        assert!(matches!(
            fit_forest(&x, &[0; 50], 12, &p),
            Err(ModelError::Training(_))
        ));
        let mut xn = x.clone();
        xn[5] = f64::NAN;
        assert!(matches!(
            fit_forest(&xn, &y, 12, &p),
            Err(ModelError::Training(_))
        ));
        let p0 = ForestParams {
            n_trees: 0,
            ..Default::default()
        };
        assert!(matches!(
            fit_forest(&x, &y, 12, &p0),
            Err(ModelError::Params {
                flag: "--trees",
                ..
            })
        ));
        let pd = ForestParams {
            max_depth: 0,
            ..Default::default()
        };
        assert!(matches!(
            pd.check(),
            Err(ModelError::Params {
                flag: "--max-depth",
                ..
            })
        ));
    }
}
