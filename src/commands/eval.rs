//! `mlcp-audit eval`: the paper's experiments on generated data — Table I (forest vs SVM vs TTC
//! and RSS rules), lead time (Fig. 7), rudimentary paths, variant paths — as Markdown, CSV and
//! plots in the output directory; and the transfer experiment (the bundled-simulator model
//! scored with `scan` on the external SUMO corpus, beside the TTC rule).

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_eval::corpus::{self, CorpusFormat, Part};
use mlcp_eval::experiments::{core_vs, lead_time, table1, Lineup};
use mlcp_eval::transfer::{self, Labels, Sweep};
use mlcp_eval::{report, transfer_report};
use mlcp_features::FeatureSpec;
use mlcp_model::dtw_svm::DtwSvmParams;
use mlcp_model::lstm_net::LstmParams;
use mlcp_model::{ForestParams, Mlcp, ModelSource};
use mlcp_scan::Policy;
use mlcp_train::baselines::{RssParams, SvmParams};
use mlcp_train::data::{build_windows, read_paths, PathMeta, PathType, WindowSet};
use std::path::{Path, PathBuf};

/// Which experiment to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Experiment {
    /// Forest vs SVM vs TTC rule vs RSS rule on the grouped test split (Table I).
    Table1,
    /// F1 of each model for lead times X = 1..5 s (Fig. 7).
    LeadTime,
    /// Train on core pairs, count rudimentary paths misclassified.
    Rudimentary,
    /// Train on core pairs, test on variant paths (Table II).
    Variants,
    /// All of the above (not `transfer`).
    All,
    /// The model (`--model`, default the bundled one) and the TTC rule scored with `scan` on
    /// the SUMO corpus (`--corpus`, `--part`): recall ≥ 1 s / ≥ 3 s per family, near misses
    /// alerted, false alerts per hour, and the threshold curve. Needs no `--data`.
    Transfer,
    /// The policy on recorded traffic without a known crash (`--recorded`, `--part`), each
    /// vehicle as the ego: every alert judged from the recorded trajectories (serious conflict
    /// or false alert), false alerts per vehicle-hour per dataset and road type, and a sweep of
    /// the model's threshold against recall on the SUMO corpus (`--corpus`). Needs no `--data`.
    RealTraffic,
}

/// Arguments of `mlcp-audit eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// Directory of generated data (paths.parquet + frames/); every experiment but `transfer`
    /// and `real-traffic`. `table1` takes it more than once and pools the sets' splits.
    #[arg(long, value_name = "DIR")]
    pub data: Vec<PathBuf>,
    /// A trained model to score on Table I's test split beside the freshly fitted models; for
    /// `transfer`, the model to score (default: the bundled one).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// `transfer`: the corpus directory (truth.csv and the logs).
    #[arg(long, value_name = "DIR", default_value = "validation/sumo")]
    pub corpus: PathBuf,
    /// `transfer`: which part of the corpus (final numbers come from `reported` only).
    #[arg(long, value_enum, default_value = "reported")]
    pub part: Part,
    /// `transfer`: read the corpus's CSV or its MCAP files.
    #[arg(long, value_enum, default_value = "csv")]
    pub corpus_format: CorpusFormat,
    /// `transfer`: choose the model's alert threshold on the corpus's validation part (the best
    /// recall ≥ 1 s at or below the TTC rule's near-miss rate there), then score `--part` with
    /// it, instead of the model's stored threshold.
    #[arg(long)]
    pub threshold_from_validation: bool,
    /// `transfer`: score the union of the model (at its stored threshold) and the TTC rule with
    /// this horizon (`scan --or-ttc`); the sweep then moves the model's threshold. Without it
    /// or --model-only, the model's card decides, as in `scan`.
    #[arg(long, value_name = "SECONDS")]
    pub or_ttc: Option<f64>,
    /// `transfer`: score the model alone at its stored threshold, ignoring its card's alert
    /// policy (`scan --model-only`).
    #[arg(long, conflicts_with = "or_ttc")]
    pub model_only: bool,
    /// `transfer`: the TTC rule (beside the model, in its sweep, and in a union) extrapolates
    /// lateral motion for at most this many seconds (`scan --ttc-lateral`; in a union it
    /// replaces the card's policy's cap, `inf`: no cap). Without it, only the card's policy
    /// caps the union's rule; the rule beside the model is uncapped.
    #[arg(long, value_name = "SECONDS")]
    pub ttc_lateral: Option<f64>,
    /// `transfer`: check each alert run's start every R/N seconds back (`scan
    /// --start-substeps`; default 2, 1: off), for every scorer.
    #[arg(long, value_name = "N")]
    pub start_substeps: Option<u32>,
    /// `transfer`: the TTC rule (beside the model, in its sweep, and in a union) extrapolates
    /// accelerations (`scan --ttc-accel`). Without it, only the card's policy does so in the
    /// union; the rule beside the model keeps constant velocities.
    #[arg(long, conflicts_with = "no_ttc_accel")]
    pub ttc_accel: bool,
    /// `transfer`: the card's policy's TTC rule extrapolates at constant velocity.
    #[arg(long)]
    pub no_ttc_accel: bool,
    /// `real-traffic`: the recorded corpus (manifest.csv and one folder per part).
    #[arg(long, value_name = "DIR", default_value = "validation/recorded")]
    pub recorded: PathBuf,
    /// `real-traffic`: the model thresholds of the sweep (comma-separated), each scored on the
    /// recorded part and on the SUMO corpus's reported part (`--corpus`).
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "0.45,0.55,0.65,0.75,0.85"
    )]
    pub sweep: Vec<f64>,
    /// `real-traffic`: no threshold sweep (and no SUMO corpus needed).
    #[arg(long)]
    pub no_sweep: bool,
    /// Which experiment to run.
    #[arg(long, value_enum, default_value = "all")]
    pub experiment: Experiment,
    /// Output directory for the tables and plots.
    #[arg(long, value_name = "DIR", default_value = "reports/eval")]
    pub out: PathBuf,
    /// Trees per forest.
    #[arg(long, default_value_t = 100)]
    pub trees: usize,
    /// Deepest split level per tree.
    #[arg(long, default_value_t = 16)]
    pub max_depth: usize,
    /// Seed for the split and the forests.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// X for Table I, rudimentary and variants (s).
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    pub lead: f64,
    /// Largest lead time of the lead-time experiment (X = 1, 2, ..., this).
    #[arg(long, value_name = "SECONDS", default_value_t = 5)]
    pub max_lead: u32,
    /// Skip the (slow) linfa-backed forests in Table I.
    #[arg(long)]
    pub no_linfa_forests: bool,
    /// Leave the SVM with the DTW kernel out of Table I and the lead-time curve.
    #[arg(long)]
    pub no_dtw_svm: bool,
    /// Leave the LSTM out of Table I and the lead-time curve (builds without the `lstm`
    /// feature always leave it out).
    #[arg(long)]
    pub no_lstm: bool,
    /// `table1` (and `all`'s Table I): score this many grouped splits (split seeds `--seed`,
    /// `--seed` + 1, ...), the counts summed over them, each split's F1 beside (on a
    /// paper-sized set one split's F1 ranges over several hundredths).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub splits: usize,
    /// Every experiment but `transfer` and `real-traffic`: the per-step features the learned
    /// models (forests, SVMs, LSTM) see, comma-separated (e.g.
    /// `rel_x,rel_y,rel_vx,rel_vy,rel_ax,rel_ay`; an unknown name lists them all); default all.
    /// The TTC and RSS rules read the full window.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub learned_features: Option<Vec<String>>,
    /// `table1` and `lead-time`: our forest alerts above the vote share with the best F1 on a
    /// batch-grouped quarter of the training windows (fitted on the rest first, then refitted
    /// on all), not above one half.
    #[arg(long)]
    pub tuned_vote: bool,
}

/// Indices of `names` among the spec's step features; an unknown name is an error listing
/// the known ones.
fn step_columns(spec: &FeatureSpec, names: &[String]) -> anyhow::Result<Vec<usize>> {
    if names.is_empty() || names.iter().any(|n| n.trim().is_empty()) {
        anyhow::bail!("--learned-features: an empty feature name (give names separated by commas, e.g. rel_x,rel_y)");
    }
    if let Some(n) = names
        .iter()
        .enumerate()
        .find_map(|(i, n)| names[..i].iter().any(|m| m.trim() == n.trim()).then_some(n))
    {
        anyhow::bail!("--learned-features names `{}` twice", n.trim());
    }
    names
        .iter()
        .map(|n| {
            spec.step_features
                .iter()
                .position(|f| f == n.trim())
                .with_context(|| {
                    format!(
                        "--learned-features: no step feature `{}` (known: {})",
                        n.trim(),
                        spec.step_features.join(", ")
                    )
                })
        })
        .collect()
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<PathBuf> {
    let p = dir.join(name);
    std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
    Ok(p)
}

/// The feature spec, the models to fit and the model file to score, from the flags.
fn setup(args: &EvalArgs) -> anyhow::Result<(FeatureSpec, Lineup, Option<Mlcp>)> {
    let spec = FeatureSpec::new(args.lead, 2.0, 0.2);
    let forest = ForestParams {
        n_trees: args.trees,
        max_depth: args.max_depth,
        seed: args.seed,
        ..Default::default()
    };
    forest.check()?;
    if args.max_lead == 0 {
        anyhow::bail!("--max-lead must be at least 1");
    }
    let model = match &args.model {
        Some(p) => Some(Mlcp::load(p)?),
        None => None,
    };
    let spec = model
        .as_ref()
        .map_or(spec.clone(), |m| m.spec().with_lead(args.lead));
    let lineup = Lineup {
        forest,
        linfa_backends: !args.no_linfa_forests,
        svm: SvmParams::default(),
        dtw_svm: (!args.no_dtw_svm).then(|| DtwSvmParams {
            seed: args.seed,
            ..Default::default()
        }),
        lstm: (cfg!(feature = "lstm") && !args.no_lstm).then(|| LstmParams {
            seed: args.seed,
            ..Default::default()
        }),
        rss: RssParams::default(),
        learned_features: args
            .learned_features
            .as_deref()
            .map(|n| step_columns(&spec, n))
            .transpose()?,
        tuned_vote: args.tuned_vote,
    };
    if args.splits == 0 {
        anyhow::bail!("--splits must be at least 1");
    }
    if args.splits > 1 && !matches!(args.experiment, Experiment::Table1 | Experiment::All) {
        anyhow::bail!("--splits is for Table I (`--experiment table1` or `all`)");
    }
    if args.tuned_vote
        && matches!(
            args.experiment,
            Experiment::Rudimentary | Experiment::Variants
        )
    {
        anyhow::bail!("--tuned-vote is for `table1` and `lead-time` (rudimentary and variant paths use the majority vote, as the paper)");
    }
    Ok((spec, lineup, model))
}

/// Table I on each `--data` set, pooled.
fn run_table1_sets(ctx: &Ctx, args: &EvalArgs) -> anyhow::Result<Outcome> {
    let (spec, lineup, model) = setup(args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let name = model_label(args);
    // Every set is read and checked before anything is fitted; the same set twice would count
    // its splits twice.
    let mut seen = Vec::with_capacity(args.data.len());
    let mut all_paths = Vec::with_capacity(args.data.len());
    for data in &args.data {
        let canon = std::fs::canonicalize(data)
            .with_context(|| format!("--data {}: cannot open the folder", data.display()))?;
        if seen.contains(&canon) {
            anyhow::bail!("--data {} is given twice", data.display());
        }
        seen.push(canon);
        all_paths.push(read_paths(data)?);
    }
    let mut tables = Vec::with_capacity(args.data.len());
    for (data, paths) in args.data.iter().zip(all_paths) {
        let pb = ctx.progress(paths.len() as u64, "windows");
        let tick = || pb.inc(1);
        let mut sets = build_windows(data, &paths, &spec, &[args.lead], &tick)?;
        pb.finish_and_clear();
        let set = sets.swap_remove(0);
        ctx.note(format!(
            "{}: {} paths, {} windows at X = {} s ({} skipped); Table I on {} split{}",
            data.display(),
            paths.len(),
            set.len(),
            args.lead,
            set.skipped,
            args.splits,
            if args.splits == 1 { "" } else { "s" }
        ));
        tables.push(table1(
            &spec,
            &lineup,
            &paths,
            &set,
            model.as_ref().map(|m| (name.as_str(), m)),
            args.splits,
        )?);
    }
    let t = mlcp_eval::experiments::pool_tables(tables).context("no data sets")?;
    write_table1(args, &t)?;
    ctx.note(format!("reports in {}", args.out.display()));
    Ok(Outcome::CLEAN)
}

pub fn run(ctx: &Ctx, args: &EvalArgs) -> anyhow::Result<Outcome> {
    if args.experiment == Experiment::Transfer {
        return run_transfer(ctx, args);
    }
    if args.experiment == Experiment::RealTraffic {
        return run_real_traffic(ctx, args);
    }
    let data = match args.data.as_slice() {
        [] => anyhow::bail!("--data DIR is required for this experiment"),
        [one] => one.as_path(),
        [..] if args.experiment == Experiment::Table1 => return run_table1_sets(ctx, args),
        [..] => anyhow::bail!("--data more than once is for `--experiment table1` only"),
    };
    let (spec, lineup, model) = setup(args)?;
    let paths = read_paths(data)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let all = args.experiment == Experiment::All;
    let mut leads = vec![args.lead];
    if all || args.experiment == Experiment::LeadTime {
        leads.extend(
            (1..=args.max_lead)
                .map(f64::from)
                .filter(|&x| x != args.lead),
        );
    }
    let pb = ctx.progress(paths.len() as u64, "windows");
    let tick = || pb.inc(1);
    let sets = build_windows(data, &paths, &spec, &leads, &tick)?;
    pb.finish_and_clear();
    let base = &sets[0];
    ctx.note(format!(
        "{} paths, {} windows at X = {} s ({} skipped)",
        paths.len(),
        base.len(),
        args.lead,
        base.skipped
    ));
    if all || args.experiment == Experiment::Table1 {
        run_table1(ctx, args, &spec, &lineup, &paths, base, model.as_ref())?;
    }
    if all || args.experiment == Experiment::LeadTime {
        let mut by_lead: Vec<WindowSet> = sets
            .iter()
            .filter(|s| s.lead_s.fract() == 0.0)
            .cloned()
            .collect();
        by_lead.sort_by(|a, b| a.lead_s.total_cmp(&b.lead_s));
        by_lead.dedup_by(|a, b| a.lead_s == b.lead_s);
        ctx.note("lead time: X = 1..5 s");
        let points = lead_time(&spec, &lineup, &paths, &by_lead)?;
        write(
            &args.out,
            "lead_time.md",
            &report::lead_time_markdown(&points),
        )?;
        let rows: Vec<(f64, &_)> = points
            .iter()
            .flat_map(|p| p.rows.iter().map(move |r| (p.lead_s, r)))
            .collect();
        write(&args.out, "lead_time.csv", &report::rows_csv(&rows))?;
        report::plot_lead_time(&points, &args.out.join("lead_time"))?;
        print!("{}", report::lead_time_markdown(&points));
    }
    if all || args.experiment == Experiment::Rudimentary {
        let r = core_vs(
            &spec,
            &lineup,
            &paths,
            base,
            "rudimentary paths",
            |p: &PathMeta| p.path_type == PathType::Rudimentary,
        )?;
        let md = report::held_out_markdown(
            "Rudimentary paths (RQ3)",
            &r,
            "1 of 520 rudimentary paths misclassified.",
        );
        write(&args.out, "rudimentary.md", &md)?;
        write(&args.out, "rudimentary.csv", &report::held_out_csv(&r))?;
        print!("{md}");
    }
    if all || args.experiment == Experiment::Variants {
        let r = core_vs(
            &spec,
            &lineup,
            &paths,
            base,
            "variant paths",
            |p: &PathMeta| p.path_type.is_variant(),
        )?;
        let md = report::held_out_markdown(
            "Variant paths (RQ4, Table II)",
            &r,
            "recall 0.95, precision 0.99, F1 0.97.",
        );
        write(&args.out, "variants.md", &md)?;
        write(&args.out, "variants.csv", &report::held_out_csv(&r))?;
        print!("{md}");
    }
    ctx.note(format!("reports in {}", args.out.display()));
    Ok(Outcome::CLEAN)
}

fn run_table1(
    ctx: &Ctx,
    args: &EvalArgs,
    spec: &FeatureSpec,
    lineup: &Lineup,
    paths: &[PathMeta],
    set: &WindowSet,
    model: Option<&Mlcp>,
) -> anyhow::Result<()> {
    ctx.note("Table I: fitting forest(s), SVM, TTC rule; RSS rule");
    let name = model_label(args);
    let t = table1(
        spec,
        lineup,
        paths,
        set,
        model.map(|m| (name.as_str(), m)),
        args.splits,
    )?;
    write_table1(args, &t)
}

/// `--model` as Table I names its row.
fn model_label(args: &EvalArgs) -> String {
    args.model
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default()
}

/// Table I as `table1.md` and `table1.csv` in `--out`, and the Markdown on stdout.
fn write_table1(args: &EvalArgs, t: &mlcp_eval::experiments::Table1) -> anyhow::Result<()> {
    let md = report::table1_markdown(t);
    write(&args.out, "table1.md", &md)?;
    let rows: Vec<(f64, &_)> = t.rows.iter().map(|r| (t.lead_s, r)).collect();
    write(&args.out, "table1.csv", &report::rows_csv(&rows))?;
    print!("{md}");
    Ok(())
}

/// The model `--model` names (default the bundled one), scored as `scan` scores it with the
/// policy flags.
struct PolicyScorer {
    source: ModelSource,
    sha256: String,
    scorer: Box<dyn mlcp_scan::WindowScorer>,
    /// `--ttc-lateral` as checked.
    lateral: Option<f64>,
}

fn policy_scorer(args: &EvalArgs) -> anyhow::Result<PolicyScorer> {
    let source = ModelSource::resolve(args.model.as_deref());
    let loaded = source
        .load()
        .with_context(|| format!("loading the model: {source}"))?;
    let policy = Policy::from_flags(args.model_only, args.or_ttc).map_err(anyhow::Error::msg)?;
    let lateral = Policy::check_ttc_lateral(args.ttc_lateral).map_err(anyhow::Error::msg)?;
    let (scorer, _) = policy
        .scorer_with(
            loaded.model,
            lateral,
            super::accel_flag(args.ttc_accel, args.no_ttc_accel),
            None,
        )
        .map_err(anyhow::Error::msg)?;
    Ok(PolicyScorer {
        source,
        sha256: loaded.sha256,
        scorer,
        lateral,
    })
}

fn run_transfer(ctx: &Ctx, args: &EvalArgs) -> anyhow::Result<Outcome> {
    let PolicyScorer {
        source,
        sha256,
        scorer,
        lateral,
    } = policy_scorer(args)?;
    // Checked as `scan` checks it: by the scan settings' own validation.
    let mut settings = mlcp_scan::ScanSettings::default();
    if let Some(n) = args.start_substeps {
        settings.start_substeps = n;
    }
    settings
        .validate()
        .map_err(|e| anyhow::anyhow!("{e} (check --start-substeps)"))?;
    let start_substeps = settings.start_substeps;
    // The TTC rule beside the model is `scan --ttc`'s: capped only by the flag, not by the
    // card's policy.
    let sweep = Sweep {
        start_substeps,
        ttc_accel: args.ttc_accel,
        ttc_lateral_s: Policy::lateral(lateral, None),
        ..Sweep::default()
    };
    let mut threshold = scorer.threshold();
    let scorer = scorer.as_ref();
    let fault = mlcp_fault::FaultConfig::default();
    if args.threshold_from_validation {
        let val = corpus::load(&args.corpus, Part::Validation, args.corpus_format)?;
        threshold = transfer::choose_threshold(&val, scorer, &sweep, &fault)?;
        ctx.note(format!(
            "threshold {threshold:.2} chosen on the {} validation logs",
            val.len()
        ));
    }
    let logs = corpus::load(&args.corpus, args.part, args.corpus_format)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let part = format!("{:?}", args.part).to_lowercase();
    let format = format!("{:?}", args.corpus_format).to_lowercase();
    ctx.note(format!(
        "transfer: {} {part} logs of {} ({format}), model {}",
        logs.len(),
        args.corpus.display(),
        source
    ));
    let name = format!(
        "{} (SHA-256 {sha256}), scored as `{}`",
        source.label(),
        scorer.name()
    );
    let labels = Labels {
        part: &part,
        format: &format,
        model: &name,
    };
    let t = transfer::run(&logs, scorer, threshold, &sweep, &labels, &fault)?;
    let md = transfer_report::markdown(&t);
    write(&args.out, "transfer.md", &md)?;
    write(
        &args.out,
        "transfer.csv",
        &transfer_report::families_csv(&t),
    )?;
    write(
        &args.out,
        "transfer_curve.csv",
        &transfer_report::curve_csv(&t.curve),
    )?;
    let json = serde_json::to_string_pretty(&t).context("cannot serialise the transfer result")?;
    write(&args.out, "transfer.json", &json)?;
    transfer_report::plot_curve(&t, &args.out.join("transfer_curve"))?;
    print!("{md}");
    ctx.note(format!("reports in {}", args.out.display()));
    Ok(Outcome::CLEAN)
}

fn run_real_traffic(ctx: &Ctx, args: &EvalArgs) -> anyhow::Result<Outcome> {
    use mlcp_eval::real_traffic::{self as rt, RealTraffic, SweepPoint};
    let PolicyScorer {
        source,
        sha256,
        scorer,
        ..
    } = policy_scorer(args)?;
    let thresholds: &[f64] = if args.no_sweep { &[] } else { &args.sweep };
    for &p in thresholds {
        if !(0.0..1.0).contains(&p) {
            anyhow::bail!("--sweep {p}: a threshold must be in [0, 1)");
        }
    }
    let scorer = scorer.as_ref();
    let fault = mlcp_fault::FaultConfig::default();
    let scenes = rt::load_manifest(&args.recorded, args.part)?;
    let part = format!("{:?}", args.part).to_lowercase();
    ctx.note(format!(
        "real traffic: {} {part} scenes of {}, scored as `{}`",
        scenes.len(),
        args.recorded.display(),
        scorer.name()
    ));
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let scan = |threshold: Option<f64>, what: &str| {
        let pb = ctx.progress(scenes.len() as u64, what);
        let tick = || pb.inc(1);
        let r = rt::scan_scenes(&scenes, scorer, threshold, &fault, &tick);
        pb.finish_and_clear();
        r
    };
    let results = scan(None, "scenes");
    let mut sweep = Vec::new();
    // The sweep's recall: the SUMO corpus's reported part, scanned as `eval --experiment
    // transfer` scans it.
    let sumo_part = "reported";
    if !thresholds.is_empty() {
        let logs = corpus::load(&args.corpus, Part::Reported, args.corpus_format)?;
        let truths: Vec<_> = logs.iter().map(|l| l.truth.known()).collect();
        for &th in thresholds {
            let rec = scan(Some(th), &format!("scenes at {th:.2}"));
            let all = rt::row("all", &rec, |_| true);
            let settings = mlcp_scan::ScanSettings {
                parallel_pairs: false,
                threshold: Some(th),
                ..Default::default()
            };
            let r = transfer::score(&logs, &truths, scorer, th, &settings, &fault)?;
            sweep.push(SweepPoint {
                threshold: th,
                false_per_vehicle_hour: all.false_per_vehicle_hour.value.unwrap_or(f64::NAN),
                false_alerts: all.false_alerts,
                vehicle_hours: all.vehicle_hours,
                sumo_recall_1s: r.all().recall_1s,
                sumo_collisions: r.all().collisions,
            });
            ctx.note(format!(
                "threshold {th:.2}: {:.2} false alerts per vehicle-hour, SUMO recall >= 1 s {:.3}",
                all.false_per_vehicle_hour.value.unwrap_or(f64::NAN),
                r.all().recall_1s
            ));
        }
    }
    let report = RealTraffic {
        part,
        scorer: scorer.name(),
        model: format!("{} (SHA-256 {sha256})", source.label()),
        threshold: scorer.threshold(),
        rows: rt::rows(&results),
        scenes: results,
        sweep,
        sumo_part: sumo_part.into(),
    };
    let md = rt::markdown(&report);
    write(&args.out, "real_traffic.md", &md)?;
    write(&args.out, "real_traffic.csv", &rt::rows_csv(&report))?;
    write(
        &args.out,
        "real_traffic_alerts.csv",
        &rt::alerts_csv(&report),
    )?;
    let json = serde_json::to_string_pretty(&report)
        .context("cannot serialise the real-traffic result")?;
    write(&args.out, "real_traffic.json", &json)?;
    rt::plot_sweep(&report, &args.out.join("real_traffic_sweep"))?;
    print!("{md}");
    ctx.note(format!("reports in {}", args.out.display()));
    let failed = report.scenes.iter().filter(|s| s.error.is_some()).count();
    Ok(Outcome {
        findings: false,
        input_errors: failed > 0,
    })
}
