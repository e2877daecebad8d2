//! `aods sim`: not implemented yet (owner: see the issues).

/// Arguments of `aods sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {}

/// Entry point; returns a one-line error message on failure.
pub fn main(_args: SimArgs) -> Result<(), String> {
    Err("not implemented yet".to_string())
}
