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

use crate::report::numbers::{sig3, with_err};

/// A value with its unit, or why there is none (a NaN is never printed).
fn or_why(v: f64, shown: String, why: &str) -> String {
    if v.is_finite() {
        shown
    } else {
        format!("none ({why})")
    }
}

/// Prints the headline numbers of a trapping summary.
pub fn print_summary(s: &TrappingSummary, out: &Path) {
    let zone = or_why(
        s.zone_width_m,
        format!(
            "{} mm",
            with_err(s.zone_width_m * 1e3, s.zone_width_err_m * 1e3)
        ),
        "no grain approached from outside the trap distance",
    );
    let approach = or_why(
        s.approach_speed_m_s,
        format!("{} mm/s", sig3(s.approach_speed_m_s * 1e3)),
        "no grain moved towards the kink inside the zone",
    );
    let d = s.diffusion_m2_s;
    let diffusion = if d.is_finite() && d < 0.0 {
        format!("{d:.2e} m²/s (the MSD does not grow: no diffusion resolved)")
    } else {
        or_why(d, format!("{d:.2e} m²/s"), "no grain diffusing")
    };
    let leak = or_why(
        s.leak_kink_speed_depths_per_2t,
        format!(
            "{} layer depths/2T",
            with_err(
                s.leak_kink_speed_depths_per_2t,
                s.leak_kink_speed_err_depths_per_2t
            )
        ),
        "no leak event",
    );
    let bound = or_why(
        s.monolayer_bound_per_m,
        format!("{:.0} per m", s.monolayer_bound_per_m),
        "no zone width",
    );
    println!(
        "trapping: {} grains, {} trapped at the end ({:.0} per m of kink; monolayer bound {bound}); zone width {zone}; approach {approach}; D = {diffusion}; kink speed at leak-out {leak} ({} leaks); {}",
        s.grains,
        s.trapped_at_end,
        s.trapped_per_length_per_m,
        s.leak_events,
        out.display()
    );
    let saturated = if s.trapped_slope_end_per_s.abs() <= 2.0 * s.trapped_slope_end_err_per_s {
        "saturated (within 2 SE of zero)"
    } else {
        "still changing"
    };
    let grains_bound = s.monolayer_bound_per_m * s.kink_length_m;
    let grains_bound = or_why(
        grains_bound,
        format!("{grains_bound:.1} grains over the kink"),
        "no zone width",
    );
    println!(
        "trapped count over the last fifth: slope {:.2e} ± {:.1e} grains/s, {saturated}; monolayer bound {grains_bound}; segregation index {:.2} → {:.2} (1: spread evenly)",
        s.trapped_slope_end_per_s,
        s.trapped_slope_end_err_per_s,
        s.segregation_index_start,
        s.segregation_index_end
    );
}

/// The files of a trapping analysis folder.
pub const TRAPPING_FILES: [&str; 10] = [
    "analysis.json",
    "grains.csv",
    "trajectories.png",
    "distance.png",
    "kink_position.png",
    "msd.png",
    "trap_times.csv",
    "frames.csv",
    "time_to_trap.png",
    "segregation.png",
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
    kinetics_outputs(out, r, p)?;
    Ok(summary)
}

/// trap_times.csv, frames.csv, time_to_trap.png and segregation.png
/// ([`crate::analysis::trapping::kinetics`]).
fn kinetics_outputs(out: &Path, r: &Trapping, p: &TrappingParams) -> anyhow::Result<()> {
    use crate::analysis::trapping::kinetics::{segregation, trap_times};
    let times = trap_times(r);
    write_atomic(&out.join("trap_times.csv"), |w| {
        writeln!(
            w,
            "particle,start_distance_m,time_to_trap_s,time_to_trap_periods,final_state"
        )?;
        for g in &times {
            let (s, n) = g
                .time_to_trap_s
                .map_or((String::new(), String::new()), |s| {
                    (s.to_string(), (s / p.period_s).to_string())
                });
            writeln!(
                w,
                "{},{},{s},{n},{}",
                g.id,
                g.start_distance_m,
                g.final_state.as_str()
            )?;
        }
        Ok(())
    })?;
    let seg = segregation(r, p);
    write_atomic(&out.join("frames.csv"), |w| {
        writeln!(w, "t_s,trapped,kink_x_m,kink_speed_m_s,segregation_index")?;
        for (f, row) in r.per_frame.iter().enumerate() {
            writeln!(
                w,
                "{},{},{},{},{}",
                row.t_s,
                row.trapped,
                row.kink_x_m,
                row.kink_speed_m_s,
                seg.index.get(f).copied().unwrap_or(f64::NAN)
            )?;
        }
        Ok(())
    })?;
    let run_s = r.per_frame.last().map_or(0.0, |f| f.t_s);
    crate::report::segregation::time_to_trap_plot(&out.join("time_to_trap.png"), &times, p, run_s)?;
    crate::report::segregation::segregation_plot(&out.join("segregation.png"), &seg, r, p)?;
    Ok(())
}
