//! Scripted-scenario paths appended to a generated set (`generate --scenarios N`): the
//! simulator's cut-in collisions and ego rear-ends (label 1) and its near misses and safe traffic
//! (label 0), each a path of type `scenario` in a batch of its own.
//!
//! Why: the HybridPair search finds the collisions that are easiest to reach from its initial
//! distribution — side-swipes by an adversary drifting into the ego — and a forest trained on them
//! alone scores the scripted cut-in-then-brake collisions below its threshold (recall ≥ 1 s of
//! 1/80 on held-out scenarios). Mixing in scripted encounters, with seeds disjoint from the sample
//! logs and from every evaluation set, teaches the MLCP that collision mode too.

use super::output::{self, PathRow};
use mlcp_frame::geom::Obb;
use mlcp_frame::TrajectoryFrame;
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};
use mlcp_sim::{bend_frame, CurveConfig};
use rayon::prelude::*;
use std::path::Path;

/// Scenario seeds used for training start here (sample logs use small seeds, the scan
/// evaluation uses seeds from 90,000,000): `BASE + run_seed * 100_000 + kind * 10_000 + i`.
pub const SCENARIO_SEED_BASE: u64 = 2_000_000_000;

/// Windows end this long before the reference time at least (X + Y of the default spec), so a
/// reference time earlier than this is moved to it.
pub(super) const MIN_REF_T: f64 = 3.0;

/// Simulates `per_kind` scenarios of every kind, each on a road drawn from `curve`, writes their
/// frames under `dir` with path ids
/// from `first_path_id` and batch ids from `first_batch_id`, and returns their path rows.
pub fn scenario_paths(
    dir: &Path,
    per_kind: usize,
    run_seed: u64,
    first_path_id: u64,
    first_batch_id: u64,
    curve: &CurveConfig,
) -> Result<Vec<PathRow>, super::OutputError> {
    let jobs: Vec<(usize, ScenarioKind, u64)> = ScenarioKind::ALL
        .iter()
        .enumerate()
        .flat_map(|(k, &kind)| {
            (0..per_kind).map(move |i| {
                let seed = SCENARIO_SEED_BASE
                    + (run_seed % 10_000) * 100_000
                    + k as u64 * 10_000
                    + i as u64;
                (k * per_kind + i, kind, seed)
            })
        })
        .collect();
    jobs.par_iter()
        .map(|&(n, kind, seed)| {
            let mut log = simulate_scenario(kind, seed);
            let path_id = first_path_id + n as u64;
            // In road coordinates, before the road is bent.
            let side = side_of_adversary(&log.frame);
            log.frame = bend_frame(&log.frame, curve.draw(seed))
                .map_err(|source| super::OutputError::Frame { path_id, source })?;
            output::write_frame(dir, path_id, &log.frame)?;
            let t = &log.truth;
            let with_ego = t.collision_ids.is_some_and(|(a, b)| a == 0 || b == 0);
            let collision_t = t.collision_t.filter(|_| with_ego);
            let ref_t = collision_t
                .unwrap_or_else(|| closest_approach_t(&log.frame))
                .max(MIN_REF_T);
            Ok(PathRow {
                path_id,
                path_type: super::PathType::Scenario.as_str().into(),
                label: collision_t.is_some() as i64,
                pair_id: first_batch_id + n as u64,
                batch_id: first_batch_id + n as u64,
                side: side.into(),
                collision_t,
                ref_t,
                ce_iterations: 0,
                final_cost: 0.0,
                file: output::frame_file(path_id),
            })
        })
        .collect()
}

/// The time the adversary (actor 1) comes closest to the ego (actor 0): the hardest moment
/// for a negative example.
fn closest_approach_t(frame: &TrajectoryFrame) -> f64 {
    let (Some(ego), Some(adv)) = (frame.track(0), frame.track(1)) else {
        return frame.time_range().1;
    };
    let mut best = (f64::INFINITY, ego.t[0]);
    for i in 0..ego.len() {
        let Some(o) = adv.at(ego.t[i]) else { continue };
        let a = Obb::new(ego.x[i], ego.y[i], ego.yaw[i], ego.length[i], ego.width[i]);
        let b = Obb::new(o.x, o.y, o.yaw, o.length, o.width);
        let g = a.gap(&b);
        if g < best.0 {
            best = (g, ego.t[i]);
        }
    }
    best.1
}

/// `left` when the adversary starts to the ego's left, else `right`.
pub(super) fn side_of_adversary(frame: &TrajectoryFrame) -> &'static str {
    match (frame.track(0), frame.track(1)) {
        (Some(e), Some(a)) if a.y[0] > e.y[0] => "left",
        _ => "right",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenario_paths_are_labelled_by_their_truth() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("frames")).unwrap();
        let rows = scenario_paths(dir.path(), 2, 0, 100, 50, &CurveConfig::default()).unwrap();
        assert_eq!(rows.len(), 8);
        for r in &rows {
            assert!(dir.path().join(&r.file).exists());
            assert_eq!(r.path_type, "scenario");
            assert!(r.ref_t >= MIN_REF_T);
            assert_eq!(r.label == 1, r.collision_t.is_some());
        }
        // Kinds in ALL order: cut-in collisions and ego rear-ends are positive.
        let labels: Vec<i64> = rows.iter().map(|r| r.label).collect();
        assert_eq!(labels, vec![1, 1, 0, 0, 0, 0, 1, 1]);
        let ids: std::collections::HashSet<u64> = rows.iter().map(|r| r.batch_id).collect();
        assert_eq!(ids.len(), 8, "each scenario is its own batch");
    }
}
