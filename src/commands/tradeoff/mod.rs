//! `kinkseg tradeoff`: what each speed-for-accuracy knob costs and changes, measured against a
//! reference run (issue #8). One study per subcommand, each in its own module; every study
//! writes a table (CSV + Markdown, [`table`]) and a plot of error against cost into `--out`.
//!
//! | module | study |
//! |---|---|
//! | [`table`] | the study tables (CSV + Markdown) and the error-against-cost plot |
//! | [`dem`] | DEM: contact time t_c × time step dt on one fixed scene |
//! | [`dem::run`](mod@dem::run) | one setting run into a simulation folder and measured (shared with fidelity) |
//! | [`fidelity`] | scene fidelity: large grains, thinner periodic y, μ = 0 |
//! | [`track`] | render and track: px per σ, noise, blur × refinement, against the Cramér–Rao bound |
//! | [`track::crlb`], [`track::frames`] | the bound; the study's scenes and truth |
//! | [`kinematic`] | kinematic vs DEM frames as tracker test material |
//! | [`kinematic::measures`] | what the two kinds of frame are scored on |
//!
//! A study with helper modules is a folder (`dem/`, `kinematic/`, `track/`): its `mod.rs` and
//! one file per helper.

pub mod dem;
pub mod fidelity;
pub mod kinematic;
pub mod table;
pub mod track;

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

/// Arguments of `kinkseg tradeoff`.
#[derive(Debug, Clone, Args)]
pub struct TradeoffArgs {
    /// Which study.
    #[command(subcommand)]
    pub study: Study,
}

/// The studies.
#[derive(Debug, Clone, Subcommand)]
pub enum Study {
    /// DEM contact time × time step: error in e, overlap, flight time, kink drift, zone width, cost.
    Dem(dem::DemArgs),
    /// Scene fidelity: 3-D vs thin y, mono- vs bidisperse, rotation on/off at μ = 0.
    Fidelity(fidelity::FidelityArgs),
    /// Render and track: px per σ, noise and blur × refinement, error vs the Cramér–Rao bound.
    Track(track::TrackArgs),
    /// Kinematic vs DEM frames as tracker test material.
    Kinematic(kinematic::KinematicArgs),
}

/// The folder a study writes into when `--out` is not given.
/// Claims a study's output folder. Studies may share one folder (each writes its own
/// `STEM.csv`, `.md`, `.png`), so an earlier study's output is kept and its files replaced name
/// by name; a folder that kinkseg did not write is refused (docs/output-folders.md).
pub fn claim_out(
    out: &Path,
    files: &[&str],
    dirs: &[&str],
) -> anyhow::Result<crate::io::outdir::OutputDir> {
    let mut od = crate::io::outdir::OutputDir::claim(
        out,
        "tradeoff",
        crate::io::outdir::Existing::Continue,
        false,
    )?;
    od.files(files)?;
    for d in dirs {
        od.subdir(d)?;
    }
    Ok(od)
}

/// A study's default output folder.
pub fn default_out(study: &str) -> PathBuf {
    PathBuf::from(format!("kinkseg-tradeoff/{study}"))
}

/// The command line that reproduces a DEM study's table (for its provenance).
pub fn command_line(
    study: &str,
    quick: bool,
    cycles: Option<f64>,
    threads: Option<usize>,
) -> String {
    let mut c = format!("kinkseg tradeoff {study}");
    if quick {
        c.push_str(" --quick");
    }
    if let Some(n) = cycles {
        c.push_str(&format!(" --cycles {n}"));
    }
    if let Some(t) = threads {
        c.push_str(&format!(" --threads {t}"));
    }
    c
}

/// Runs `f` on a pool of `threads` threads (all cores when `None`).
pub fn on_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> anyhow::Result<T> + Send,
) -> anyhow::Result<T> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()?
        .install(f)
}

/// Runs one study.
pub fn run(args: &TradeoffArgs) -> anyhow::Result<()> {
    match &args.study {
        Study::Dem(a) => dem::run(a),
        Study::Fidelity(a) => fidelity::run(a),
        Study::Track(a) => track::run(a),
        Study::Kinematic(a) => kinematic::run(a),
    }
}
