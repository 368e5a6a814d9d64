//! Synthetic cut-in data in the generated-data layout (`paths.parquet`, `paths.csv`,
//! `frames/path_NNNNNN.parquet`, `summary.json`), for tests and benchmarks of training and
//! evaluation without the simulator: an adjacent-lane adversary cuts in either just too close
//! (collision) or with a margin. Labels hold by construction (constant-velocity kinematics).

use mlcp_frame::{io, FrameBuilder, FrameError, Role, Sample, TrajectoryFrame};
use polars::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::Path;
use thiserror::Error;

/// Why a synthetic data set could not be written.
#[derive(Debug, Error)]
pub enum SynthError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Frame(#[from] FrameError),
    #[error(transparent)]
    Polars(#[from] PolarsError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

const EGO_SPEED: f64 = 25.0;
const LANE: f64 = 3.5;
const LEN: f64 = 4.5;
const WID: f64 = 1.8;
const HZ: f64 = 20.0;

/// How one synthetic adversary path is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SynthKind {
    Vanilla,
    Perturbed,
    VariantVanilla,
    VariantPerturbed,
    Rudimentary,
}

impl SynthKind {
    pub fn path_type(self) -> &'static str {
        match self {
            SynthKind::Vanilla => "vanilla",
            SynthKind::Perturbed => "perturbed",
            SynthKind::VariantVanilla => "variant_vanilla",
            SynthKind::VariantPerturbed => "variant_perturbed",
            SynthKind::Rudimentary => "rudimentary",
        }
    }

    pub fn label(self) -> i64 {
        matches!(self, SynthKind::Perturbed | SynthKind::VariantPerturbed) as i64
    }
}

/// A synthetic path: the frame, the time the lateral gap closes (the collision time for
/// colliding kinds), and the adversary's side.
pub struct SynthPath {
    pub frame: TrajectoryFrame,
    pub contact_t: f64,
    pub side: &'static str,
}

/// Draws one path. The adversary (id 1) starts in the lane left or right of the ego (id 0), and
/// at `t_lc` moves toward the ego's lane at `v_lat`; when its side gap closes it is `gap_at`
/// metres ahead (centre to centre): < 4.5 m collides. Actor 2 drives two lanes away.
pub fn synth_path(
    kind: SynthKind,
    rng: &mut StdRng,
    ref_t: Option<f64>,
) -> Result<SynthPath, FrameError> {
    let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let (v_lat, dv, gap_at): (f64, f64, f64) = match kind {
        SynthKind::Perturbed => (
            rng.gen_range(0.8..1.6),
            rng.gen_range(-2.0..2.0),
            rng.gen_range(0.0..3.5),
        ),
        SynthKind::Vanilla => (
            rng.gen_range(0.8..1.6),
            rng.gen_range(-2.0..2.0),
            rng.gen_range(6.0..9.0),
        ),
        SynthKind::VariantPerturbed => (
            rng.gen_range(1.2..2.2),
            rng.gen_range(-4.0..1.0),
            rng.gen_range(-3.5..1.0),
        ),
        SynthKind::VariantVanilla => (
            rng.gen_range(0.5..1.0),
            rng.gen_range(0.0..4.0),
            rng.gen_range(10.0..20.0),
        ),
        SynthKind::Rudimentary => (0.0, rng.gen_range(-3.0..3.0), rng.gen_range(-20.0..40.0)),
    };
    let t_lc = rng.gen_range(6.0..8.0);
    let lat_time = if v_lat > 0.0 {
        (LANE - WID) / v_lat
    } else {
        2.0
    };
    let contact_t = t_lc + lat_time;
    // Colliding paths end at the collision; the others run past their reference time.
    let end = if kind.label() == 1 {
        contact_t
    } else {
        ref_t.unwrap_or(contact_t).max(contact_t) + 0.5
    };
    let x0 = gap_at - dv * contact_t;
    let va = EGO_SPEED + dv;
    let mut b = FrameBuilder::new().trusted();
    let n = (end * HZ).floor() as usize;
    for i in 0..=n {
        let t = i as f64 / HZ;
        let ego_x = EGO_SPEED * t;
        b.push_sample(sample(0, Role::Ego, t, ego_x, 0.0, EGO_SPEED, 0.0));
        let moving = v_lat > 0.0 && t > t_lc;
        let y = side
            * (LANE
                - if moving {
                    (v_lat * (t - t_lc)).min(LANE)
                } else {
                    0.0
                });
        let vy = if moving && y.abs() > 0.0 {
            -side * v_lat
        } else {
            0.0
        };
        b.push_sample(sample(1, Role::Other, t, ego_x + x0 + dv * t, y, va, vy));
        b.push_sample(sample(
            2,
            Role::Other,
            t,
            30.0 + 22.0 * t,
            -side * 2.0 * LANE,
            22.0,
            0.0,
        ));
    }
    let (frame, _) = b.finish()?;
    Ok(SynthPath {
        frame,
        contact_t,
        side: if side > 0.0 { "left" } else { "right" },
    })
}

fn sample(id: u64, role: Role, t: f64, x: f64, y: f64, vx: f64, vy: f64) -> Sample {
    Sample {
        t,
        actor_id: id,
        role,
        x,
        y,
        yaw: vy.atan2(vx),
        vx,
        vy,
        ax: 0.0,
        ay: 0.0,
        length: LEN,
        width: WID,
    }
}

/// Writes `n_batches` batches (each: a vanilla/perturbed pair, one variant pair and
/// `rudimentary` rudimentary paths) to `dir` in the generated-data layout.
pub fn write_dataset(
    dir: &Path,
    n_batches: usize,
    rudimentary: usize,
    seed: u64,
) -> Result<(), SynthError> {
    std::fs::create_dir_all(dir.join("frames"))?;
    let mut rng = StdRng::seed_from_u64(seed);
    let mut rows = PathRows::default();
    let mut path_id = 0u64;
    for batch in 0..n_batches as u64 {
        for pair in [
            (SynthKind::Perturbed, SynthKind::Vanilla),
            (SynthKind::VariantPerturbed, SynthKind::VariantVanilla),
        ] {
            let pert = synth_path(pair.0, &mut rng, None)?;
            let ref_t = pert.contact_t;
            let van = synth_path(pair.1, &mut rng, Some(ref_t))?;
            let pair_id = path_id;
            rows.push(
                dir,
                &mut path_id,
                pair.0,
                pair_id,
                batch,
                &pert,
                Some(ref_t),
                ref_t,
            )?;
            rows.push(dir, &mut path_id, pair.1, pair_id, batch, &van, None, ref_t)?;
        }
        for _ in 0..rudimentary {
            let rud = synth_path(SynthKind::Rudimentary, &mut rng, None)?;
            let ref_t = rud.contact_t;
            let pid = path_id;
            rows.push(
                dir,
                &mut path_id,
                SynthKind::Rudimentary,
                pid,
                batch,
                &rud,
                None,
                ref_t,
            )?;
        }
    }
    let df = rows.into_df()?;
    io::write_parquet_df(&df, &dir.join("paths.parquet"))?;
    io::write_csv_df(&df, &dir.join("paths.csv"))?;
    let summary =
        serde_json::json!({ "generator": "mlcp::synthetic", "seed": seed, "paths": df.height() });
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_vec_pretty(&summary)?,
    )?;
    Ok(())
}

#[derive(Default)]
struct PathRows {
    path_id: Vec<u64>,
    path_type: Vec<String>,
    label: Vec<i64>,
    pair_id: Vec<u64>,
    batch_id: Vec<u64>,
    side: Vec<String>,
    collision_t: Vec<Option<f64>>,
    ref_t: Vec<f64>,
    file: Vec<String>,
}

impl PathRows {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        dir: &Path,
        path_id: &mut u64,
        kind: SynthKind,
        pair_id: u64,
        batch: u64,
        p: &SynthPath,
        collision_t: Option<f64>,
        ref_t: f64,
    ) -> Result<(), SynthError> {
        let file = format!("frames/path_{:06}.parquet", *path_id);
        io::write(&p.frame, &dir.join(&file), io::TableFormat::Parquet)?;
        self.path_id.push(*path_id);
        self.path_type.push(kind.path_type().into());
        self.label.push(kind.label());
        self.pair_id.push(pair_id);
        self.batch_id.push(batch);
        self.side.push(p.side.into());
        self.collision_t.push(collision_t);
        self.ref_t.push(ref_t);
        self.file.push(file);
        *path_id += 1;
        Ok(())
    }

    fn into_df(self) -> PolarsResult<DataFrame> {
        let n = self.path_id.len();
        DataFrame::new(
            n,
            vec![
                Column::new("path_id".into(), self.path_id),
                Column::new("path_type".into(), self.path_type),
                Column::new("label".into(), self.label),
                Column::new("pair_id".into(), self.pair_id),
                Column::new("batch_id".into(), self.batch_id),
                Column::new("side".into(), self.side),
                Column::new("collision_t".into(), self.collision_t),
                Column::new("ref_t".into(), self.ref_t),
                Column::new("ce_iterations".into(), vec![0u64; n]),
                Column::new("final_cost".into(), vec![0.0f64; n]),
                Column::new("file".into(), self.file),
            ],
        )
    }
}
