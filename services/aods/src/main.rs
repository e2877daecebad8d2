//! `aods`: the one command line of the attitude and orbit determination system.
//!
//! Each subcommand lives in its own module; this file only parses and dispatches.

mod campaign;
mod model;
mod run;
mod sim_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "aods",
    version,
    about = "Attitude and orbit determination system for a 3U CubeSat"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate one environment or dynamics model and print one JSON object.
    Model(model::ModelArgs),
    /// Run world, sensors, prefilter and both filters in one process.
    Sim(sim_cmd::SimArgs),
    /// Run the five services as separate processes over iceoryx2.
    Run(run::RunArgs),
    /// Monte Carlo campaign reproducing the thesis's studies.
    Campaign(campaign::CampaignArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return usage_error(&error),
    };
    let result = match cli.command {
        Command::Model(args) => model::main(args),
        Command::Sim(args) => sim_cmd::main(args),
        Command::Run(args) => run::main(args),
        Command::Campaign(args) => campaign::main(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("aods: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Help and version go to stdout as usual; a bad command line becomes the one-line
/// `aods: <what is wrong>` on stderr and exit status 1, like every other bad input.
fn usage_error(error: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        error.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion
    ) {
        // Printing help can only fail on a closed stdout, where there is no one to tell.
        let _ = error.print();
        return ExitCode::SUCCESS;
    }
    // clap's message is the text before its "Usage:" block; a list of missing arguments
    // spans several lines, which are joined so that the one line names them.
    let rendered = error.to_string();
    let message: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .take_while(|line| !line.starts_with("Usage:") && !line.starts_with("For more information"))
        .filter(|line| !line.is_empty())
        .collect();
    eprintln!("aods: {}", message.join(" ").trim_start_matches("error: "));
    ExitCode::FAILURE
}
