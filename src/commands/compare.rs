//! `kinkseg compare --measured TRACKDIR --simulated SIMDIR|SWEEPDIR`: measured against
//! simulated trapping, side by side in the same units, with a verdict per quantity. The rules
//! and the verdict are [`crate::analysis::compare`]'s; both sides are read from the typed
//! summaries that `analyze` writes (a missing key is an error naming file and key). Writes
//! `OUT/compare.json`, `compare.png`, `distance_side_by_side.png` and a self-contained
//! `report.html` (default OUT: `TRACKDIR/compare`).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use super::analyze::AnalyzeArgs;
use super::analyze::track::{analyse_dir, write_outputs};
use crate::analysis::compare::{
    CompareSummary, Quantity, ZoneFit, against_simulation, against_sweep,
};
use crate::analysis::flow::FlowSummary;
use crate::analysis::trapping::{Trapping, TrappingParams, TrappingSummary};
use crate::io::summary;

/// Arguments of `kinkseg compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// A track folder (from `kinkseg track`), analysed here if not yet.
    #[arg(long)]
    pub measured: PathBuf,
    /// A simulation folder (from `kinkseg simulate`) or a gathered sweep folder (fit.json).
    #[arg(long)]
    pub simulated: PathBuf,
    /// The measured experiment's V_max (m/s), for a sweep's fit (default: the SIMDIR's, or a
    /// drive sidecar given with --drive).
    #[arg(long)]
    pub v_max_m_s: Option<f64>,
    /// The drive sidecar `<stem>.toml` written by `kinkseg drive` (its v_max_m_s).
    #[arg(long)]
    pub drive: Option<PathBuf>,
    /// Kink lines for the measured side from this CSV (`frame, kink, y, x` px) instead of the
    /// tracker's (as `kinkseg analyze --kinks`).
    #[arg(long, value_name = "CSV")]
    pub kinks: Option<PathBuf>,
    /// Output folder (default: MEASURED/compare).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The comparison: the quantities and the analyses behind them.
pub struct Comparison {
    /// The quantities.
    pub quantities: Vec<Quantity>,
    /// The measured analysis.
    pub measured: (Trapping, TrappingParams),
    /// The simulation's own large grains by the same rule (a SIMDIR only).
    pub simulated: Option<(Trapping, TrappingParams)>,
    /// V_max used (m/s).
    pub v_max_m_s: f64,
    /// Measured and simulated folders.
    pub dirs: (PathBuf, PathBuf),
}

/// Compares `measured` (a track folder) with `simulated` (a SIMDIR or a sweep folder).
pub fn compare(
    measured: &Path,
    simulated: &Path,
    v_max: Option<f64>,
    kinks: Option<&Path>,
) -> anyhow::Result<Comparison> {
    let args = AnalyzeArgs {
        kinks: kinks.map(Path::to_path_buf),
        ..AnalyzeArgs::for_dir(measured, 2)
    };
    let m = analyse_dir(&args)?;
    write_outputs(
        &measured.join("analysis"),
        &format!("tracks: {}", measured.display()),
        &m.0,
        &m.1,
    )?;
    let ms: TrappingSummary = summary::read(&measured.join("analysis/analysis.json"))?;
    if simulated.join("fit.json").exists() {
        let fit: ZoneFit = summary::read(&simulated.join("fit.json"))?;
        let Some(v) = v_max else {
            bail!(
                "comparing with a sweep needs the measured V_max: give --v-max-m-s or --drive DRIVE.toml"
            );
        };
        return Ok(Comparison {
            quantities: against_sweep(&ms, &fit, v, &simulated.display().to_string()),
            measured: m,
            simulated: None,
            v_max_m_s: v,
            dirs: (measured.to_path_buf(), simulated.to_path_buf()),
        });
    }
    if !simulated.join("scene.toml").exists() {
        bail!(
            "{}: neither a simulation folder (scene.toml) nor a gathered sweep (fit.json; run `kinkseg sweep gather` first)",
            simulated.display()
        );
    }
    let aj = simulated.join("analysis/analysis.json");
    if !aj.exists() {
        super::analyze::sim::run(simulated, 2, None)?;
    }
    let flow: FlowSummary = summary::read(&aj)?;
    let (r, p, _) = super::analyze::sim::trapping_written(simulated)?;
    let ss: TrappingSummary = summary::read(&simulated.join("analysis/trapping/analysis.json"))?;
    Ok(Comparison {
        quantities: against_simulation(&ms, &flow, &ss),
        measured: m,
        simulated: Some((r, p)),
        v_max_m_s: v_max.unwrap_or(flow.v_max_m_s),
        dirs: (measured.to_path_buf(), simulated.to_path_buf()),
    })
}

/// Writes compare.json, the plots and report.html into `out`.
pub fn write(c: &Comparison, out: &Path) -> anyhow::Result<()> {
    let mut od = crate::io::outdir::OutputDir::claim(
        out,
        "compare",
        crate::io::outdir::Existing::Replace,
        false,
    )?;
    od.files([
        "compare.json",
        "compare.png",
        "distance_side_by_side.png",
        "report.html",
    ])?;
    let (m, s) = (
        c.dirs.0.display().to_string(),
        c.dirs.1.display().to_string(),
    );
    summary::write(
        &out.join("compare.json"),
        &CompareSummary::new(&m, &s, c.v_max_m_s, &c.quantities),
    )?;
    crate::report::compare::plots(
        out,
        &c.quantities,
        (&c.measured.0, &c.measured.1),
        c.simulated.as_ref().map(|(r, p)| (r, p)),
    )?;
    let body = format!(
        "<h1>kinkseg compare</h1>{}<p>Reproduce: <code>kinkseg compare --measured {} --simulated {}</code></p>",
        crate::report::compare::html_section(
            &c.quantities,
            (&c.dirs.0, &c.dirs.1),
            c.v_max_m_s,
            out
        ),
        crate::report::html::esc(&m),
        crate::report::html::esc(&s)
    );
    crate::report::html::write(
        &out.join("report.html"),
        &crate::report::html::page("kinkseg compare", &body),
    )
}

fn drive_v_max(path: &Path) -> anyhow::Result<f64> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let t: toml::Table = toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    t.get("v_max_m_s")
        .and_then(toml::Value::as_float)
        .with_context(|| {
            format!(
                "{}: no v_max_m_s (a sidecar written by `kinkseg drive`)",
                path.display()
            )
        })
}

/// Runs `kinkseg compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let v = match (&args.drive, args.v_max_m_s) {
        (_, Some(v)) => Some(v),
        (Some(p), None) => Some(drive_v_max(p)?),
        _ => None,
    };
    let c = compare(&args.measured, &args.simulated, v, args.kinks.as_deref())?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.measured.join("compare"));
    write(&c, &out)?;
    for q in &c.quantities {
        use crate::report::numbers::with_err;
        println!(
            "{:<45} measured {:>18} simulated {:>18}  {}",
            format!("{} ({})", q.name, q.unit),
            with_err(q.measured.value, q.measured.err),
            with_err(q.simulated.value, q.simulated.err),
            q.verdict().as_str(),
        );
        if !q.missing.is_empty() {
            println!("    missing: {}", q.missing);
        }
    }
    println!("compare: {}", out.join("report.html").display());
    Ok(())
}
