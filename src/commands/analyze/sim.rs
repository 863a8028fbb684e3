//! `kinkseg analyze SIMDIR`: the paper's observables from a simulation's strobes, by
//! [`crate::analysis::flow`] (its module docs give every rule): the u-field and rolls, the
//! |u|² profile, the trapping-zone width and its error, the roll circulation time; and, where
//! the scene has large grains, their trapping by the rules used on tracked video
//! ([`crate::analysis::trapping`]), with the layer's own surface grains as tracers by the same
//! rules beside them. Everything in SI; written to `SIMDIR/analysis/` (analysis.json,
//! u_field.png, u2_profile.png, u2_profile.csv, and `trapping/` and `tracers/`).

use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};

use crate::analysis::calibration::Calibration;
use crate::analysis::flow::{self, FlowParams};
use crate::analysis::trapping::{KinkLines, Trapping, TrappingParams, TrappingSummary, analyse};
use crate::io::atomic::write_atomic;
use crate::io::outdir::{Existing, OutputDir};
use crate::io::scenes::read_simdir_scene;
use crate::io::simdir::{kink_x_per_strobe, read_kinks, read_strobes};
use crate::report::flow::{profile_plot, quiver_plot};

/// Runs `kinkseg analyze SIMDIR --skip SKIP [--flow-until SECONDS]`.
pub fn run(dir: &Path, skip: usize, flow_until_s: Option<f64>) -> anyhow::Result<()> {
    let out_dir = dir.join("analysis");
    OutputDir::preflight(&out_dir, "analyze", Existing::Replace, false)?;
    let file = read_simdir_scene(dir)?;
    let scene = file.resolve()?;
    let table = read_strobes(dir)?;
    table.check_in_box(
        &dir.join("strobe.parquet"),
        file.layer.lx_m,
        file.layer.ly_m,
    )?;
    let strobes = table.strobes();
    let sigma = file.layer.sigma_m;
    let params = FlowParams {
        lx_m: file.layer.lx_m,
        ly_m: file.layer.ly_m,
        sigma_m: sigma,
        layer_depth_m: file.layer.depth * sigma,
        period_s: 1.0 / file.drive.frequency_hz,
        lag: (2 / file.output.strobe_every_periods.max(1)).max(1) as usize,
        skip,
        kink_x_fallback_m: scene.kink_x.map_or(0.5 * file.layer.lx_m, |x| x * sigma),
        v_max_m_s: scene.drive.v_max_m_s(),
        until_s: flow_until_s,
    };
    let kx = kink_x_per_strobe(dir, strobes.len())?;
    let f = flow::analyse(&strobes, &kx, &params, &dir.display().to_string())
        .with_context(|| format!("analysing {}", dir.display()))?;
    let large = f.summary.large_grains > 0;
    let mut od = OutputDir::claim(&out_dir, "analyze", Existing::Replace, false)?;
    od.files([
        "analysis.json",
        "u2_profile.csv",
        "u_field.png",
        "u2_profile.png",
    ])?;
    od.files(super::avalanche::AVALANCHE_FILES)?;
    if large {
        od.subdir("trapping")?;
        od.subdir("tracers")?;
    }
    let a = &f.summary;
    crate::io::summary::write(&out_dir.join("analysis.json"), a)?;
    let dx = f.field.dx;
    let old = f.field.grain_energy_profile(f.pairs);
    write_atomic(&out_dir.join("u2_profile.csv"), |w| {
        writeln!(w, "x_m,u2_integrated_m3_s2,u2_grain_energy_m3_s2")?;
        for (i, (v, o)) in f.profile.iter().zip(&old).enumerate() {
            writeln!(w, "{},{},{}", (i as f64 + 0.5) * dx, v, o)?;
        }
        Ok(())
    })?;
    quiver_plot(
        &out_dir.join("u_field.png"),
        &f.field,
        f.pairs,
        f.kink_x_m,
        sigma,
    )?;
    profile_plot(
        &out_dir.join("u2_profile.png"),
        &f.profile,
        dx,
        (f.kink_x_m, a.zone_width_m, f.zone.threshold()),
    )?;
    println!(
        "analyze: {} strobes ({} pairs 2T apart{}) of {}",
        a.strobes,
        a.pairs_used,
        flow_until_s.map_or(String::new(), |u| format!(
            " ending by t = {u} s: the flow's window"
        )),
        dir.display()
    );
    println!(
        "kink at x = {:.4} m, drift {:.2e} m over the run",
        f.kink_x_m, a.kink_drift_m
    );
    println!(
        "trapping zone width = {:.3e} ± {:.1e} m = {:.1} σ (V_max = {:.4} m/s); at 5 % and 20 %: {:.1} σ, {:.1} σ",
        a.zone_width_m,
        a.zone_width_err_m,
        a.zone_width_sigma,
        a.v_max_m_s,
        a.zone_width_5pct_m / sigma,
        a.zone_width_20pct_m / sigma
    );
    println!(
        "far field {:.2e} m³/s² over {} bins (> Lx/4 from the kink, ≥ 12 σ from the walls), peak {:.2e}: contrast {:.1}; {}",
        a.u2_far_field_m3_s2,
        a.far_field_bins,
        a.u2_peak_m3_s2,
        a.zone_contrast,
        if a.zone_resolved {
            "resolved".to_string()
        } else {
            format!("UNRESOLVED: {}", a.zone_unresolved_reason)
        }
    );
    println!(
        "down-flow at the kink {:.2e} m/s; roll circulation ≈ {:.1} T",
        a.downflow_at_kink_m_s, a.roll_circulation_periods
    );
    if large {
        println!(
            "large grains: mean distance to the kink {:.2e} m → {:.2e} m",
            a.large_mean_distance_start_m, a.large_mean_distance_end_m
        );
    }
    let av = super::avalanche::write(dir, &scene, f.kink_x_m, skip)?;
    for q in &av.panels {
        println!(
            "avalanches (periods ⌊ft⌋ mod 2 = {}, {} strobes): on the plate {:.0} % of the left side, {:.0} % of the right; mean v_z {:.2e} and {:.2e} m/s in the lab (plate {:.2e} m/s){}",
            q.parity,
            q.strobes,
            100.0 * q.side_on_plate[0],
            100.0 * q.side_on_plate[1],
            q.side_vz_lab_m_s[0],
            q.side_vz_lab_m_s[1],
            q.plate_vz_m_s,
            match q.pushed {
                Some(crate::analysis::flow::avalanche::Side::Left) => {
                    ": the plate pushes the left side"
                }
                Some(crate::analysis::flow::avalanche::Side::Right) => {
                    ": the plate pushes the right side"
                }
                None => "",
            }
        );
    }
    println!(
        "wrote {}/analysis: analysis.json, u_field.png, u2_profile.png, u2_profile.csv, avalanche.png, avalanche.csv, avalanche.json",
        dir.display()
    );
    drop(od);
    if large {
        // The large grains' trapping by the rules used on tracked video (kinkseg compare).
        let out = dir.join("analysis/trapping");
        let s = trapping_summary(dir)?;
        super::track::print_summary(&s, &out);
        let out = dir.join("analysis/tracers");
        let (n, t) = tracers_written(dir)?;
        println!(
            "tracers: {n} small grains at the surface where the large grains started, by the same rules (trap distance {:.2e} m, two small diameters):",
            t.trap_distance_m
        );
        super::track::print_summary(&t, &out);
    }
    Ok(())
}

/// Small grains as tracers of the layer (`StrobeTable::surface_tracer_tracks`): those at the
/// surface at the first strobe, where the large grains started (their x range), analysed by
/// the large grains' rules with the small diameter in place of the large one (trap distance
/// two small diameters), so that "the large grains move like the layer's own" is a comparison
/// of two summaries. Writes `SIMDIR/analysis/tracers/`; returns the tracer count and summary.
pub fn tracers_written(dir: &Path) -> anyhow::Result<(usize, TrappingSummary)> {
    let file = read_simdir_scene(dir)?;
    let table = read_strobes(dir)?;
    let sigma = file.layer.sigma_m;
    let large = table.large_grain_tracks();
    let starts = large.iter().filter_map(|t| t.x.first().copied());
    let (lo, hi) = starts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !(lo <= hi) {
        bail!("{}: no large grain to place tracers beside", dir.display());
    }
    let tracks = table.surface_tracer_tracks((lo, hi), sigma, 0.5 * sigma);
    let (r, params) = trapping_by_rules(
        dir,
        &file,
        &tracks,
        table.frames(),
        sigma,
        "the small-grain tracers",
    )?;
    let out = dir.join("analysis/tracers");
    let source = format!("simulation: {} (small-grain tracers)", dir.display());
    let s = super::track::write_outputs(&out, &source, &r, &params)?;
    Ok((tracks.len(), s))
}

/// The trapping analysis of a simulation's own large grains (species ≥ 1) against its own
/// kink lines, with the same rule as for tracks (not written: see [`trapping_summary`]).
pub fn trapping(dir: &Path) -> anyhow::Result<(Trapping, TrappingParams)> {
    let file = read_simdir_scene(dir)?;
    let Some(large) = file.large.first() else {
        bail!(
            "{}: the scene has no large grains to compare trapping with",
            dir.display()
        );
    };
    let table = read_strobes(dir)?;
    table.check_in_box(
        &dir.join("strobe.parquet"),
        file.layer.lx_m,
        file.layer.ly_m,
    )?;
    let tracks = table.large_grain_tracks();
    trapping_by_rules(
        dir,
        &file,
        &tracks,
        table.frames(),
        large.diameter_m,
        "the large grains",
    )
}

/// The trapping rules of `analyze TRACKDIR` on `tracks` of a simulation against its own kink
/// lines, calibrated from its scene with `diameter_m` as the grains' diameter (the large
/// grains', or the small one for tracers). `what` names the grains in an error.
fn trapping_by_rules(
    dir: &Path,
    file: &kinkseg_sim::scene::SceneFile,
    tracks: &[crate::analysis::trapping::Track],
    frames: usize,
    diameter_m: f64,
    what: &str,
) -> anyhow::Result<(Trapping, TrappingParams)> {
    let rows: Vec<(u64, u32, f64, f64)> = read_kinks(dir)?
        .into_iter()
        .map(|k| (k.frame, k.kink, k.y_m, k.x_m))
        .collect();
    let period_s = 1.0 / file.drive.frequency_hz;
    let cal = Calibration {
        frame_interval_s: f64::from(file.output.strobe_every_periods.max(1)) * period_s,
        drive_frequency_hz: file.drive.frequency_hz,
        layer_depth_m: file.layer.depth * file.layer.sigma_m,
        large_diameter_m: diameter_m,
        kink_length_m: file.layer.ly_m,
        periodic_y: true,
    };
    let params = TrappingParams {
        field_x_m: Some((0.0, file.layer.lx_m)),
        ..cal.trapping_params(None)
    };
    let r = analyse(
        tracks,
        &KinkLines::from_rows(&rows, frames),
        frames,
        &params,
    )
    .with_context(|| format!("trapping of {what} in {}", dir.display()))?;
    Ok((r, params))
}

/// Analyses the large grains' trapping, writes `SIMDIR/analysis/trapping/` and returns its
/// summary with the analysis behind it.
pub fn trapping_written(dir: &Path) -> anyhow::Result<(Trapping, TrappingParams, TrappingSummary)> {
    let (r, p) = trapping(dir)?;
    let out = dir.join("analysis/trapping");
    let s = super::track::write_outputs(&out, &format!("simulation: {}", dir.display()), &r, &p)?;
    Ok((r, p, s))
}

/// [`trapping_written`]'s summary alone.
pub fn trapping_summary(dir: &Path) -> anyhow::Result<TrappingSummary> {
    Ok(trapping_written(dir)?.2)
}
