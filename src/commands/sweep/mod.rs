//! `kinkseg sweep`: a grid of scenes (e.g. the paper's Fig. 4, a_max × f) run as
//! `kinkseg simulate` + `kinkseg analyze` per point, locally or as a Slurm job array, then
//! gathered into `sweep.csv`, a weighted fit of zone width against V_max and the Fig. 4 plot.
//!
//! Both paths run a point the same way: `kinkseg sweep run-point DIR INDEX`, a process of the
//! binary itself (the local pool spawns it through `std::env::current_exe`, a Slurm array task
//! runs it from the generated script), so a point on a cluster is exactly a point here.
//!
//! `DIR` holds `sweep.toml` (the resolved sweep, base scene inlined: the folder is
//! self-contained), `points.csv` (index → parameters), `scenes/NAME.toml` (each point's scene),
//! one simulation folder per point (`p000_amax4.90g_f86.0hz/`, with its `analysis/`),
//! `logs/NAME.log` (local runs), `logs/NAME.failed` (the error of a failed point),
//! `slurm/*.sbatch`, and after `gather`: `sweep.csv`, `fit.json` and the plot.
//!
//! A point is finished when `NAME/analysis/analysis.json` exists; a rerun skips it, resumes an
//! interrupted one from its checkpoint (`simulate --resume`), and leaves failed ones alone
//! unless `--retry-failed`.
//!
//! | module | job |
//! |---|---|
//! | [`file`](mod@file) | the sweep file, its checks and its points |
//! | [`pool`] | the local pool and `run-point` |
//! | [`slurm`] | the job-array script and its submission |
//! | [`gather`] | `sweep.csv`, the weighted fit, the plot |

pub mod file;
pub mod gather;
pub mod pool;
pub mod slurm;

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use crate::io::atomic::write_atomic;
pub use file::{Point, Sweep, SweepError, SweepFile};

/// Arguments of `kinkseg sweep`.
#[derive(Debug, Clone, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `gather DIR` or `run-point DIR INDEX` (without one: run the sweep file).
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file (TOML; see docs/sweeps.md).
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// The sweep folder (created; a rerun with the same sweep resumes it).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Points run at once (default: the cores / --threads).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Threads per point (default: the cores / --jobs); results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run failed points again (they are listed and skipped otherwise).
    #[arg(long)]
    pub retry_failed: bool,
    /// Do not gather after a local run.
    #[arg(long)]
    pub no_gather: bool,
    /// Slurm instead of the local pool.
    #[command(flatten)]
    pub slurm: slurm::SlurmArgs,
}

/// The subcommands of `kinkseg sweep`.
#[derive(Debug, Clone, Subcommand)]
pub enum SweepAction {
    /// Collect the points of DIR into sweep.csv, fit.json and the plot.
    Gather {
        /// The sweep folder.
        dir: PathBuf,
        /// The sweep.csv of an earlier gather of the same sweep (another folder or machine):
        /// its analysed points fill those this folder has not analysed (repeatable; each such
        /// row is marked in the note).
        #[arg(long = "with", value_name = "SWEEP.csv")]
        with: Vec<PathBuf>,
        /// Multiply every point's block error by K in the fit and the plot (`sweep.csv` keeps
        /// the analysed errors): the measured ratio of the scatter between seeds to the block
        /// errors (docs/sweeps.md, "Checks"). Default 1.
        #[arg(
            long,
            value_name = "K",
            default_value_t = 1.0,
            allow_negative_numbers = true
        )]
        error_scale: f64,
    },
    /// Run one point (simulate + analyze): what each local worker and each Slurm task runs.
    RunPoint {
        /// The sweep folder.
        dir: PathBuf,
        /// The point's index (points.csv; the Slurm array task id).
        index: usize,
        /// Worker threads of the simulation.
        #[arg(long)]
        threads: Option<usize>,
    },
}

/// Where a point stands.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// `analysis/analysis.json` exists.
    Done,
    /// `logs/NAME.failed` exists: its first line.
    Failed(String),
    /// Started (a checkpoint or a finished simulation) but not analysed.
    Started,
    /// Not started.
    Missing,
}

/// A point's simulation folder.
pub fn point_dir(dir: &Path, p: &Point) -> PathBuf {
    dir.join(&p.name)
}

/// The file that records a point's failure.
pub fn failed_marker(dir: &Path, p: &Point) -> PathBuf {
    dir.join("logs").join(format!("{}.failed", p.name))
}

/// Where point `p` of the sweep in `dir` stands.
pub fn state(dir: &Path, p: &Point) -> State {
    let pd = point_dir(dir, p);
    if pd.join("analysis").join("analysis.json").is_file() {
        return State::Done;
    }
    if let Ok(text) = std::fs::read_to_string(failed_marker(dir, p)) {
        return State::Failed(text.lines().next().unwrap_or("").to_string());
    }
    if pd.join("checkpoint.bin").is_file() || pd.join("run.toml").is_file() {
        State::Started
    } else {
        State::Missing
    }
}

/// Reads the resolved sweep of a sweep folder.
pub fn load_dir(dir: &Path) -> anyhow::Result<Sweep> {
    let path = dir.join("sweep.toml");
    if !path.is_file() {
        bail!(
            "{}: no sweep.toml (not a sweep folder; `kinkseg sweep SWEEP --out {}` makes one)",
            dir.display(),
            dir.display()
        );
    }
    Ok(Sweep::load(&path)?)
}

/// Creates `out` for `sweep` (writing sweep.toml and points.csv), or checks that the sweep it
/// already holds is the same one.
pub fn prepare_dir(sweep: &Sweep, out: &Path) -> anyhow::Result<()> {
    let path = out.join("sweep.toml");
    if path.is_file() {
        let old = SweepFile::read(&path)?;
        if old != sweep.file {
            let mut what = Vec::new();
            let (a, b) = (&old, &sweep.file);
            if a.grid != b.grid {
                what.push("grid");
            }
            if a.cycles != b.cycles {
                what.push("cycles");
            }
            if a.base_scene != b.base_scene {
                what.push("base scene");
            }
            if a.skip_strobes != b.skip_strobes {
                what.push("skip_strobes");
            }
            if a.output != b.output {
                what.push("output");
            }
            if a.name != b.name || a.description != b.description || a.scene != b.scene {
                what.push("name, description or scene");
            }
            bail!(
                "{} holds a different sweep (differs in {}): resume it with the same sweep file, or choose another --out",
                out.display(),
                what.join(", ")
            );
        }
    } else if out.exists() && std::fs::read_dir(out)?.next().is_some() {
        bail!(
            "{} exists, is not empty and holds no sweep.toml: choose another --out",
            out.display()
        );
    }
    for sub in ["", "scenes", "logs"] {
        let d = out.join(sub);
        std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    }
    let text = sweep.resolved_text();
    if !path.is_file() {
        write_atomic(&path, |w| Ok(w.write_all(text.as_bytes())?))?;
    }
    let csv = sweep.points_csv();
    write_atomic(
        &out.join("points.csv"),
        |w| Ok(w.write_all(csv.as_bytes())?),
    )?;
    Ok(())
}

/// Runs `kinkseg sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    match &args.action {
        Some(SweepAction::Gather {
            dir,
            with,
            error_scale,
        }) => gather::run_with(dir, with, *error_scale).map(|_| ()),
        Some(SweepAction::RunPoint {
            dir,
            index,
            threads,
        }) => pool::run_point(dir, *index, *threads),
        None => {
            let file = args.sweep.as_deref().expect("clap");
            let out = args.out.as_deref().expect("clap");
            let sweep = Sweep::load(file)?;
            prepare_dir(&sweep, out)?;
            if args.slurm.slurm || args.slurm.slurm_dry_run {
                slurm::run(&sweep, out, args)
            } else {
                pool::run_local(&sweep, out, args)
            }
        }
    }
}
