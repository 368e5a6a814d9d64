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

fn main() {
    restore_default_sigpipe();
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
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::exit(1);
        }
    }
}
