//! The wide scripted training families appended by `generate --scenarios N` (issue 13):
//! `round(behaviour.scale × N)` logs of every [`Family`] (`lateral_safe`:
//! `behaviour.lateral_safe_scale × N`), each on a road drawn from the curve
//! settings, a share of them degraded by tracker noise and message loss, written as paths of
//! type `scenario` (each its own batch) and listed with their family in `families.csv`.

use super::output::{self, PathRow};
use super::scenarios::{side_of_adversary, MIN_REF_T};
use mlcp_features::condition::noise::{degrade, TrackerNoise};
use mlcp_sim::families::{simulate_family, Family};
use mlcp_sim::space::pick;
use mlcp_sim::{bend_frame, BehaviourSpace, CurveConfig};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// Family seeds start here, disjoint from the classic scenarios' training seeds
/// (2,000,000,000 + less than 10⁹), the sample logs and the scan evaluation:
/// `BASE + run_seed % 10_000 * 100_000 + family * 10_000 + i`.
pub const FAMILY_SEED_BASE: u64 = 3_000_000_000;

/// The family logs of one run (`generate --scenarios N`), with path ids from `first_path_id` and batch ids from
/// `first_batch_id` (in order; seeds whose draws all failed are left out).
pub fn family_paths(
    dir: &Path,
    scenarios: usize,
    run_seed: u64,
    first_path_id: u64,
    first_batch_id: u64,
    space: &BehaviourSpace,
    curve: &CurveConfig,
) -> Result<Vec<PathRow>, super::OutputError> {
    let jobs: Vec<(Family, u64)> = Family::ALL
        .iter()
        .enumerate()
        .flat_map(|(f, &family)| {
            (0..space.paths_of(family, scenarios).min(10_000)).map(move |i| {
                let seed =
                    FAMILY_SEED_BASE + (run_seed % 10_000) * 100_000 + f as u64 * 10_000 + i as u64;
                (family, seed)
            })
        })
        .collect();
    let logs: Vec<_> = jobs
        .par_iter()
        .filter_map(|&(family, seed)| Some((seed, simulate_family(family, seed, space)?)))
        .collect();
    let mut listing = String::from("path_id,family,label,noisy\n");
    let mut rows = Vec::with_capacity(logs.len());
    for (n, (seed, log)) in logs.into_iter().enumerate() {
        let path_id = first_path_id + n as u64;
        let side = side_of_adversary(&log.frame);
        let frame_err = |source| super::OutputError::Frame { path_id, source };
        let mut frame = bend_frame(&log.frame, curve.draw(seed)).map_err(frame_err)?;
        let mut rng = StdRng::seed_from_u64(seed ^ 0x005E_ED0F_7A11);
        let noisy = rng.gen_bool(space.noise_share);
        if noisy {
            frame = degrade(&frame, &scaled_noise(space, &mut rng), seed).map_err(frame_err)?;
        }
        output::write_frame(dir, path_id, &frame)?;
        let label = log.collision_t.is_some() as i64;
        let _ = writeln!(listing, "{path_id},{},{label},{noisy}", log.family.name());
        rows.push(PathRow {
            path_id,
            path_type: super::PathType::Scenario.as_str().into(),
            label,
            pair_id: first_batch_id + n as u64,
            batch_id: first_batch_id + n as u64,
            side: side.into(),
            collision_t: log.collision_t,
            ref_t: log.collision_t.unwrap_or(log.min_gap_t).max(MIN_REF_T),
            ce_iterations: 0,
            final_cost: 0.0,
            file: output::frame_file(path_id),
        });
    }
    std::fs::write(dir.join("families.csv"), listing).map_err(|source| super::OutputError::Io {
        path: dir.join("families.csv"),
        source,
    })?;
    Ok(rows)
}

/// Issue 12's tracker noise scaled by a factor drawn from `noise_scale` (the loss too).
fn scaled_noise(space: &BehaviourSpace, rng: &mut StdRng) -> TrackerNoise {
    let k = pick(rng, space.noise_scale);
    let d = TrackerNoise::default();
    TrackerNoise {
        sigma_pos_m: k * d.sigma_pos_m,
        sigma_vel_mps: k * d.sigma_vel_mps,
        sigma_yaw_rad: k * d.sigma_yaw_rad,
        drop_fraction: (k * d.drop_fraction).min(0.2),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn family_paths_are_labelled_by_family_and_listed() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("frames")).unwrap();
        let mut space = BehaviourSpace {
            scale: 2.0,
            lateral_safe_scale: 0.0,
            ..BehaviourSpace::default()
        };
        let rows = family_paths(dir.path(), 1, 0, 10, 5, &space, &CurveConfig::default()).unwrap();
        assert!(rows.len() >= 14, "{} of 16", rows.len());
        let listing = std::fs::read_to_string(dir.path().join("families.csv")).unwrap();
        assert!(!listing.contains("lateral_safe"), "left out at scale 0");
        assert_eq!(listing.lines().count(), rows.len() + 1);
        for (r, line) in rows.iter().zip(listing.lines().skip(1)) {
            assert!(dir.path().join(&r.file).exists());
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f[0], r.path_id.to_string());
            let family = Family::ALL.iter().find(|x| x.name() == f[1]).unwrap();
            assert_eq!(r.label == 1, family.collides(), "{line}");
            assert!(r.ref_t >= MIN_REF_T);
        }
        // `lateral_safe` has its own scale.
        space.lateral_safe_scale = 3.0;
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("frames")).unwrap();
        let more = family_paths(dir.path(), 1, 0, 10, 5, &space, &CurveConfig::default()).unwrap();
        let listing = std::fs::read_to_string(dir.path().join("families.csv")).unwrap();
        assert_eq!(listing.matches(",lateral_safe,").count(), 3, "{listing}");
        assert_eq!(more.len(), rows.len() + 3);
        assert!(more
            .iter()
            .all(|r| r.label == 0 || !listing.contains(&format!("{},lateral_safe", r.path_id))));
    }
}
