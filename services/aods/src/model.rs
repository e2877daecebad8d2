//! `aods model`: not implemented yet (owner: see the issues).

/// Arguments of `aods model`.
#[derive(Debug, clap::Args)]
pub struct ModelArgs {}

/// Entry point; returns a one-line error message on failure.
pub fn main(_args: ModelArgs) -> Result<(), String> {
    Err("not implemented yet".to_string())
}
