//! The `mlcp-audit` binary: parse the command line, run the subcommand, map the outcome to an
//! exit code (0 clean, 1 failure, 2 usage, 3 findings, 4 some inputs unreadable).

mod cli;
mod commands;

use clap::Parser;
use cli::{dispatch, Cli};
use commands::Ctx;

// mimalloc keeps freed memory for reuse and commits it in large steps: reading a bag touches
// ~140 MB of fresh memory, and with the system allocator a fifth of the read went to page
// faults (README, performance).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Rust ignores SIGPIPE, so a print to a closed pipe (`mlcp-audit model show | head`) panics;
/// with the default action the process ends quietly, as `cat` or `grep` do.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The environment variable a supervisor (the Ray driver) sets to its own pid: the process then
/// dies with that parent (Linux `PR_SET_PDEATHSIG`), so a killed worker leaves no orphan scan
/// writing into a shard its retry is writing too, and it stops at once when the parent is
/// already gone. This replaces a `preexec_fn` in the supervisor, which is unsafe in threaded
/// processes such as Ray workers.
const DIE_WITH_PARENT: &str = "MLCP_AUDIT_DIE_WITH_PARENT";

fn die_with_parent() {
    let Some(want) = std::env::var_os(DIE_WITH_PARENT) else {
        return;
    };
    let Some(want) = want.to_str().and_then(|s| s.parse::<i32>().ok()) else {
        eprintln!("error: {DIE_WITH_PARENT} must be the parent's process id");
        std::process::exit(2);
    };
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with PR_SET_PDEATHSIG and a valid signal number has no memory effects;
    // getppid cannot fail.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
        if libc::getppid() != want {
            eprintln!("error: the parent process {want} is gone ({DIE_WITH_PARENT}): not starting");
            std::process::exit(1);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = want;
}

fn main() {
    restore_default_sigpipe();
    die_with_parent();
    let cli = Cli::parse();
    let ctx = Ctx::from_cli(&cli);
    let level = match ctx.verbosity {
        0 => "error",
        1 => "warn",
        2 => "info",
        _ => "debug",
    };
    let logger = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .build();
    let max_level = logger.filter();
    if indicatif_log_bridge::LogWrapper::new(ctx.bars.clone(), logger)
        .try_init()
        .is_ok()
    {
        log::set_max_level(max_level);
    }
    match dispatch(&ctx, &cli.command) {
        Ok(outcome) => std::process::exit(outcome.exit_code()),
        Err(e) => {
            for line in error_lines(e.chain().map(|c| c.to_string())) {
                eprintln!("{line}");
            }
            std::process::exit(1);
        }
    }
}

/// An error and its causes as printed: `error: …`, then `  caused by: …` for each cause whose
/// text the line before does not already hold (many errors name the file and then repeat their
/// source's message).
fn error_lines(chain: impl Iterator<Item = String>) -> Vec<String> {
    let mut lines = Vec::new();
    let mut last = String::new();
    for (i, msg) in chain.enumerate() {
        if i > 0 && last.contains(&msg) {
            continue;
        }
        lines.push(if i == 0 {
            format!("error: {msg}")
        } else {
            format!("  caused by: {msg}")
        });
        last = msg;
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::error_lines;

    #[test]
    fn causes_already_in_the_message_are_not_repeated() {
        let chain = [
            "reading the log",
            "a.csv: cannot read the file: No such file (os error 2)",
            "cannot read the file: No such file (os error 2)",
            "No such file (os error 2)",
        ];
        assert_eq!(
            error_lines(chain.iter().map(|s| s.to_string())),
            [
                "error: reading the log",
                "  caused by: a.csv: cannot read the file: No such file (os error 2)"
            ]
        );
        let chain = ["writing out.csv", "disk full"];
        assert_eq!(
            error_lines(chain.iter().map(|s| s.to_string())),
            ["error: writing out.csv", "  caused by: disk full"]
        );
    }
}
