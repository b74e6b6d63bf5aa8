use clap::Parser;
use fleetcredit::cli::{Cli, run};
use fleetcredit::error::chain;
use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The error and its causes, as the Python package words them; a closed stderr
            // leaves only the exit status to say it.
            let _ = writeln!(std::io::stderr(), "error: {}", chain(&e));
            ExitCode::FAILURE
        }
    }
}
