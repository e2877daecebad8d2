//! `aods`: the one command line of the attitude and orbit determination system.
//!
//! Each subcommand lives in its own module; this file only parses and dispatches.

mod campaign;
mod chaos;
mod flags;
mod model;
mod run;
mod sim_cmd;
mod summary;
mod top;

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
    /// Drive the flight services from a recording (`aods run --record FILE`), no world.
    Replay(run::ReplayArgs),
    /// Monte Carlo campaign reproducing the thesis's studies.
    Campaign(campaign::CampaignArgs),
    /// Fault-injection campaign against `aods run`: kills, stops, crash loops, the supervisor.
    Chaos(chaos::ChaosArgs),
    /// Live view of a running domain: topic rates, service health, restarts, latency.
    Top(top::TopArgs),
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
        Command::Replay(args) => run::replay_main(args),
        Command::Campaign(args) => campaign::main(args),
        Command::Chaos(args) => chaos::main(args),
        Command::Top(args) => top::main(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("aods: {}", one_line(&error));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, as `{error:#}` prints them (`context: cause: ...`),
/// except that a cause is left out when the text before it already ends with it: several of the
/// libraries' errors print their source in their own message and also return it as
/// `source()`, which `{error:#}` would print twice (`sim: X: X`).
fn one_line(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.is_empty() {
            line = text;
        } else if !line.ends_with(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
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

#[cfg(test)]
mod tests {
    use super::one_line;
    use anyhow::Context as _;

    #[derive(Debug, thiserror::Error)]
    #[error("inner")]
    struct Inner;

    /// An error that prints its source and also returns it, as `#[error("...: {0}")]` with
    /// `#[from]` does.
    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Outer(#[from] Inner);

    #[test]
    fn errors_print_on_one_line_without_repeating_a_cause() {
        let plain: anyhow::Result<()> = Err(Inner).context("--flag");
        assert_eq!(one_line(&plain.expect_err("error")), "--flag: inner");
        let repeating: anyhow::Result<()> = Err(Outer(Inner)).context("--flag");
        let error = repeating.expect_err("error");
        assert_eq!(format!("{error:#}"), "--flag: outer: inner: inner");
        assert_eq!(one_line(&error), "--flag: outer: inner");
    }
}
