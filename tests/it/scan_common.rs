//! Fixtures for the scan tests and benchmark: scripted cut-in / near-miss / safe encounters and
//! a small MLCP trained on their windows with the crate's own features and forest (so tests do
//! not depend on the bundled model).
#![allow(dead_code)]

use mlcp_features::{frame_window, FeatureSpec};
use mlcp_frame::TrajectoryFrame;
use mlcp_model::{ForestParams, Mlcp, ModelCard, ModelSource};
use mlcp_scan::collision::first_contact;
use mlcp_testkit::scripted::{frame, Script};
use mlcp_train::fit_forest;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// An adjacent car cuts in ahead of the ego and is hit (other at fault).
pub fn cut_in(seed: u64) -> TrajectoryFrame {
    let mut r = StdRng::seed_from_u64(seed);
    let v = r.gen_range(24.0..32.0);
    let side = if r.gen_bool(0.5) { 3.5 } else { -3.5 };
    frame(
        &[
            Script::new(0, 0.0, 0.0, v),
            Script::new(1, r.gen_range(14.0..24.0), side, v - r.gen_range(2.5..5.0)).lane_change(
                r.gen_range(2.5..4.0),
                r.gen_range(2.0..3.0),
                -side,
            ),
            Script::new(2, r.gen_range(60.0..90.0), -side, v),
        ],
        0.05,
        12.0,
    )
}

/// An adjacent car cuts in far ahead and faster: no collision.
pub fn near_miss(seed: u64) -> TrajectoryFrame {
    let mut r = StdRng::seed_from_u64(seed);
    let v = r.gen_range(24.0..32.0);
    let side = if r.gen_bool(0.5) { 3.5 } else { -3.5 };
    frame(
        &[
            Script::new(0, 0.0, 0.0, v),
            Script::new(1, r.gen_range(25.0..40.0), side, v + r.gen_range(1.0..3.0)).lane_change(
                r.gen_range(2.5..4.0),
                r.gen_range(2.0..3.0),
                -side,
            ),
        ],
        0.05,
        12.0,
    )
}

/// Lane keeping in three lanes.
pub fn safe(seed: u64, t_end: f64) -> TrajectoryFrame {
    let mut r = StdRng::seed_from_u64(seed);
    let v = r.gen_range(24.0..32.0);
    frame(
        &[
            Script::new(0, 0.0, 0.0, v),
            Script::new(1, r.gen_range(20.0..50.0), 3.5, v),
            Script::new(2, r.gen_range(-30.0..-15.0), -3.5, v),
            Script::new(3, r.gen_range(40.0..55.0), 0.0, v),
        ],
        0.05,
        t_end,
    )
}

/// The bundled model (or `$MLCP_AUDIT_MODEL`), else, when that does not load, [`fixture_model`];
/// says on stderr which (for the benchmarks).
pub fn bundled_or_fixture_model() -> Mlcp {
    let source = ModelSource::resolve(None);
    match source.load() {
        Ok(m) => {
            eprintln!("model: {source}");
            m.model
        }
        Err(e) => {
            eprintln!("model: scripted fixture ({e})");
            fixture_model()
        }
    }
}

/// A small forest trained on scripted windows: positives end X before each cut-in collision,
/// negatives at the same times in near misses and at random times in safe traffic.
pub fn fixture_model() -> Mlcp {
    let spec = FeatureSpec::default();
    let nf = spec.n_features();
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut row = vec![0.0; nf];
    let mut r = StdRng::seed_from_u64(7);
    for seed in 0..60u64 {
        let f = cut_in(1000 + seed);
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let Some(tc) = first_contact(&e, &o, 0.05) else {
            continue;
        };
        for (lead, label) in [
            (spec.lead_s, 1u8),
            (spec.lead_s + 0.2, 1),
            (spec.lead_s + 4.0, 0),
        ] {
            if frame_window(&spec, &f, 0, 1, tc - lead, &mut row).is_ok() {
                x.extend_from_slice(&row);
                y.push(label);
            }
        }
        let g = near_miss(2000 + seed);
        for t in [tc - spec.lead_s, r.gen_range(2.5..11.0)] {
            if frame_window(&spec, &g, 0, 1, t, &mut row).is_ok() {
                x.extend_from_slice(&row);
                y.push(0);
            }
        }
        let h = safe(3000 + seed, 12.0);
        for id in 1..=3 {
            if frame_window(&spec, &h, 0, id, r.gen_range(2.5..11.0), &mut row).is_ok() {
                x.extend_from_slice(&row);
                y.push(0);
            }
        }
    }
    let params = ForestParams {
        n_trees: 30,
        max_depth: 8,
        seed: 11,
        ..ForestParams::default()
    };
    let forest = fit_forest(&x, &y, nf, &params).expect("fixture forest");
    let card = ModelCard {
        name: "scan-fixture".into(),
        ..ModelCard::default()
    };
    Mlcp::new(spec, forest, 0.5, card).expect("fixture model")
}
