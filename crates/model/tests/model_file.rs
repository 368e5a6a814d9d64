//! Unit tests of the model file: round trip, and each way a file can be bad.

use mlcp_features::FeatureSpec;
use mlcp_model::*;
use mlcp_testkit::small_model;

#[test]
fn save_load_round_trip_scores_identically() {
    let (m, x) = small_model();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.mlcp");
    m.save(&path).unwrap();
    let back = Mlcp::load(&path).unwrap();
    assert_eq!(back, m);
    let nf = m.spec().n_features();
    let a = m.score_batch(&x, nf);
    assert_eq!(a, back.score_batch(&x, nf));
    assert_eq!(a[7], m.score(&x[7 * nf..8 * nf]));
    assert_eq!(back.threshold(), 0.3);
    assert_eq!(back.card().name, "test");
}

#[test]
fn wrong_shapes_are_reported() {
    let (m, x) = small_model();
    assert!(m.score(&x[..10]).is_nan());
    assert!(matches!(
        m.try_score_batch(&x, 10),
        Err(ModelError::FeatureCount { .. })
    ));
    assert!(m.score_batch(&x[..330], 10).iter().all(|s| s.is_nan()));
    m.check_spec(&FeatureSpec::default()).unwrap();
    let err = m.check_spec(&FeatureSpec::new(2.0, 2.0, 0.2)).unwrap_err();
    assert!(err.to_string().contains("lead_s"), "{err}");
}

#[test]
fn bad_files_are_typed_errors() {
    let (m, _) = small_model();
    let dir = tempfile::tempdir().unwrap();
    let missing = Mlcp::load(dir.path().join("nope.mlcp")).unwrap_err();
    assert!(matches!(missing, ModelError::Io { .. }));

    let garbage = dir.path().join("g.mlcp");
    std::fs::write(&garbage, b"\x00\x01not json").unwrap();
    let e = Mlcp::load(&garbage).unwrap_err();
    assert!(
        e.to_string().contains("g.mlcp") && e.to_string().contains("not an mlcp-audit model"),
        "{e}"
    );

    let text = String::from_utf8(m.to_bytes()).unwrap();
    let v2 = text.replace("\"format_version\":1", "\"format_version\":2");
    match Mlcp::from_bytes(v2.as_bytes()) {
        Err(ModelError::FormatVersion {
            found: 2,
            supported: 1,
        }) => {}
        other => panic!("expected FormatVersion, got {other:?}"),
    }
    let other_format = text.replace(MODEL_FORMAT, "something-else");
    assert!(matches!(
        Mlcp::from_bytes(other_format.as_bytes()),
        Err(ModelError::NotAModel(_))
    ));

    let mut bad_spec = text.clone();
    bad_spec = bad_spec.replacen("\"window_s\":2.0", "\"window_s\":3.0", 1);
    assert!(matches!(
        Mlcp::from_bytes(bad_spec.as_bytes()),
        Err(ModelError::FeatureCount { .. })
    ));

    let version = format!("\"version\":{}", mlcp_features::FEATURE_VERSION);
    let bad_ver = text.replacen(&version, "\"version\":7", 1);
    assert_ne!(bad_ver, text, "the spec's version is in the file");
    assert!(matches!(
        Mlcp::from_bytes(bad_ver.as_bytes()),
        Err(ModelError::Spec(_))
    ));

    let corrupt = text.replacen("\"right\":[", "\"right\":[999999,", 1);
    assert!(matches!(
        Mlcp::from_bytes(corrupt.as_bytes()),
        Err(ModelError::Forest(_))
    ));
}

#[test]
fn the_card_states_its_alert_policy_and_which_negatives_set_the_threshold() {
    let (m, _) = small_model();
    let mut card = m.card().clone();
    let md = card.to_markdown();
    assert!(!md.contains("## Alert policy"), "{md}");
    assert!(md.contains("calibration negatives"), "{md}");
    card.alert_policy = Some(card::AlertPolicy {
        ttc_s: 2.5,
        threshold: 0.4,
        ttc_lateral_s: None,
        ttc_accel: false,
        method: "given by `train --or-ttc 2.5 --or-ttc-threshold 0.4`".into(),
    });
    card.threshold.negatives = Some("out-of-fold negatives".into());
    let md = card.to_markdown();
    assert!(md.contains("## Alert policy"), "{md}");
    assert!(
        md.contains("vote share > **0.4000** or the time-to-collision rule fires (the boxes touch within **2.5 s**"),
        "{md}"
    );
    assert!(md.contains("out-of-fold negatives"), "{md}");
    assert!(!md.contains("calibration negatives"), "{md}");
    // The policy survives the model file.
    let m2 = Mlcp::new(
        m.spec().clone(),
        m.forest().unwrap().clone(),
        0.3,
        card.clone(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.mlcp");
    m2.save(&path).unwrap();
    assert_eq!(Mlcp::load(&path).unwrap().card(), &card);
    // With a lateral cap, the card says so and the cap survives the file too.
    card.alert_policy.as_mut().unwrap().ttc_lateral_s = Some(1.5);
    let md = card.to_markdown();
    assert!(
        md.contains("across the ego's heading for at most **1.5 s** of it"),
        "{md}"
    );
    let m3 = Mlcp::new(
        m.spec().clone(),
        m.forest().unwrap().clone(),
        0.3,
        card.clone(),
    )
    .unwrap();
    m3.save(&path).unwrap();
    assert_eq!(Mlcp::load(&path).unwrap().card(), &card);
}
