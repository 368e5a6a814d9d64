//! `mlcp-audit train`: windows from generated data → grouped split → random forest → conformal
//! alert threshold → model file + model card (Markdown and JSON beside it).

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_features::{FeatureSpec, STEP_FEATURES};
use mlcp_model::card::{SlidingNegatives, SlidingPositives};
use mlcp_model::{Backend, ForestParams, Mlcp};
use mlcp_train::data::{
    add_to_train_part, condition_paths, data_hash, read_paths, sliding_negatives, windows_from,
    windows_of_label, WindowSet,
};
use mlcp_train::seq_training::{train_family, Family};
use mlcp_train::split::Part;
use mlcp_train::training::{split_windows, TrainConfig, DEFAULT_FRACTIONS};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Arguments of `mlcp-audit train`.
///
/// Reads DIR/paths.parquet and DIR/frames/*.parquet (as written by `mlcp-audit generate`), builds
/// one window per path ending --lead seconds before its reference time, splits the windows by
/// batch into train/calibration/test, fits the forest, and picks the alert threshold that bounds
/// the false-alert rate on calibration negatives at --alert-fpr.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Directory of generated data (paths.parquet + frames/).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Where to write the model; the card goes beside it as NAME.card.md and NAME.card.json.
    #[arg(long, value_name = "FILE", default_value = "models/mlcp.mlcp")]
    pub out: PathBuf,
    /// TOML file with forest hyperparameters (keys as the flags, with underscores); flags win.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Number of trees [default: 100].
    #[arg(long)]
    pub trees: Option<usize>,
    /// Deepest split level per tree [default: 16].
    #[arg(long)]
    pub max_depth: Option<usize>,
    /// Fewest windows in a leaf [default: 1].
    #[arg(long)]
    pub min_samples_leaf: Option<u32>,
    /// Features tried per split [default: ceil(sqrt(features))].
    #[arg(long)]
    pub mtry: Option<usize>,
    /// Tree learner [default: cart].
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Seed for the split, the bootstrap and the feature draws [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// X: seconds between the window's end and the (potential) collision.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    pub lead: f64,
    /// Y: seconds the window spans.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0)]
    pub window: f64,
    /// R: seconds between window steps.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.2)]
    pub step: f64,
    /// False-alert rate on negative windows the stored threshold bounds (α).
    #[arg(long, value_name = "RATE", default_value_t = 0.01)]
    pub alert_fpr: f64,
    /// Which detector: the random forest, the SVM with a DTW kernel, or the LSTM (training an
    /// LSTM needs a build with `--features lstm`; every build loads all three).
    #[arg(long, value_enum, default_value = "forest")]
    pub family: Family,
    /// LSTM only: hidden units [default: 32].
    #[arg(long, value_name = "N")]
    pub lstm_hidden: Option<usize>,
    /// LSTM only: most training epochs; it stops earlier when the early-stopping loss has not
    /// improved for 15 epochs [default: 150].
    #[arg(long, value_name = "N")]
    pub lstm_epochs: Option<usize>,
    /// Leave late avoiders out of the train and calibration parts (not the test part): near
    /// misses (closest approach under 1 m) whose ego first brakes only after the window ends,
    /// so that up to then they are their own collision twins (docs/, "late avoiders").
    #[arg(long)]
    pub drop_late_avoiders: bool,
    /// Forest only: set the alert threshold on out-of-fold scores of all negatives of the
    /// train and calibration parts, over K batch-grouped folds (cross-conformal; K more
    /// forest fits), instead of on the calibration part alone.
    #[arg(long, value_name = "K")]
    pub threshold_folds: Option<usize>,
    /// Forest only: set these per-step features (comma-separated names, as in the card's
    /// feature list, e.g. room_left,room_right) to 0 in every window before the split, so the
    /// forest never splits on them: an ablation. The card records them.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub ablate: Vec<String>,
    /// Forest only: add to the train part, from every path without a collision, negative
    /// windows ending every S seconds (a whole number of --step) over the whole path (the ego
    /// with every other vehicle, wherever `scan` would score them), not
    /// only the one at the path's reference time. Calibration and test keep one window per
    /// path; with --threshold-folds the out-of-fold pool includes them (it holds every
    /// negative of the train and calibration parts). Not with --drop-late-avoiders.
    #[arg(long, value_name = "S")]
    pub sliding_negatives: Option<f64>,
    /// Forest only: add to the train part, from every path with a collision, the positive
    /// windows ending X + R, X + 2R, … up to X + H seconds before contact (H a whole number of
    /// --step; X = --lead, R = --step), not only the one ending X before it: the collision is
    /// then X to X + H seconds after the window's end. Calibration and test keep one window per
    /// path at X, so the card's metrics and threshold mean what they mean without the flag.
    #[arg(long, value_name = "H")]
    pub sliding_positives: Option<f64>,
    /// Forest only: store P (in [0, 1)) as the alert threshold instead of the conformal one,
    /// for a threshold chosen outside training (e.g. on validation logs from another
    /// simulator). The card says so, with the conformal threshold it replaces and the
    /// false-alert rates observed at P; --alert-fpr then bounds nothing.
    #[arg(long, value_name = "P")]
    pub threshold: Option<f64>,
    /// Store a default alert policy on the card: `scan`, `query` and `eval --experiment
    /// transfer` then alert where the model's score is above --or-ttc-threshold or the
    /// time-to-collision rule with this horizon fires, unless given `--model-only`. For a policy
    /// chosen outside training (e.g. on validation logs); needs --or-ttc-threshold.
    #[arg(long, value_name = "SECONDS", requires = "or_ttc_threshold")]
    pub or_ttc: Option<f64>,
    /// With --or-ttc: the model's threshold within the union (alert when its score is strictly
    /// above P); the model alone keeps the stored threshold.
    #[arg(long, value_name = "P", requires = "or_ttc")]
    pub or_ttc_threshold: Option<f64>,
    /// With --or-ttc: the policy's TTC rule extrapolates the other's motion across the ego's
    /// heading for at most this many seconds of its horizon (`scan --ttc-lateral`, which
    /// replaces it at scan time).
    #[arg(long, value_name = "SECONDS", requires = "or_ttc")]
    pub or_ttc_lateral: Option<f64>,
    /// With --or-ttc: the policy's TTC rule extrapolates each vehicle with its acceleration
    /// along its path, not at constant velocity (`scan --ttc-accel`; `scan --no-ttc-accel`
    /// sets it aside).
    #[arg(long, requires = "or_ttc")]
    pub or_ttc_accel: bool,
}

/// Hyperparameters a `--config` TOML file may set.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    trees: Option<usize>,
    max_depth: Option<usize>,
    min_samples_leaf: Option<u32>,
    mtry: Option<usize>,
    backend: Option<Backend>,
    seed: Option<u64>,
    feature_proportion: Option<f64>,
}

/// Resolves flags over the config file over the defaults.
pub fn forest_params(args: &TrainArgs) -> anyhow::Result<ForestParams> {
    let cfg: ConfigFile = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read --config {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("invalid --config {}", p.display()))?
        }
        None => ConfigFile::default(),
    };
    let d = ForestParams::default();
    let p = ForestParams {
        n_trees: args.trees.or(cfg.trees).unwrap_or(d.n_trees),
        max_depth: args.max_depth.or(cfg.max_depth).unwrap_or(d.max_depth),
        min_samples_leaf: args
            .min_samples_leaf
            .or(cfg.min_samples_leaf)
            .unwrap_or(d.min_samples_leaf),
        mtry: args.mtry.or(cfg.mtry).or(d.mtry),
        feature_proportion: cfg.feature_proportion.unwrap_or(d.feature_proportion),
        seed: args.seed.or(cfg.seed).unwrap_or(d.seed),
        backend: args.backend.or(cfg.backend).unwrap_or(d.backend),
    };
    p.check()?;
    Ok(p)
}

/// The command line that reproduces a model with these resolved settings.
/// The alert-policy flags as given (` --or-ttc S --or-ttc-threshold P [--or-ttc-lateral L]
/// [--or-ttc-accel]`, each only when set): for the card's command and its policy's method.
fn or_ttc_flags(args: &TrainArgs) -> String {
    let mut c = String::new();
    if let Some(s) = args.or_ttc {
        c.push_str(&format!(" --or-ttc {s}"));
    }
    if let Some(p) = args.or_ttc_threshold {
        c.push_str(&format!(" --or-ttc-threshold {p}"));
    }
    if let Some(l) = args.or_ttc_lateral {
        c.push_str(&format!(" --or-ttc-lateral {l}"));
    }
    if args.or_ttc_accel {
        c.push_str(" --or-ttc-accel");
    }
    c
}

fn reproduce_command(args: &TrainArgs, p: &ForestParams) -> String {
    let backend = match p.backend {
        Backend::Cart => "cart",
        Backend::LinfaTrees => "linfa-trees",
        Backend::LinfaEnsemble => "linfa-ensemble",
    };
    let mut c = format!(
        "mlcp-audit train --data {} --out {} --trees {} --max-depth {} --min-samples-leaf {} --backend {backend} --seed {} --lead {} --window {} --step {} --alert-fpr {}",
        args.data.display(), args.out.display(), p.n_trees, p.max_depth, p.min_samples_leaf,
        p.seed, args.lead, args.window, args.step, args.alert_fpr
    );
    if let Some(m) = p.mtry {
        c.push_str(&format!(" --mtry {m}"));
    }
    if let Some(cfg) = &args.config {
        c.push_str(&format!(" --config {}", cfg.display()));
    }
    if args.family != Family::Forest {
        c.push_str(&format!(" --family {}", args.family.as_str()));
    }
    if let Some(h) = args.lstm_hidden {
        c.push_str(&format!(" --lstm-hidden {h}"));
    }
    if let Some(e) = args.lstm_epochs {
        c.push_str(&format!(" --lstm-epochs {e}"));
    }
    if args.drop_late_avoiders {
        c.push_str(" --drop-late-avoiders");
    }
    if let Some(k) = args.threshold_folds {
        c.push_str(&format!(" --threshold-folds {k}"));
    }
    if let Some(sv) = args.sliding_negatives {
        c.push_str(&format!(" --sliding-negatives {sv}"));
    }
    if let Some(h) = args.sliding_positives {
        c.push_str(&format!(" --sliding-positives {h}"));
    }
    if let Some(p) = args.threshold {
        c.push_str(&format!(" --threshold {p}"));
    }
    c.push_str(&or_ttc_flags(args));
    if !args.ablate.is_empty() {
        let names: Vec<&str> = args.ablate.iter().map(|n| n.trim()).collect();
        c.push_str(&format!(" --ablate {}", names.join(",")));
    }
    c
}

/// The step-feature columns `--ablate` names, in [`STEP_FEATURES`] order; an unknown or
/// repeated name is an error that lists the valid ones.
pub fn ablate_columns(names: &[String]) -> anyhow::Result<Vec<usize>> {
    let mut cols = Vec::with_capacity(names.len());
    for n in names {
        let n = n.trim();
        let Some(j) = STEP_FEATURES.iter().position(|f| *f == n) else {
            anyhow::bail!(
                "--ablate: no per-step feature is called {n:?}; the features are {}",
                STEP_FEATURES.join(", ")
            );
        };
        if cols.contains(&j) {
            anyhow::bail!("--ablate names {n:?} twice");
        }
        cols.push(j);
    }
    if cols.len() == STEP_FEATURES.len() {
        anyhow::bail!("--ablate names every feature: nothing would be left to learn from");
    }
    cols.sort_unstable();
    Ok(cols)
}

/// `--lstm-hidden` / `--lstm-epochs` go with `--family lstm` only and are at least 1;
/// `--threshold-folds` goes with the forest only and is at least 2; `--sliding-negatives` and
/// `--sliding-positives` go with the forest only and are positive whole numbers of `--step`.
fn check_family_flags(args: &TrainArgs) -> anyhow::Result<()> {
    for (flag, v) in [
        ("--lstm-hidden", args.lstm_hidden),
        ("--lstm-epochs", args.lstm_epochs),
    ] {
        match v {
            Some(_) if args.family != Family::Lstm => anyhow::bail!(
                "{flag} is an LSTM setting: it needs --family lstm (not --family {})",
                args.family.as_str()
            ),
            Some(0) => anyhow::bail!("{flag} must be at least 1"),
            _ => {}
        }
    }
    match args.threshold_folds {
        Some(_) if args.family != Family::Forest => anyhow::bail!(
            "--threshold-folds is a forest setting (not --family {})",
            args.family.as_str()
        ),
        Some(k) if k < 2 => anyhow::bail!("--threshold-folds must be at least 2, got {k}"),
        _ => {}
    }
    match args.threshold {
        Some(_) if args.family != Family::Forest => anyhow::bail!(
            "--threshold is a forest setting (not --family {})",
            args.family.as_str()
        ),
        Some(p) if !(0.0..1.0).contains(&p) => {
            anyhow::bail!("--threshold must be a vote share in [0, 1), got {p}")
        }
        _ => {}
    }
    if let Some(s) = args.or_ttc {
        mlcp_scan::or_ttc::horizon("--or-ttc", s).map_err(anyhow::Error::msg)?;
    }
    if let Some(p) = args.or_ttc_threshold {
        if !(0.0..1.0).contains(&p) {
            anyhow::bail!("--or-ttc-threshold must be a score in [0, 1), got {p}");
        }
    }
    if let Some(l) = args.or_ttc_lateral {
        if !(l.is_finite() && l >= 0.0) {
            anyhow::bail!(
                "--or-ttc-lateral must be a non-negative number of seconds, got {l} (leave it \
                 out for no cap)"
            );
        }
    }
    for (flag, v) in [
        ("--sliding-negatives", args.sliding_negatives),
        ("--sliding-positives", args.sliding_positives),
    ] {
        match v {
            Some(_) if args.family != Family::Forest => anyhow::bail!(
                "{flag} is a forest setting (not --family {})",
                args.family.as_str()
            ),
            Some(s) if !(s.is_finite() && s > 0.0) => {
                anyhow::bail!("{flag} must be a positive number of seconds, got {s}")
            }
            Some(s) if ((s / args.step).round() * args.step - s).abs() > 1e-9 || s < args.step => {
                anyhow::bail!(
                    "{flag} {s} must be a whole number of window steps (--step {})",
                    args.step
                )
            }
            _ => {}
        }
    }
    if args.sliding_negatives.is_some() && args.drop_late_avoiders {
        anyhow::bail!(
            "--sliding-negatives cannot be combined with --drop-late-avoiders: the sliding windows of a late avoider's path would put back the windows that flag leaves out"
        );
    }
    if !args.ablate.is_empty() && args.family != Family::Forest {
        anyhow::bail!(
            "--ablate is a forest setting (not --family {})",
            args.family.as_str()
        );
    }
    Ok(())
}

/// `NAME.card.md` / `NAME.card.json` beside the model.
pub fn card_paths(model: &Path) -> (PathBuf, PathBuf) {
    let stem = model
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    let dir = model.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}.card.md")),
        dir.join(format!("{stem}.card.json")),
    )
}

/// Writes the model and its card files.
pub fn write_model(model: &Mlcp, out: &Path) -> anyhow::Result<()> {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    model.save(out)?;
    let (md, json) = card_paths(out);
    std::fs::write(&md, model.card().to_markdown())
        .with_context(|| format!("cannot write {}", md.display()))?;
    std::fs::write(&json, serde_json::to_vec_pretty(model.card())?)
        .with_context(|| format!("cannot write {}", json.display()))?;
    Ok(())
}

pub fn run(ctx: &Ctx, args: &TrainArgs) -> anyhow::Result<Outcome> {
    let params = forest_params(args)?;
    check_family_flags(args)?;
    let ablated = ablate_columns(&args.ablate)?;
    let spec = FeatureSpec::new(args.lead, args.window, args.step);
    spec.validate().context("invalid --lead/--window/--step")?;
    let paths = read_paths(&args.data)?;
    ctx.note(format!("{} paths in {}", paths.len(), args.data.display()));
    // Each frame is read and conditioned once, for the windows and any sliding ones.
    let pb = ctx.progress(paths.len() as u64, "reading and conditioning frames");
    let tick = || pb.inc(1);
    let conditioned = condition_paths(&args.data, &paths, &tick)?;
    pb.finish_and_clear();
    let mut sets = windows_from(&conditioned, &args.data, &paths, &spec, &[args.lead])?;
    sets[0].ablate(&ablated, STEP_FEATURES.len());
    let set = &sets[0];
    if set.is_empty() {
        anyhow::bail!(
            "no path has a window inside its tracks at --lead {} --window {} ({} skipped); are the lead and window longer than the paths?",
            args.lead, args.window, set.skipped
        );
    }
    ctx.note(format!(
        "{} windows of {} features (X = {} s); {} paths skipped (window outside a track)",
        set.len(),
        set.n_features,
        args.lead,
        set.skipped
    ));
    let hash = data_hash(&args.data, &paths)?;
    let parts = split_windows(&paths, set, DEFAULT_FRACTIONS, params.seed);
    let kept;
    let (set, parts) = if args.drop_late_avoiders {
        let keep = |i: usize| !(set.is_late_avoider(i) && parts[i] != Part::Test);
        let dropped = (0..set.len()).filter(|&i| !keep(i)).count();
        let in_test = (0..set.len())
            .filter(|&i| set.is_late_avoider(i) && parts[i] == Part::Test)
            .count();
        ctx.note(format!(
            "{dropped} late-avoider windows left out of the train and calibration parts ({in_test} kept in the test part)"
        ));
        let p: Vec<Part> = (0..set.len())
            .filter(|&i| keep(i))
            .map(|i| parts[i])
            .collect();
        kept = set.subset(keep);
        (&kept, p)
    } else {
        (set, parts)
    };
    let with_sliding;
    let mut sliding = None;
    let (set, parts) = match args.sliding_negatives {
        Some(every) => {
            let mut extra = sliding_negatives(&conditioned, &args.data, &paths, &spec, every)?;
            extra.ablate(&ablated, STEP_FEATURES.len());
            // Only the batches of the train part: calibration and test keep one window per path.
            let (all, p, kept) = add_to_train_part(set, &parts, &extra, &paths);
            ctx.note(format!(
                "{kept} sliding negative windows (every {every} s) added to the train part"
            ));
            sliding = Some(SlidingNegatives {
                every_s: every,
                windows: kept,
            });
            with_sliding = all;
            (&with_sliding, p)
        }
        None => (set, parts),
    };
    let with_positives;
    let mut sliding_pos = None;
    let (set, parts) = match args.sliding_positives {
        Some(h) => {
            let n = (h / args.step).round() as usize;
            let leads: Vec<f64> = (1..=n).map(|k| args.lead + k as f64 * args.step).collect();
            // The collision paths only: the others give no positive window.
            let sets = windows_of_label(&conditioned, &args.data, &paths, &spec, &leads, 1)?;
            let mut extra = WindowSet {
                lead_s: args.lead,
                n_features: set.n_features,
                ..Default::default()
            };
            for mut s in sets {
                s.ablate(&ablated, STEP_FEATURES.len());
                extra.append(&s.subset(|i| s.y[i] == 1));
            }
            let (all, p, kept) = add_to_train_part(set, &parts, &extra, &paths);
            ctx.note(format!(
                "{kept} sliding positive windows (ending up to {} s before contact) added to the train part",
                args.lead + h
            ));
            sliding_pos = Some(SlidingPositives {
                up_to_s: h,
                windows: kept,
            });
            with_positives = all;
            (&with_positives, p)
        }
        None => (set, parts),
    };
    drop(conditioned);
    let name = args
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let cfg = TrainConfig {
        name,
        spec,
        params: params.clone(),
        alert_fpr: args.alert_fpr,
        fractions: DEFAULT_FRACTIONS,
        command: reproduce_command(args, &params),
        data_dir: args.data.display().to_string(),
        data_hash: hash,
        lstm_hidden: args.lstm_hidden,
        lstm_epochs: args.lstm_epochs,
        threshold_folds: args.threshold_folds,
        fixed_threshold: args.threshold,
        ablated: ablated
            .iter()
            .map(|&j| STEP_FEATURES[j].to_string())
            .collect(),
        sliding,
        sliding_positives: sliding_pos,
        alert_policy: args
            .or_ttc
            .zip(args.or_ttc_threshold)
            .map(|(ttc_s, threshold)| mlcp_model::card::AlertPolicy {
                ttc_s,
                threshold,
                ttc_lateral_s: args.or_ttc_lateral,
                ttc_accel: args.or_ttc_accel,
                method: format!(
                    "given by `train{}`, chosen outside training (e.g. on validation logs)",
                    or_ttc_flags(args)
                ),
            }),
        recipe: mlcp_train::recipe::family_sample_hash(&args.data)?.map(|(sha, n)| {
            mlcp_train::recipe::Recipe {
                rebuild: mlcp_train::recipe::REBUILD_COMMAND.into(),
                generate: String::new(),
                family_sample_sha256: sha,
                family_paths: n,
            }
        }),
    };
    ctx.note(match args.family {
        Family::Forest => format!("training {} trees ({:?})", params.n_trees, params.backend),
        f => format!("training the {} detector", f.as_str()),
    });
    let model = train_family(args.family, &cfg, &paths, set, &parts)?;
    write_model(&model, &args.out)?;
    let c = model.card();
    let m = &c.metrics.test_majority;
    let t = &c.metrics.test_at_threshold;
    println!(
        "model {} ({}, {} trees, {} nodes, trained in {:.3} s)\n\
         test (majority vote): recall {:.3} precision {:.3} F1 {:.3} balanced acc. {:.3} ROC-AUC {:.3}  [TP {} FP {} TN {} FN {}]\n\
         test (alert when score > {:.3}, false-alert bound {}): recall {:.3} precision {:.3} F1 {:.3} false-alert rate {:.4}",
        args.out.display(), model.family(), c.metrics.n_trees, c.metrics.n_nodes, c.metrics.train_time_s,
        m.recall, m.precision, m.f1, m.balanced_accuracy, m.roc_auc, m.tp, m.fp, m.tn, m.fn_,
        model.threshold(), args.alert_fpr, t.recall, t.precision, t.f1, t.false_alert_rate()
    );
    let (md, _) = card_paths(&args.out);
    ctx.note(format!("card: {}", md.display()));
    Ok(Outcome::CLEAN)
}
