//! One module per subcommand, each `run(ctx, args) -> Result<Outcome>`; `cli::dispatch` is the one
//! `match` over them. Commands turn arguments into library calls and render what users read.

pub mod annotate;
pub mod cat;
pub mod convert;
pub mod eval;
pub mod generate;
pub mod inspect;
pub mod ls;
pub mod model;
pub mod query;
pub mod report;
pub mod samples;
pub mod scan;
pub mod scan_shard;
pub mod shell;
pub mod sql;
pub mod train;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// What every command may use: how much to say, whether to draw progress bars.
#[derive(Clone, Debug)]
pub struct Ctx {
    /// 0 quiet, 1 normal, 2+ verbose.
    pub verbosity: u8,
    /// Where progress bars are drawn; log lines and notes are printed above them (the logger
    /// is wrapped by `indicatif_log_bridge` in `main`).
    pub bars: MultiProgress,
}

impl Ctx {
    /// Prints a line on stderr unless quiet (above any progress bar).
    pub fn note(&self, msg: impl AsRef<str>) {
        if self.verbosity >= 1 {
            self.bars.suspend(|| eprintln!("{}", msg.as_ref()));
        }
    }

    /// A progress bar over `len` steps (hidden when quiet or stderr is not a terminal).
    pub fn progress(&self, len: u64, what: &str) -> ProgressBar {
        if self.verbosity == 0 {
            return ProgressBar::hidden();
        }
        // Added before anything is drawn, so that every draw goes through `bars`.
        let pb = self.bars.add(ProgressBar::new(len));
        pb.set_style(
            ProgressStyle::with_template(
                "{msg:>12} [{bar:40.cyan/blue}] {pos}/{len} ({per_sec}, eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        pb.set_message(what.to_string());
        pb
    }
}

/// How a command that did not fail ended; `main` maps it to the exit code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outcome {
    /// Alerts or collisions were found (exit code 3).
    pub findings: bool,
    /// Some inputs could not be read; the rest were processed (exit code 4).
    pub input_errors: bool,
}

impl Outcome {
    /// Success, nothing to flag.
    pub const CLEAN: Outcome = Outcome {
        findings: false,
        input_errors: false,
    };

    /// The process exit code: 4 when inputs failed, else 3 when something was found, else 0.
    pub fn exit_code(self) -> i32 {
        if self.input_errors {
            4
        } else if self.findings {
            3
        } else {
            0
        }
    }
}

/// `--ttc-accel` / `--no-ttc-accel` (clap keeps them apart).
pub fn accel_flag(on: bool, off: bool) -> mlcp_scan::or_ttc::AccelFlag {
    match (on, off) {
        (true, _) => Some(true),
        (_, true) => Some(false),
        _ => None,
    }
}
