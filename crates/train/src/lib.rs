//! Training machine-learned correctness properties: the windows of generated paths (one
//! feature code path with scanning), the grouped split, our histogram CART and the linfa
//! backends for random forests, the DTW-kernel SVM through smartcore, the LSTM through candle
//! (feature `lstm`), and the baselines they are compared with. Models come out in
//! `mlcp-model`'s stored forms.

pub mod baselines;
pub mod cart;
pub mod data;
pub mod dtw_smo;
pub mod dtw_svm;
pub mod fit;
mod linfa_tree;
#[cfg(feature = "lstm")]
pub mod lstm;
pub mod recipe;
pub mod seq_training;
pub mod split;
pub mod synthetic;
pub mod training;

pub use fit::fit_forest;
pub use linfa_tree::push_linfa_tree;

#[cfg(test)]
mod tests {
    #[test]
    fn the_card_counts_the_simulators_scenario_kinds() {
        assert_eq!(
            mlcp_model::card::SCENARIO_KINDS,
            mlcp_sim::scenario::ScenarioKind::ALL.len()
        );
    }
}
