//! `aods campaign`: not implemented yet (owner: see the issues).

/// Arguments of `aods campaign`.
#[derive(Debug, clap::Args)]
pub struct CampaignArgs {}

/// Entry point; returns a one-line error message on failure.
pub fn main(_args: CampaignArgs) -> Result<(), String> {
    Err("not implemented yet".to_string())
}
