//! `kinkseg tradeoff kinematic` (issue #8): being built; see [`super`].

use std::path::PathBuf;

use clap::Args;

/// Arguments of `kinkseg tradeoff kinematic`.
#[derive(Debug, Clone, Args)]
pub struct KinematicArgs {
    /// Output folder (tables, plot).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the study.
pub fn run(_args: &KinematicArgs) -> anyhow::Result<()> {
    anyhow::bail!("kinkseg tradeoff kinematic is not built yet")
}
