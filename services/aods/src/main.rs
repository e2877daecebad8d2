//! `aods`: the one command line of the attitude and orbit determination system.
//!
//! Each subcommand lives in its own module; this file only parses and dispatches.

mod campaign;
mod engine;
mod model;
mod run;
mod sim_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "aods", version, about = "Attitude and orbit determination system for a 3U CubeSat")]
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
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model(args) => model::main(args),
        Command::Sim(args) => sim_cmd::main(args),
        Command::Run(args) => run::main(args),
        Command::Campaign(args) => campaign::main(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("aods: {message}");
            ExitCode::FAILURE
        }
    }
}
