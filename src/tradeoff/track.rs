//! `kinkseg tradeoff track` (issue #8): being built; see [`super`].

use std::path::PathBuf;

use clap::Args;

/// Arguments of `kinkseg tradeoff track`.
#[derive(Debug, Clone, Args)]
pub struct TrackArgs {
    /// Output folder (tables, plot).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the study.
pub fn run(_args: &TrackArgs) -> anyhow::Result<()> {
    anyhow::bail!("kinkseg tradeoff track is not built yet")
}
