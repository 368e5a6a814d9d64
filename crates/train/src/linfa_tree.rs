//! linfa-trees decision trees into our flat forest form.

use mlcp_model::FlatForest;

/// Appends a linfa-trees decision tree to `forest`, mapping its feature `j` to `feature_map[j]`
/// (a tree trained on a column subset) and its class labels to votes (`1` = collision).
pub fn push_linfa_tree(
    forest: &mut FlatForest,
    tree: &linfa_trees::DecisionTree<f64, usize>,
    feature_map: &[usize],
) {
    forest.begin_tree();
    push_linfa_node(forest, tree.root_node(), feature_map);
}

fn push_linfa_node(
    forest: &mut FlatForest,
    node: &linfa_trees::TreeNode<f64, usize>,
    feature_map: &[usize],
) {
    let children = node.children();
    match (node.is_leaf(), children[0], children[1]) {
        (false, Some(l), Some(r)) => {
            let (f, thr, _) = node.split();
            let mapped = feature_map.get(f).copied().unwrap_or(f) as u32;
            let i = forest.push_split(mapped, thr);
            push_linfa_node(forest, l, feature_map);
            forest.set_right(i);
            push_linfa_node(forest, r, feature_map);
        }
        _ => {
            let vote = match node.prediction() {
                Some(1) => 1.0,
                Some(_) => 0.0,
                // An internal node linfa marked as leaf-less: fall back to its modal class.
                None => 0.0,
            };
            forest.push_leaf(vote);
        }
    }
}
