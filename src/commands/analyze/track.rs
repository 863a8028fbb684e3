//! `kinkseg analyze TRACKDIR`: trapping of large grains by the kink, from the tracker's
//! `tracks.csv` and `kinks.csv` (px, frames), calibrated by the `camera.toml` the tracker copied
//! beside them or by flags (SI; [`crate::io::trackdir`]). The rules are
//! [`crate::analysis::trapping`]'s; this module writes `TRACKDIR/analysis/` (analysis.json,
//! grains.csv and four plots). [`write_outputs`] also writes a simulation's own large grains'
//! trapping ([`super::sim`]), so that `compare` holds the two side by side with one rule.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context;

use super::AnalyzeArgs;
use crate::analysis::trapping::{Trapping, TrappingParams, TrappingSummary, analyse};
use crate::io::atomic::write_atomic;
use crate::io::outdir::{Existing, OutputDir};
use crate::report::trapping::plots;

/// Runs `kinkseg analyze TRACKDIR`.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let out = args.dir.join("analysis");
    OutputDir::preflight(&out, "analyze", Existing::Replace, false)?;
    let (result, params) = analyse_dir(args)?;
    let summary = write_outputs(
        &out,
        &format!("tracks: {}", args.dir.display()),
        &result,
        &params,
    )?;
    print_summary(&summary, &out);
    Ok(())
}

/// Reads and analyses the track folder `args.dir`.
pub fn analyse_dir(args: &AnalyzeArgs) -> anyhow::Result<(Trapping, TrappingParams)> {
    let dir = &args.dir;
    let td = crate::io::trackdir::read(dir, args.kinks.as_deref(), &args.flags())?;
    let params = td
        .calibration
        .recording
        .trapping_params(args.trap_distance_m);
    let result = analyse(&td.tracks, &td.kinks, td.frames, &params)
        .with_context(|| format!("analysing {}", dir.join("tracks.csv").display()))?;
    Ok((result, params))
}

/// Prints the headline numbers of a trapping summary.
pub fn print_summary(s: &TrappingSummary, out: &Path) {
    println!(
        "trapping: {} grains, {} trapped at the end ({:.0} per m of kink; monolayer bound {:.0} per m); zone width {:.3} ± {:.3} mm; approach {:.3} mm/s; D = {:.2e} m²/s; kink speed at leak-out {:.2} ± {:.2} layer depths/2T ({} leaks); {}",
        s.grains,
        s.trapped_at_end,
        s.trapped_per_length_per_m,
        s.monolayer_bound_per_m,
        s.zone_width_m * 1e3,
        s.zone_width_err_m * 1e3,
        s.approach_speed_m_s * 1e3,
        s.diffusion_m2_s,
        s.leak_kink_speed_depths_per_2t,
        s.leak_kink_speed_err_depths_per_2t,
        s.leak_events,
        out.display()
    );
}

/// The files of a trapping analysis folder.
pub const TRAPPING_FILES: [&str; 6] = [
    "analysis.json",
    "grains.csv",
    "trajectories.png",
    "distance.png",
    "kink_position.png",
    "msd.png",
];

/// Writes analysis.json, grains.csv and the plots of `r` into `out` (claimed as `analyze`
/// output: an earlier analysis there is replaced, a folder kinkseg did not write refused);
/// returns the summary.
pub fn write_outputs(
    out: &Path,
    source: &str,
    r: &Trapping,
    p: &TrappingParams,
) -> anyhow::Result<TrappingSummary> {
    let mut od = OutputDir::claim(out, "analyze", Existing::Replace, false)?;
    od.files(TRAPPING_FILES)?;
    let summary = TrappingSummary::new(source, r, p);
    crate::io::summary::write(&out.join("analysis.json"), &summary)?;
    write_atomic(&out.join("grains.csv"), |w| {
        writeln!(w, "particle,t_s,x_m,y_m,distance_m,radial_speed_m_s,state")?;
        for g in &r.grains {
            for i in 0..g.t_s.len() {
                writeln!(
                    w,
                    "{},{},{},{},{},{},{}",
                    g.id,
                    g.t_s[i],
                    g.x_m[i],
                    g.y_m[i],
                    g.distance_m[i],
                    g.radial_speed_m_s[i],
                    g.state[i].as_str()
                )?;
            }
        }
        Ok(())
    })?;
    plots(out, r, p)?;
    Ok(summary)
}
