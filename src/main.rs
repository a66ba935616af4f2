//! `mavftc` binary: parse → validate → run (see `cli`).
mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mavftc: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
