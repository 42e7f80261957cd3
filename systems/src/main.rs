//! The `deepcloth` command-line tool.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = deepcloth_systems::cli::Cli::parse();
    match deepcloth_systems::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
