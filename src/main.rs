//! `mavftc` binary: parse → validate → run (see `cli`). Logging goes to stderr through
//! `tracing`; `RUST_LOG=debug` shows every refused frame and value (default: warnings).
mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mavftc: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
