//! `kinkseg tradeoff dem` (issue #8): being built; see [`super`].

use std::path::PathBuf;

use clap::Args;

/// Arguments of `kinkseg tradeoff dem`.
#[derive(Debug, Clone, Args)]
pub struct DemArgs {
    /// Output folder (tables, plot).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the study.
pub fn run(_args: &DemArgs) -> anyhow::Result<()> {
    anyhow::bail!("kinkseg tradeoff dem is not built yet")
}
