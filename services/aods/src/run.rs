//! `aods run`: not implemented yet (owner: see the issues).

/// Arguments of `aods run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {}

/// Entry point; returns a one-line error message on failure.
pub fn main(_args: RunArgs) -> Result<(), String> {
    Err("not implemented yet".to_string())
}
