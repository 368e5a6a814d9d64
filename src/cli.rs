//! The command line: global flags and one `Args` struct per subcommand (clap derive; the doc
//! comments are the `--help` text).

use crate::commands::{self, Ctx, Outcome};
use clap::{CommandFactory, Parser, Subcommand};

/// Offline forensic analysis of autonomous-vehicle logs with machine-learned correctness
/// properties (MLCPs): how risky does a vehicle drive, was a collision imminent before it
/// happened, and who was at fault.
///
/// Typical use: `mlcp-audit scan logs/` scans every log under `logs/` with the bundled model.
///
/// Exit codes: 0 success and nothing found; 1 failure; 2 usage error; 3 finished and found
/// alerts or collisions; 4 finished, but some inputs could not be read (they are listed).
#[derive(Debug, Parser)]
#[command(
    name = "mlcp-audit",
    version,
    about,
    long_about,
    propagate_version = true
)]
pub struct Cli {
    /// More detail on stderr (-v: info, -vv: debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Only errors on stderr; no progress bars.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe logs: format, duration, sample rate and gaps per actor, actors, topics.
    Inspect(commands::inspect::InspectArgs),
    /// Convert one log to a canonical frame as Parquet or CSV, cut by time and actors.
    Convert(commands::convert::ConvertArgs),
    /// Generate MLCP training data with the bundled simulator and HybridPair cross-entropy search.
    Generate(commands::generate::GenerateArgs),
    /// Train an MLCP (random forest) on generated data and write the model and its card.
    Train(commands::train::TrainArgs),
    /// Evaluate MLCPs against baselines and run the paper's experiments.
    Eval(commands::eval::EvalArgs),
    /// Scan logs for imminent-collision windows and collisions, and attribute fault.
    Scan(commands::scan::ScanArgs),
    /// Write the bundled sample logs (simulated scenarios with known truth) in every format.
    Samples(commands::samples::SamplesArgs),
    /// Risk report over scan results: exposure, rates with 95 % CIs, severity, fault, plots, HTML.
    Report(commands::report::ReportArgs),
    /// Query scan outputs with SQL: tables `events`, `logs` and `frames`.
    Sql(commands::sql::SqlArgs),
    /// Ask what happened around one moment of a log: timeline, alert, fault, counterfactuals.
    ///
    /// The moment: --at T, the Nth collision in time order, or event N as `scan` numbers the
    /// log's events (an alert's moment is the collision it preceded, else its last window + X).
    /// Counterfactuals are kinematic estimates. Exit code 0: nothing in the window; 3: a
    /// collision or an alert in the window.
    Query(commands::query::QueryArgs),
    /// The model built into the binary (the default for `scan` and `query`) and model cards:
    /// `model show [FILE]` prints a card, `model export DIR` writes the built-in model and card.
    Model(commands::model::ModelArgs),
    /// Print every message of ROS 2 topics of an MCAP file, decoded with the file's own schemas.
    ///
    /// One line per message in file order: log time (ns), topic, type and the message as JSON;
    /// `--json` gives one JSON object per line (topic, log_time, publish_time, sequence,
    /// message). NaN and infinities are the strings "nan", "inf", "-inf".
    Cat(commands::cat::CatArgs),
    /// List the inputs under files, folders and object-store prefixes as `scan` takes them
    /// (optionally one `--shard I/N`), without reading them: one line per input, or JSON lines.
    Ls(commands::ls::LsArgs),
    /// Write a copy of an MCAP log with a scan's findings as Foxglove channels.
    ///
    /// Every record of the log is copied unchanged; three JSON channels are added:
    /// /mlcp_audit/events (foxglove.Log: one line per alert and collision, with the fault),
    /// /mlcp_audit/state (the pair's state clear/alert/collision and score, for the State
    /// Transitions and Plot panels) and /mlcp_audit/boxes (foxglove.SceneUpdate: both vehicles'
    /// boxes coloured by that state, in frame `world`).
    Annotate(commands::annotate::AnnotateArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    ///
    /// e.g. `mlcp-audit completions bash > ~/.local/share/bash-completion/completions/mlcp-audit`.
    Completions(commands::shell::CompletionsArgs),
    /// Write the manual pages (roff): `mlcp-audit.1` and one `mlcp-audit-COMMAND.1` per command.
    ///
    /// Without `--out`, prints `mlcp-audit.1` on stdout (`mlcp-audit man | man -l -`).
    Man(commands::shell::ManArgs),
}

impl Ctx {
    /// The context the global flags ask for.
    pub fn from_cli(cli: &Cli) -> Self {
        Ctx {
            verbosity: if cli.quiet { 0 } else { 1 + cli.verbose },
            bars: indicatif::MultiProgress::new(),
        }
    }
}

/// Runs the chosen subcommand.
pub fn dispatch(ctx: &Ctx, command: &Command) -> anyhow::Result<Outcome> {
    match command {
        Command::Inspect(a) => commands::inspect::run(ctx, a),
        Command::Annotate(a) => commands::annotate::run(ctx, a),
        Command::Completions(a) => commands::shell::completions(a, Cli::command()),
        Command::Man(a) => commands::shell::man(ctx, a, Cli::command()),
        Command::Convert(a) => commands::convert::run(ctx, a),
        Command::Generate(a) => commands::generate::run(ctx, a),
        Command::Train(a) => commands::train::run(ctx, a),
        Command::Eval(a) => commands::eval::run(ctx, a),
        Command::Scan(a) => commands::scan::run(ctx, a),
        Command::Samples(a) => commands::samples::run(ctx, a),
        Command::Report(a) => commands::report::run(ctx, a),
        Command::Sql(a) => commands::sql::run(ctx, a),
        Command::Query(a) => commands::query::run(ctx, a),
        Command::Model(a) => commands::model::run(ctx, a),
        Command::Cat(a) => commands::cat::run(ctx, a),
        Command::Ls(a) => commands::ls::run(ctx, a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn parses_inspect_with_global_flags() {
        let cli = Cli::try_parse_from(["mlcp-audit", "-v", "inspect", "a.mcap", "--json"]).unwrap();
        assert_eq!(cli.verbose, 1);
        assert!(matches!(cli.command, Command::Inspect(_)));
    }

    #[test]
    fn quiet_and_verbose_conflict() {
        assert!(Cli::try_parse_from(["mlcp-audit", "-q", "-v", "inspect", "x"]).is_err());
    }
}
