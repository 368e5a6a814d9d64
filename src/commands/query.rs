//! `mlcp-audit query`: what happened around one moment of one log — the timeline of the actors
//! around the ego, the MLCP score and when an alert fired, the fault decision, and two
//! counterfactuals (kinematic estimates); console text, `--json`, `--plot`.

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_fault::FaultConfig;
use mlcp_ingest::ReadOptions;
use mlcp_model::{Mlcp, ModelSource};
use mlcp_query::plot::{pre_crash_path, write_plot, write_pre_crash_plot};
use mlcp_query::render::render;
use mlcp_query::{query, QuerySettings, Selection};
use mlcp_scan::Policy;
use mlcp_storage::input::read_location;
use std::path::PathBuf;

/// Arguments of `mlcp-audit query`.
///
/// Choose the moment with exactly one of --at, --collision, --event. Events are numbered as
/// `scan` lists them for this log (the `event` column of the scan report). Exit code 0: nothing
/// found in the window; 3: a collision or an alert in the window.
#[derive(Debug, clap::Args)]
#[command(
    allow_negative_numbers = true,
    group(clap::ArgGroup::new("moment").required(true).args(["at", "collision", "event"]))
)]
pub struct QueryArgs {
    /// The log (MCAP, highD tracks CSV, CommonRoad XML, canonical CSV/Parquet).
    /// A local path or one object in storage (`s3://bucket/key`, `gs://…`, `az://…`, `https://…`).
    #[arg(value_name = "LOCATION")]
    pub log: String,
    /// The moment: seconds since the log's first sample.
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// The moment: the Nth detected collision (from 1, in time order).
    #[arg(long, value_name = "N")]
    pub collision: Option<usize>,
    /// The moment: event N of the log's scan (from 1, as `scan` numbers them).
    #[arg(long, value_name = "N")]
    pub event: Option<usize>,
    /// Seconds of timeline before the moment.
    #[arg(long, default_value_t = 5.0, value_name = "S")]
    pub before: f64,
    /// Seconds of timeline after the moment.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub after: f64,
    /// Only this actor (default: every actor near the ego; the collision partner first).
    #[arg(long, value_name = "ID")]
    pub actor: Option<u64>,
    /// The actor whose point of view (default: the log's ego).
    #[arg(long, value_name = "ID")]
    pub ego: Option<u64>,
    /// The MLCP model file (default: $MLCP_AUDIT_MODEL if set, else the default model built into
    /// this binary; `mlcp-audit model show` prints its card).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Alert threshold on the model's score in [0, 1]: alert when the score is strictly above it,
    /// as with the model's stored threshold (default: the stored one, or the one the card's
    /// alert policy gives the model within the union). With a union it moves the model's
    /// threshold inside it (below 1); for the model alone at P add --model-only.
    #[arg(long, value_name = "P")]
    pub threshold: Option<f64>,
    /// Alert with the model alone at its stored threshold (or --threshold), ignoring its card's
    /// alert policy
    /// (the bundled model's is the model or the time-to-collision rule, as in `scan`).
    #[arg(long, conflicts_with = "or_ttc")]
    pub model_only: bool,
    /// Alert where the model (at its stored threshold, or --threshold) or the time-to-collision
    /// rule with this horizon does (`scan --or-ttc`).
    #[arg(long, value_name = "SECONDS")]
    pub or_ttc: Option<f64>,
    /// The union's time-to-collision rule extrapolates lateral motion for at most this many
    /// seconds (`scan --ttc-lateral`; it replaces the card's policy's cap, `inf`: no cap).
    #[arg(long, value_name = "SECONDS", conflicts_with = "model_only")]
    pub ttc_lateral: Option<f64>,
    /// The union's time-to-collision rule extrapolates accelerations (`scan --ttc-accel`; the
    /// bundled card's policy does so already).
    #[arg(long, conflicts_with_all = ["model_only", "no_ttc_accel"])]
    pub ttc_accel: bool,
    /// The card's policy's time-to-collision rule extrapolates at constant velocity (`scan
    /// --no-ttc-accel`).
    #[arg(long, conflicts_with = "model_only")]
    pub no_ttc_accel: bool,
    /// Print the answer as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also draw score, gap and TTC over a bird's-eye view to FILE.png or FILE.svg.
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Counterfactual braking deceleration, m/s² (default: a_min_brake of the fault config, 4).
    #[arg(long, value_name = "A")]
    pub brake_decel: Option<f64>,
    /// Counterfactual reaction delay after the alert, s (default: the response time ρ, 0.5).
    #[arg(long, value_name = "S")]
    pub brake_delay: Option<f64>,
    /// Skip both counterfactuals.
    #[arg(long)]
    pub no_counterfactual: bool,
    /// Seed of the counterfactual perturbation search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fault-rule parameters (TOML; see configs/fault.toml).
    #[arg(long, value_name = "FILE")]
    pub fault_config: Option<PathBuf>,
}

fn selection(args: &QueryArgs) -> anyhow::Result<Selection> {
    match (args.at, args.collision, args.event) {
        (Some(t), None, None) => Ok(Selection::At(t)),
        (None, Some(n), None) => Ok(Selection::Collision(n)),
        (None, None, Some(n)) => Ok(Selection::Event(n)),
        _ => anyhow::bail!("choose the moment with exactly one of --at, --collision, --event"),
    }
}

fn load_model(path: Option<&PathBuf>) -> anyhow::Result<Mlcp> {
    let source = ModelSource::resolve(path.map(PathBuf::as_path));
    let loaded = source
        .load()
        .with_context(|| format!("loading the model: {source}"))?;
    Ok(loaded.model)
}

pub fn run(ctx: &Ctx, args: &QueryArgs) -> anyhow::Result<Outcome> {
    let fault = match &args.fault_config {
        Some(p) => FaultConfig::load(p)?,
        None => FaultConfig::default(),
    };
    let mut s = QuerySettings::new(selection(args)?, fault);
    s.before_s = args.before;
    s.after_s = args.after;
    s.actor = args.actor;
    s.ego = args.ego;
    s.scan.threshold = args.threshold;
    s.brake_decel_mps2 = args.brake_decel.unwrap_or(s.brake_decel_mps2);
    s.brake_delay_s = args.brake_delay.unwrap_or(s.brake_delay_s);
    s.counterfactuals = !args.no_counterfactual;
    s.seed = args.seed;
    s.validate()?;
    if let Some(p) = &args.plot {
        let ext = p
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        anyhow::ensure!(
            matches!(ext.as_deref(), Some("png" | "svg")),
            "--plot {}: the file name must end in .png or .svg",
            p.display()
        );
    }
    let policy = Policy::from_flags(args.model_only, args.or_ttc).map_err(anyhow::Error::msg)?;
    let lateral = Policy::check_ttc_lateral(args.ttc_lateral).map_err(anyhow::Error::msg)?;
    let (scorer, _) = policy
        .scorer_with(
            load_model(args.model.as_ref())?,
            lateral,
            super::accel_flag(args.ttc_accel, args.no_ttc_accel),
            args.threshold,
        )
        .map_err(anyhow::Error::msg)?;
    let opts = ReadOptions {
        ego_id: args.ego,
        ..ReadOptions::default()
    };
    let log = read_location(&args.log, &opts).context("reading the log")?;
    let report = query(&log.frame, &args.log.to_string(), scorer.as_ref(), &s)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", render(&report));
    }
    if let Some(p) = &args.plot {
        write_plot(&report, p)?;
        ctx.note(format!("plot in {}", p.display()));
        if let Some(rec) = &report.pre_crash {
            let pc = pre_crash_path(p);
            let title = format!(
                "{}: the {:.0} s before the impact at {:.2} s",
                report.log, rec.record_s, rec.impact_t
            );
            write_pre_crash_plot(rec, &title, &pc)?;
            ctx.note(format!("pre-crash record plot in {}", pc.display()));
        }
    }
    Ok(Outcome {
        findings: report.collision.is_some() || !report.events.is_empty(),
        input_errors: false,
    })
}
