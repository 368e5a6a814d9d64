//! `mlcp-audit samples`: writes the bundled sample logs — simulator scenarios with known truth
//! (cut-in collisions, near misses, safe traffic, an ego rear-end) as ROS 2 MCAP, highD-style CSV
//! and plain CSV (the MCAP ones on a 400 m curve), plus `truth.csv` with what really happened
//! in each.

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_frame::io::{write, TableFormat};
use mlcp_ingest::highd;
use mlcp_ingest::ros2::bag_writer::{self, WriteOptions};
use mlcp_sim::bend_frame;
use mlcp_sim::scenario::{simulate_scenario, ScenarioKind};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `mlcp-audit samples`.
#[derive(Debug, clap::Args)]
pub struct SamplesArgs {
    /// Output folder (created; existing sample files are overwritten).
    #[arg(short, long, default_value = "sample_logs")]
    pub out: PathBuf,
    /// Base seed; log i of a kind uses seed + i.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// Radius of the curved road the MCAP samples drive (m; `truth.csv`'s `curve_radius_m`, + left).
const SAMPLE_RADIUS_M: f64 = 400.0;

/// The three formats every scenario kind is written in, one log each.
const FORMATS: [&str; 3] = ["mcap", "highd", "csv"];

pub fn run(ctx: &Ctx, args: &SamplesArgs) -> anyhow::Result<Outcome> {
    let mut truth = String::from(
        "log,format,kind,seed,ego_id,collision_t,collision_ids,at_fault,at_fault_id,min_gap_m,cut_in_t,curve_radius_m\n",
    );
    for f in FORMATS {
        std::fs::create_dir_all(args.out.join(f))
            .with_context(|| format!("creating {}", args.out.join(f).display()))?;
    }
    let mut recording = 1u32;
    for (k, kind) in ScenarioKind::ALL.into_iter().enumerate() {
        for (i, fmt) in FORMATS.iter().enumerate() {
            let seed = args.seed + i as u64;
            let mut log = simulate_scenario(kind, seed);
            // The MCAP logs drive a 400 m curve (left and right in turn), the others are straight.
            let radius = (*fmt == "mcap").then_some(if k % 2 == 0 {
                SAMPLE_RADIUS_M
            } else {
                -SAMPLE_RADIUS_M
            });
            if let Some(r) = radius {
                log.frame = bend_frame(&log.frame, 1.0 / r)?;
            }
            let name = format!("{}_{seed}", kind.name());
            let rel = match *fmt {
                "mcap" => {
                    let rel = format!("mcap/{name}.mcap");
                    bag_writer::write(&log.frame, &args.out.join(&rel), &WriteOptions::default())?;
                    rel
                }
                "highd" => {
                    // highD has no ego column: truth.csv names it.
                    let p =
                        highd::write(&log.frame, &args.out.join("highd"), recording, 20.0, 3.5)?;
                    recording += 1;
                    format!(
                        "highd/{}",
                        p.file_name().and_then(|n| n.to_str()).unwrap_or_default()
                    )
                }
                _ => {
                    let rel = format!("csv/{name}.csv");
                    write(&log.frame, &args.out.join(&rel), TableFormat::Csv)
                        .with_context(|| format!("writing {rel}"))?;
                    rel
                }
            };
            let t = &log.truth;
            let opt = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_default();
            let _ = writeln!(
                truth,
                "{rel},{fmt},{},{seed},0,{},{},{},{},{:.3},{},{}",
                kind.name(),
                opt(t.collision_t),
                t.collision_ids
                    .map(|(a, b)| format!("{a}-{b}"))
                    .unwrap_or_default(),
                t.at_fault,
                t.at_fault_id.map(|i| i.to_string()).unwrap_or_default(),
                t.min_gap,
                opt(t.cut_in_t),
                radius.map(|r| format!("{r:.0}")).unwrap_or_default(),
            );
            ctx.note(format!("wrote {}", args.out.join(&rel).display()));
        }
    }
    let p = args.out.join("truth.csv");
    std::fs::write(&p, truth).with_context(|| format!("writing {}", p.display()))?;
    ctx.note(format!("wrote {}", p.display()));
    Ok(Outcome::CLEAN)
}
