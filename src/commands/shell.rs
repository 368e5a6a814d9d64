//! `completions` and `man`: shell completion scripts and manual pages generated from the same
//! clap definitions as `--help`, so they cannot drift from the binary.

use super::{Ctx, Outcome};
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, Args)]
pub struct ManArgs {
    /// Write every page into this folder (created if missing) instead of printing the top one.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

const BIN: &str = "mlcp-audit";

/// Prints the completion script of `cmd` (the CLI's clap definition).
pub fn completions(a: &CompletionsArgs, mut cmd: clap::Command) -> anyhow::Result<Outcome> {
    let mut script = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, BIN, &mut script);
    if a.shell == clap_complete::Shell::Bash {
        script = bash_hyphen_fix(&script);
    }
    std::io::Write::write_all(&mut std::io::stdout(), &script).context("writing the script")?;
    Ok(Outcome::CLEAN)
}

/// clap_complete's bash script spells a hyphenated binary's state two ways (clap issue 6421):
/// the loop over the words builds `mlcp__audit__subcmd__scan`, the case arms test
/// `mlcp__subcmd__audit__subcmd__scan`, so no subcommand's flags would ever complete. The arms
/// are given the loop's spelling.
fn bash_hyphen_fix(script: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(script);
    let arm = BIN.replace('-', "__subcmd__");
    let state = BIN.replace('-', "__");
    text.replace(&arm, &state).into_bytes()
}

/// Prints or writes the manual pages of `cmd` (the CLI's clap definition).
pub fn man(ctx: &Ctx, a: &ManArgs, cmd: clap::Command) -> anyhow::Result<Outcome> {
    match &a.out {
        None => clap_mangen::Man::new(cmd)
            .render(&mut std::io::stdout())
            .context("writing the manual page")?,
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create --out {}", dir.display()))?;
            clap_mangen::generate_to(cmd, dir)
                .with_context(|| format!("writing manual pages into {}", dir.display()))?;
            ctx.note(format!("manual pages in {}", dir.display()));
        }
    }
    Ok(Outcome::CLEAN)
}
