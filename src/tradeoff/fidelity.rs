//! `kinkseg tradeoff fidelity` (issue #8): being built; see [`super`].

use std::path::PathBuf;

use clap::Args;

/// Arguments of `kinkseg tradeoff fidelity`.
#[derive(Debug, Clone, Args)]
pub struct FidelityArgs {
    /// Output folder (tables, plot).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the study.
pub fn run(_args: &FidelityArgs) -> anyhow::Result<()> {
    anyhow::bail!("kinkseg tradeoff fidelity is not built yet")
}
