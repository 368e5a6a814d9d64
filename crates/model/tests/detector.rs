//! Unit tests of the model families in model files: DTW-SVM and LSTM round trips that score as
//! the detector does, the family tag, and the errors for unknown, missing or misfit detectors.

use mlcp_features::FeatureSpec;
use mlcp_model::dtw_svm::DtwSvmParams;
use mlcp_model::lstm_net::{LstmNet, LstmParams, LstmReport};
use mlcp_model::{Detector, Mlcp, ModelCard, ModelError};

fn lstm_net(input: usize, hidden: usize) -> LstmNet {
    let w = |n: usize, k: f32| (0..n).map(|i| ((i as f32) * k).sin() * 0.3).collect();
    LstmNet {
        input,
        hidden,
        mean: vec![0.5; input],
        scale: vec![2.0; input],
        w_ih: w(4 * hidden * input, 0.7),
        w_hh: w(4 * hidden * hidden, 1.3),
        b_ih: w(4 * hidden, 0.1),
        b_hh: w(4 * hidden, 0.2),
        w_out: w(hidden, 2.1),
        b_out: 0.1,
        // JSON holds no NaN: give the untrained report a loss so the file round-trips.
        report: LstmReport {
            best_validation_loss: 0.5,
            ..LstmReport::untrained(LstmParams::default())
        },
    }
}

/// Deterministic windows whose class is the sign of the mean of feature 0 (so an SVM has two
/// classes to separate).
fn windows(spec: &FeatureSpec, n: usize) -> (Vec<f64>, Vec<u8>) {
    let nf = spec.n_features();
    let x: Vec<f64> = (0..n * nf)
        .map(|i| ((i * 37) % 101) as f64 / 50.0 - 1.0 + if (i / nf) % 2 == 0 { 0.8 } else { -0.8 })
        .collect();
    let y = (0..n).map(|i| (i % 2 == 0) as u8).collect();
    (x, y)
}

fn lstm_model(spec: &FeatureSpec) -> (Mlcp, LstmNet) {
    let net = lstm_net(spec.step_features.len(), 3);
    let m = Mlcp::with_detector(
        spec.clone(),
        Detector::Lstm(net.clone()),
        0.4,
        ModelCard::default(),
    )
    .unwrap();
    (m, net)
}

#[test]
fn lstm_model_round_trips_and_scores_like_its_net() {
    let spec = FeatureSpec::default();
    let (m, net) = lstm_model(&spec);
    assert_eq!(m.family(), "lstm");
    assert!(m.forest().is_none());
    let bytes = m.to_bytes();
    let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(v["family"], "lstm");
    let back = Mlcp::from_bytes(&bytes).unwrap();
    assert_eq!(back, m);
    let (x, _) = windows(&spec, 4);
    let nf = spec.n_features();
    let s = back.try_score_batch(&x, nf).unwrap();
    assert_eq!(s, net.score_rows(&x, nf));
    assert_eq!(back.score(&x[..nf]), s[0]);
    assert!(s.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(s.iter().any(|&v| (v - s[0]).abs() > 1e-6), "{s:?}");
    assert!(back.try_score_batch(&x, 7).is_err());
}

#[test]
fn lstm_of_the_wrong_width_is_refused() {
    let spec = FeatureSpec::default();
    let e = Mlcp::with_detector(
        spec,
        Detector::Lstm(lstm_net(4, 2)),
        0.5,
        ModelCard::default(),
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::FeatureCount { .. }), "{e}");
}

#[test]
fn dtw_svm_model_round_trips_and_scores_with_our_kernel() {
    let spec = FeatureSpec::default();
    // smartcore's SVC needs more training windows than features per window (220).
    let n = 300;
    let (x, y) = windows(&spec, n);
    let nf = spec.n_features();
    let p = DtwSvmParams::default();
    let svm = mlcp_train::dtw_svm::fit(&x, &y, nf, spec.step_features.len(), &p).unwrap();
    let m = Mlcp::with_detector(
        spec.clone(),
        Detector::DtwSvm(svm.clone()),
        0.5,
        ModelCard::default(),
    )
    .unwrap();
    assert_eq!(m.family(), "dtw-svm");
    let back = Mlcp::from_bytes(&m.to_bytes()).unwrap();
    assert_eq!(back.family(), "dtw-svm");
    let s = back.try_score_batch(&x, nf).unwrap();
    let d = svm.decide(&x);
    for (s, d) in s.iter().zip(&d.scores) {
        assert!((s - 1.0 / (1.0 + (-d).exp())).abs() < 1e-9, "{s} vs {d}");
    }
    // It separates the two classes it was fitted on.
    let right = s
        .iter()
        .zip(&y)
        .filter(|(s, &y)| (**s > 0.5) == (y == 1))
        .count();
    assert!(right >= n * 9 / 10, "{right}/{n}");
}

#[test]
fn unknown_family_and_missing_detector_are_errors_naming_the_file() {
    let spec = FeatureSpec::default();
    let (m, _) = lstm_model(&spec);
    let mut v: serde_json::Value = serde_json::from_slice(&m.to_bytes()).unwrap();
    v["family"] = "gbm".into();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("odd.mlcp");
    std::fs::write(&path, serde_json::to_vec(&v).unwrap()).unwrap();
    let e = Mlcp::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("odd.mlcp") && e.contains("unknown model family `gbm`"),
        "{e}"
    );
    v["family"] = "lstm".into();
    v.as_object_mut().unwrap().remove("lstm");
    let e = Mlcp::from_bytes(&serde_json::to_vec(&v).unwrap()).unwrap_err();
    assert!(e.to_string().contains("needs its `lstm` field"), "{e}");
    // A corrupt LSTM (a weight missing) is refused with the field named.
    let mut v: serde_json::Value = serde_json::from_slice(&m.to_bytes()).unwrap();
    v["lstm"]["w_hh"].as_array_mut().unwrap().pop();
    let e = Mlcp::from_bytes(&serde_json::to_vec(&v).unwrap()).unwrap_err();
    assert!(e.to_string().contains("w_hh"), "{e}");
}

#[test]
fn forest_files_carry_no_tag_so_older_builds_read_them() {
    let spec = FeatureSpec::default();
    let nf = spec.n_features();
    let (x, y) = windows(&spec, 60);
    let p = mlcp_model::ForestParams {
        n_trees: 5,
        ..Default::default()
    };
    let forest = mlcp_train::fit_forest(&x, &y, nf, &p).unwrap();
    let m = Mlcp::new(spec, forest, 0.5, ModelCard::default()).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&m.to_bytes()).unwrap();
    assert!(v.get("family").is_none() && v.get("forest").is_some());
    assert_eq!(Mlcp::from_bytes(&m.to_bytes()).unwrap().family(), "forest");
}
