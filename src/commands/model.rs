//! `mlcp-audit model`: the model card of a model file or of the default model built into the
//! binary (`show`), and the built-in model and card written out as files (`export`).

use super::{Ctx, Outcome};
use anyhow::Context;
use mlcp_model::bundled::export_embedded;
use mlcp_model::ModelSource;
use std::path::PathBuf;

/// Arguments of `mlcp-audit model`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    #[command(subcommand)]
    pub action: ModelAction,
}

/// What to do with a model.
#[derive(Debug, clap::Subcommand)]
pub enum ModelAction {
    /// Print a model's card: feature spec, training data hash, parameters, metrics, threshold and
    /// the command that rebuilds it.
    Show(ShowArgs),
    /// Write the built-in default model and its card (`default.mlcp`, `default.card.md`,
    /// `default.card.json`) into DIR, to start from them or ship them beside the binary.
    Export(ExportArgs),
}

/// Arguments of `mlcp-audit model show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// The model file (default: $MLCP_AUDIT_MODEL if set, else the model built into this binary).
    pub file: Option<PathBuf>,
    /// Print JSON (the card with the model's source and SHA-256) instead of Markdown.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `mlcp-audit model export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The folder to write into (created if missing).
    pub dir: PathBuf,
    /// Replace files that already exist.
    #[arg(long)]
    pub force: bool,
}

pub fn run(ctx: &Ctx, args: &ModelArgs) -> anyhow::Result<Outcome> {
    match &args.action {
        ModelAction::Show(a) => show(a),
        ModelAction::Export(a) => export(ctx, a),
    }
}

fn show(args: &ShowArgs) -> anyhow::Result<Outcome> {
    let source = ModelSource::resolve(args.file.as_deref());
    let loaded = source
        .load()
        .with_context(|| format!("loading the model: {source}"))?;
    if args.json {
        let out = serde_json::json!({
            "source": source.label(),
            "sha256": loaded.sha256,
            "threshold": loaded.model.threshold(),
            "card": loaded.model.card(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "<!-- model: {} (sha256 {}) -->",
            source.label(),
            loaded.sha256
        );
        print!("{}", loaded.model.card().to_markdown());
    }
    Ok(Outcome::CLEAN)
}

fn export(ctx: &Ctx, args: &ExportArgs) -> anyhow::Result<Outcome> {
    let written = export_embedded(&args.dir, args.force)
        .with_context(|| format!("exporting the built-in model to {}", args.dir.display()))?;
    for p in &written {
        ctx.note(format!("wrote {}", p.display()));
    }
    Ok(Outcome::CLEAN)
}
