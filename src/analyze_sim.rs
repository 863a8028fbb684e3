//! `kinkseg analyze SIMDIR`: the paper's observables from a simulation's strobes.
//!
//! - Discrete velocity u(r, t) = (r(t + 2T) − r(t)) / 2T of every grain (strobes at one drive
//!   phase, so both ends are at the same phase of the f/2 cycle), binned at the midpoint on an
//!   (x, h) grid of 1 σ, h the height above the local layer bottom (the lowest grain's bottom in
//!   the grain's 1 σ column at that strobe), and averaged over y and time: the two
//!   counter-rotating rolls (Fig. 2).
//! - The vertically integrated |u|² against x (Fig. 4's inset): I(x) = ∫ φ(z) |u|² dz / φ₀, the
//!   grains' volume-weighted sum Σ_column V_i |u_i|² / (φ₀ Ly Δx) per pair of strobes, φ₀ = 0.6
//!   (a scale only: the zone rule is relative). No z bins enter, so I(x) does not depend on the
//!   strobe phase: the earlier Σ_z ⟨|u|²⟩_bin Δz over lab-z bins counted a domain in flight
//!   (dilated, more bins) more than a landed one, and the `demo` zone came out 1.32 mm strobed
//!   at phase 0 and 0.66 mm at 2.2 rad.
//! - Trapping zone width, by the rule of [`zone_width`]: the contiguous region around the kink
//!   where I exceeds baseline + 10 % of (peak − baseline); the baseline is the median of I
//!   between Lx/4 from the kink and 5 σ from the walls. Its uncertainty: the spread of the width
//!   over 4 consecutive time blocks, σ_w = std/√4.
//! - Roll circulation time ≈ the perimeter of a roll (2 × (half zone width + layer height))
//!   over the mean speed |u| inside it: an estimate of the outer streamline's period.
//! - Large grains (species ≥ 1): mean distance to the kink at the first and last strobes.
//!
//! Everything in SI; written to `SIMDIR/analysis/` (analysis.json, u_field.png, u2_profile.png,
//! u2_profile.csv).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use clap::Args;
use kinkseg_sim::scene::SceneFile;
use plotters::prelude::*;
use serde::Serialize;

use crate::atomic::write_atomic;
use crate::outdir::{Existing, OutputDir};
use crate::plot::{register_font, save_rgb_png};
use crate::sim_out::{frame_ranges, mean_kink_x, read_strobe};

/// Arguments of `kinkseg analyze`: a simulation folder or a track folder.
#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// A simulation folder (from `kinkseg simulate`: rolls, |u|² profile, zone width) or a
    /// track folder (from `kinkseg track`: trapping of the large grains by the kink).
    pub dir: PathBuf,
    /// SIMDIR: skip this many strobes at the start (transient after the kink is formed).
    #[arg(long, default_value_t = 0)]
    pub skip: usize,
    /// TRACKDIR: metres per pixel (default: camera.toml's m_per_px).
    #[arg(long)]
    pub m_per_px: Option<f64>,
    /// TRACKDIR: time between frames, s (default: camera.toml's).
    #[arg(long)]
    pub frame_interval_s: Option<f64>,
    /// TRACKDIR: drive frequency f, Hz (default: camera.toml's).
    #[arg(long)]
    pub drive_freq_hz: Option<f64>,
    /// TRACKDIR: layer depth, m (default: camera.toml's), for kink speeds per 2T.
    #[arg(long)]
    pub layer_depth_m: Option<f64>,
    /// TRACKDIR: large-grain diameter, m (default: camera.toml's).
    #[arg(long)]
    pub large_diameter_m: Option<f64>,
    /// TRACKDIR: a grain is trapped within this distance of the kink, m (default: two large
    /// diameters, `trapping::DEFAULT_TRAP_DIAMETERS`).
    #[arg(long)]
    pub trap_distance_m: Option<f64>,
    /// TRACKDIR: kink length, m (default: the frame height from camera.toml).
    #[arg(long)]
    pub kink_length_m: Option<f64>,
    /// TRACKDIR: kink lines from this CSV (`frame, kink, y, x` px, e.g. a render's
    /// truth_kinks.csv or hand-marked lines) instead of the tracker's kinks.csv.
    #[arg(long, value_name = "CSV")]
    pub kinks: Option<PathBuf>,
}

impl AnalyzeArgs {
    /// `kinkseg analyze DIR --skip SKIP` with every calibration flag left out (a simulation
    /// folder, or a track folder that carries its camera.toml), for callers inside kinkseg.
    pub fn for_dir(dir: &Path, skip: usize) -> Self {
        Self {
            dir: dir.to_path_buf(),
            skip,
            m_per_px: None,
            frame_interval_s: None,
            drive_freq_hz: None,
            layer_depth_m: None,
            large_diameter_m: None,
            trap_distance_m: None,
            kink_length_m: None,
            kinks: None,
        }
    }
}

/// One strobe: time and the grains' columns (m, s).
struct Strobe {
    t: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    radius: Vec<f64>,
    species: Vec<u32>,
}

impl Strobe {
    /// The layer's bottom (m) in each of `nx` columns of `dx`: the lowest grain bottom, or
    /// NaN for an empty column.
    fn bottoms(&self, nx: usize, dx: f64) -> Vec<f64> {
        let mut b = vec![f64::NAN; nx];
        for i in 0..self.x.len() {
            let ix = column(self.x[i], dx, nx);
            let v = self.z[i] - self.radius[i];
            if b[ix].is_nan() || v < b[ix] {
                b[ix] = v;
            }
        }
        b
    }
}

/// The column of `x` on `nx` columns of `dx` (clamped to the box).
fn column(x: f64, dx: f64, nx: usize) -> usize {
    ((x / dx) as isize).clamp(0, nx as isize - 1) as usize
}

/// Solid fraction the |u|² profile is scaled to (module docs).
const PHI_REF: f64 = 0.6;

fn load(dir: &Path) -> anyhow::Result<(SceneFile, Vec<Strobe>)> {
    let text = std::fs::read_to_string(dir.join("scene.toml"))
        .with_context(|| format!("{}: no scene.toml (not a simulation folder)", dir.display()))?;
    let scene = SceneFile::from_toml(&text)?;
    let df = read_strobe(dir)?;
    let f = |n: &str| -> anyhow::Result<Vec<f64>> {
        Ok(df.column(n)?.f64()?.into_no_null_iter().collect())
    };
    let u = |n: &str| -> anyhow::Result<Vec<u32>> {
        Ok(df.column(n)?.u32()?.into_no_null_iter().collect())
    };
    let (frame, t, x, y, z, r, sp) = (
        u("frame")?,
        f("t_s")?,
        f("x_m")?,
        f("y_m")?,
        f("z_m")?,
        f("radius_m")?,
        u("species")?,
    );
    let out = frame_ranges(&frame)
        .into_iter()
        .map(|(a, b)| Strobe {
            t: t[a],
            x: x[a..b].to_vec(),
            y: y[a..b].to_vec(),
            z: z[a..b].to_vec(),
            radius: r[a..b].to_vec(),
            species: sp[a..b].to_vec(),
        })
        .collect();
    Ok((scene, out))
}

/// The mean kink x (m) of each strobe frame (NaN where none was seen).
fn kink_x(dir: &Path, frames: usize) -> anyhow::Result<Vec<f64>> {
    let mut x = vec![f64::NAN; frames];
    for (f, _, xk) in mean_kink_x(dir)? {
        if let Some(slot) = x.get_mut(f as usize) {
            *slot = xk;
        }
    }
    Ok(x)
}

/// The (x, h) grid of the u-field (h: height above the local layer bottom) and the
/// volume-weighted |u|² of each x column.
struct Grid {
    nx: usize,
    nz: usize,
    dx: f64,
    dz: f64,
    ly: f64,
    ux: Vec<f64>,
    uz: Vec<f64>,
    count: Vec<f64>,
    /// Σ V_i |u_i|² per x column (m³ · m²/s²).
    u2_volume: Vec<f64>,
}

impl Grid {
    fn new(lx: f64, ly: f64, h1: f64, cell: f64) -> Self {
        let nx = ((lx / cell).round() as usize).max(1);
        let nz = ((h1 / cell).ceil() as usize).max(1);
        let n = nx * nz;
        Self {
            nx,
            nz,
            dx: lx / nx as f64,
            dz: cell,
            ly,
            ux: vec![0.0; n],
            uz: vec![0.0; n],
            count: vec![0.0; n],
            u2_volume: vec![0.0; nx],
        }
    }
    /// One grain's u at midpoint x and height h above the local bottom, of volume `vol`.
    fn add(&mut self, x: f64, h: f64, u: [f64; 3], vol: f64) {
        let ix = column(x, self.dx, self.nx);
        let iz = ((h / self.dz) as isize).clamp(0, self.nz as isize - 1) as usize;
        let b = iz * self.nx + ix;
        self.ux[b] += u[0];
        self.uz[b] += u[2];
        self.count[b] += 1.0;
        self.u2_volume[ix] += vol * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    }
    /// I(x) = Σ_column V_i |u_i|² / (φ₀ Ly Δx) per pair of strobes (module docs).
    fn profile(&self, pairs: f64) -> Vec<f64> {
        let area = PHI_REF * self.ly * self.dx * pairs.max(1.0);
        self.u2_volume.iter().map(|v| v / area).collect()
    }
}

/// The zone width (m) of the profile `prof` on bins of `dx` around the kink at `xk` (module docs).
pub fn zone_width(prof: &[f64], dx: f64, xk: f64, sigma: f64) -> Option<(f64, f64, f64)> {
    let n = prof.len();
    let lx = n as f64 * dx;
    let centre = |i: usize| (i as f64 + 0.5) * dx;
    let mut far: Vec<f64> = (0..n)
        .filter(|&i| {
            (centre(i) - xk).abs() > lx / 4.0
                && centre(i) > 5.0 * sigma
                && centre(i) < lx - 5.0 * sigma
        })
        .map(|i| prof[i])
        .collect();
    if far.is_empty() {
        return None;
    }
    far.sort_by(f64::total_cmp);
    let base = far[far.len() / 2];
    let ik = ((xk / dx) as usize).min(n - 1);
    let lo_i = ik.saturating_sub((lx / 8.0 / dx) as usize);
    let hi_i = (ik + (lx / 8.0 / dx) as usize).min(n - 1);
    let peak = prof[lo_i..=hi_i].iter().copied().fold(f64::MIN, f64::max);
    if peak <= base {
        return None;
    }
    let thr = base + 0.1 * (peak - base);
    let ip = (lo_i..=hi_i).max_by(|&a, &b| prof[a].total_cmp(&prof[b]))?;
    let (mut a, mut b) = (ip, ip);
    while a > 0 && prof[a - 1] > thr {
        a -= 1;
    }
    while b + 1 < n && prof[b + 1] > thr {
        b += 1;
    }
    Some(((b - a + 1) as f64 * dx, base, peak))
}

#[derive(Serialize)]
struct Analysis {
    simdir: String,
    strobes: usize,
    pairs_used: usize,
    period_s: f64,
    kink_x_start_m: f64,
    kink_x_end_m: f64,
    kink_drift_m: f64,
    zone_width_m: f64,
    zone_width_err_m: f64,
    zone_width_sigma: f64,
    zone_threshold_rule: &'static str,
    u2_baseline_m3_s2: f64,
    u2_peak_m3_s2: f64,
    v_max_m_s: f64,
    roll_circulation_time_s: f64,
    roll_circulation_periods: f64,
    downflow_at_kink_m_s: f64,
    large_grains: usize,
    large_mean_distance_start_m: f64,
    large_mean_distance_end_m: f64,
}

/// Runs `kinkseg analyze DIR`: a track folder (tracks.csv) or a simulation folder.
pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    let dir = &args.dir;
    if dir.join("tracks.csv").exists() {
        return crate::analyze_track::run(args);
    }
    if !dir.join("scene.toml").exists() {
        bail!(
            "{}: neither a track folder (tracks.csv from `kinkseg track`) nor a simulation folder (scene.toml from `kinkseg simulate`)",
            dir.display()
        );
    }
    let out_dir = dir.join("analysis");
    OutputDir::preflight(&out_dir, "analyze", Existing::Replace, false)?;
    let (file, strobes) = load(dir)?;
    let scene = file.resolve()?;
    let period = 1.0 / file.drive.frequency_hz;
    let lag = (2 / file.output.strobe_every_periods.max(1)).max(1) as usize;
    if strobes.len() <= args.skip + lag {
        bail!(
            "{}: {} strobes, need more than --skip {} + {lag} for one 2T pair",
            dir.display(),
            strobes.len(),
            args.skip
        );
    }
    let kx = kink_x(dir, strobes.len())?;
    let sigma = file.layer.sigma_m;
    let used: Vec<usize> = (args.skip..strobes.len() - lag).collect();
    let (lx, ly) = (file.layer.lx_m, file.layer.ly_m);
    let nx = ((lx / sigma).round() as usize).max(1);
    let dx = lx / nx as f64;
    // Each grain's height above its column's bottom, per strobe.
    let heights: Vec<Vec<f64>> = strobes
        .iter()
        .map(|s| {
            let b = s.bottoms(nx, dx);
            (0..s.x.len())
                .map(|i| s.z[i] - b[column(s.x[i], dx, nx)])
                .collect()
        })
        .collect();
    let h1 = used
        .iter()
        .flat_map(|&k| heights[k].iter())
        .copied()
        .fold(0.0, f64::max)
        + 0.5 * sigma;
    let mut grid = Grid::new(lx, ly, h1, sigma);
    let blocks = 4usize;
    let mut block_grids: Vec<Grid> = (0..blocks).map(|_| Grid::new(lx, ly, h1, sigma)).collect();
    for (n, &k) in used.iter().enumerate() {
        let (a, b) = (&strobes[k], &strobes[k + lag]);
        if a.x.len() != b.x.len() {
            bail!("strobes {k} and {} hold different grain counts", k + lag);
        }
        let dt = b.t - a.t;
        let (ha, hb) = (&heights[k], &heights[k + lag]);
        for i in 0..a.x.len() {
            let u = [
                (b.x[i] - a.x[i]) / dt,
                (b.y[i] - a.y[i]) / dt,
                (b.z[i] - a.z[i]) / dt,
            ];
            let (xm, hm) = (0.5 * (a.x[i] + b.x[i]), 0.5 * (ha[i] + hb[i]));
            let vol = 4.0 / 3.0 * std::f64::consts::PI * a.radius[i].powi(3);
            grid.add(xm, hm, u, vol);
            block_grids[n * blocks / used.len()].add(xm, hm, u, vol);
        }
    }
    let pairs = used.len() as f64;
    let prof = grid.profile(pairs);
    let valid: Vec<f64> = used
        .iter()
        .map(|&k| kx[k])
        .filter(|v| v.is_finite())
        .collect();
    let xk = if valid.is_empty() {
        scene.kink_x.map_or(0.5 * file.layer.lx_m, |x| x * sigma)
    } else {
        valid.iter().sum::<f64>() / valid.len() as f64
    };
    let (width, base, peak) = zone_width(&prof, grid.dx, xk, sigma)
        .ok_or_else(|| anyhow!("no |u|² peak near the kink at x = {xk} m: is there a kink?"))?;
    let widths: Vec<f64> = block_grids
        .iter()
        .filter_map(|g| zone_width(&g.profile(pairs / blocks as f64), g.dx, xk, sigma).map(|w| w.0))
        .collect();
    let mean_w = widths.iter().sum::<f64>() / widths.len().max(1) as f64;
    let err = if widths.len() > 1 {
        (widths.iter().map(|w| (w - mean_w).powi(2)).sum::<f64>() / (widths.len() - 1) as f64)
            .sqrt()
            / (widths.len() as f64).sqrt()
    } else {
        f64::NAN
    };
    // Roll speed and down-flow at the kink.
    let (mut speed, mut cnt, mut down, mut dcnt) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for iz in 0..grid.nz {
        for ix in 0..grid.nx {
            let b = iz * grid.nx + ix;
            let x = (ix as f64 + 0.5) * grid.dx;
            if grid.count[b] > pairs * 0.05 && (x - xk).abs() < 0.5 * width {
                let (ux, uz) = (grid.ux[b] / grid.count[b], grid.uz[b] / grid.count[b]);
                speed += (ux * ux + uz * uz).sqrt();
                cnt += 1.0;
                if (x - xk).abs() < 1.5 * sigma {
                    down += uz;
                    dcnt += 1.0;
                }
            }
        }
    }
    let mean_speed = speed / cnt.max(1.0);
    let depth_m = file.layer.depth * sigma;
    let circ = 2.0 * (0.5 * width + depth_m) / mean_speed.max(1e-12);
    let large: Vec<usize> = (0..strobes[0].x.len())
        .filter(|&i| strobes[0].species[i] > 0)
        .collect();
    let dist = |k: usize| -> f64 {
        let xk = if kx[k].is_finite() { kx[k] } else { xk };
        large
            .iter()
            .map(|&i| (strobes[k].x[i] - xk).abs())
            .sum::<f64>()
            / large.len().max(1) as f64
    };
    let first_k = used[0];
    let last_k = strobes.len() - 1;
    let first_kink = used
        .iter()
        .map(|&k| kx[k])
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    let last_kink = kx
        .iter()
        .rev()
        .copied()
        .find(|v| v.is_finite())
        .unwrap_or(f64::NAN);
    let mut od = OutputDir::claim(&out_dir, "analyze", Existing::Replace, false)?;
    od.files([
        "analysis.json",
        "u2_profile.csv",
        "u_field.png",
        "u2_profile.png",
    ])?;
    if !large.is_empty() {
        od.subdir("trapping")?;
    }
    let a = Analysis {
        simdir: dir.display().to_string(),
        strobes: strobes.len(),
        pairs_used: used.len(),
        period_s: period,
        kink_x_start_m: first_kink,
        kink_x_end_m: last_kink,
        kink_drift_m: last_kink - first_kink,
        zone_width_m: width,
        zone_width_err_m: err,
        zone_width_sigma: width / sigma,
        zone_threshold_rule: "I(x) = volume-weighted |u|^2 per unit area / 0.6 (no z bins: strobe-phase independent); zone where I > baseline + 10 % of (peak - baseline); baseline = median of I(x) farther than Lx/4 from the kink and 5 sigma from the walls; error = std of 4 time blocks / 2",
        u2_baseline_m3_s2: base,
        u2_peak_m3_s2: peak,
        v_max_m_s: scene.drive.v_max_m_s(),
        roll_circulation_time_s: circ,
        roll_circulation_periods: circ / period,
        downflow_at_kink_m_s: down / dcnt.max(1.0),
        large_grains: large.len(),
        large_mean_distance_start_m: if large.is_empty() {
            f64::NAN
        } else {
            dist(first_k)
        },
        large_mean_distance_end_m: if large.is_empty() {
            f64::NAN
        } else {
            dist(last_k)
        },
    };
    let json = serde_json::to_string_pretty(&a)?;
    write_atomic(&out_dir.join("analysis.json"), |w| {
        Ok(w.write_all(json.as_bytes())?)
    })?;
    write_atomic(&out_dir.join("u2_profile.csv"), |w| {
        writeln!(w, "x_m,u2_integrated_m3_s2")?;
        for (i, v) in prof.iter().enumerate() {
            writeln!(w, "{},{}", (i as f64 + 0.5) * grid.dx, v)?;
        }
        Ok(())
    })?;
    quiver_plot(&out_dir.join("u_field.png"), &grid, pairs, xk, sigma)?;
    profile_plot(
        &out_dir.join("u2_profile.png"),
        &prof,
        grid.dx,
        (xk, width, base + 0.1 * (peak - base)),
    )?;
    println!(
        "analyze: {} strobes ({} pairs 2T apart) of {}",
        strobes.len(),
        used.len(),
        dir.display()
    );
    println!(
        "kink at x = {:.4} m, drift {:.2e} m over the run",
        xk, a.kink_drift_m
    );
    println!(
        "trapping zone width = {:.3e} ± {:.1e} m = {:.1} σ (V_max = {:.4} m/s)",
        width,
        err,
        width / sigma,
        a.v_max_m_s
    );
    println!(
        "down-flow at the kink {:.2e} m/s; roll circulation ≈ {:.1} T",
        a.downflow_at_kink_m_s, a.roll_circulation_periods
    );
    if !large.is_empty() {
        println!(
            "large grains: mean distance to the kink {:.2e} m → {:.2e} m",
            a.large_mean_distance_start_m, a.large_mean_distance_end_m
        );
    }
    println!(
        "wrote {}/analysis: analysis.json, u_field.png, u2_profile.png, u2_profile.csv",
        dir.display()
    );
    drop(od);
    if !large.is_empty() {
        // The large grains' trapping by the rules used on tracked video (kinkseg compare).
        crate::compare_cmd::sim_trapping(dir)?;
        let out = dir.join("analysis/trapping");
        let text = std::fs::read_to_string(out.join("analysis.json"))?;
        crate::analyze_track::print_summary(&serde_json::from_str(&text)?, &out);
    }
    Ok(())
}

fn quiver_plot(path: &Path, g: &Grid, pairs: f64, xk: f64, sigma: f64) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (1200u32, 420u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let (x1, z1) = (g.nx as f64 * g.dx / sigma, g.nz as f64 * g.dz / sigma);
        let mut c = ChartBuilder::on(&root)
            .caption(
                "discrete velocity u = (r(t+2T) − r(t))/2T, averaged over y and time",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..x1, 0.0..z1)
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("x (σ)")
            .y_desc("height above the local layer bottom (σ)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let mut vmax: f64 = 0.0;
        let mut arrows = Vec::new();
        let mut filled: Vec<f64> = g.count.iter().copied().filter(|&c| c > 0.0).collect();
        filled.sort_by(f64::total_cmp);
        let dense = 0.3 * filled.get(filled.len() / 2).copied().unwrap_or(0.0);
        for iz in 0..g.nz {
            for ix in 0..g.nx {
                let b = iz * g.nx + ix;
                if g.count[b] > dense.max(pairs * 0.05) {
                    let (ux, uz) = (g.ux[b] / g.count[b], g.uz[b] / g.count[b]);
                    vmax = vmax.max((ux * ux + uz * uz).sqrt());
                    arrows.push((
                        (ix as f64 + 0.5) * g.dx / sigma,
                        (iz as f64 + 0.5) * g.dz / sigma,
                        ux,
                        uz,
                    ));
                }
            }
        }
        // Arrow length: the 90th percentile of the bins' speeds spans 0.9 of a cell; longer
        // arrows (the few grains thrown high) are clipped at 1.5 cells.
        let mut speeds: Vec<f64> = arrows
            .iter()
            .map(|a| (a.2 * a.2 + a.3 * a.3).sqrt())
            .collect();
        speeds.sort_by(f64::total_cmp);
        let p90 = speeds
            .get(speeds.len() * 9 / 10)
            .copied()
            .unwrap_or(vmax)
            .max(1e-12);
        let scale = 0.9 / p90;
        for (x, z, ux, uz) in arrows {
            let len = (ux * ux + uz * uz).sqrt() * scale;
            let clip = if len > 1.5 { 1.5 / len } else { 1.0 };
            let (ex, ez) = (x + ux * scale * clip, z + uz * scale * clip);
            c.draw_series(std::iter::once(PathElement::new(
                vec![(x, z), (ex, ez)],
                BLUE.stroke_width(1),
            )))
            .map_err(|e| anyhow!("{e}"))?;
            c.draw_series(std::iter::once(Circle::new((ex, ez), 2, BLUE.filled())))
                .map_err(|e| anyhow!("{e}"))?;
        }
        c.draw_series(std::iter::once(PathElement::new(
            vec![(xk / sigma, 0.0), (xk / sigma, z1)],
            RED.stroke_width(2),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}

fn profile_plot(
    path: &Path,
    prof: &[f64],
    dx: f64,
    (xk, width, thr): (f64, f64, f64),
) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (900u32, 400u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let x1 = prof.len() as f64 * dx * 1e3;
        let ymax = prof.iter().copied().fold(0.0, f64::max) * 1.1 * 1e6;
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!(
                    "vertically integrated |u|²; zone width {:.2} mm",
                    width * 1e3
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x1, 0.0..ymax.max(1e-12))
            .map_err(|e| anyhow!("{e}"))?;
        c.configure_mesh()
            .x_desc("x (mm)")
            .y_desc("∫|u|² dz (mm³/s²)")
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(LineSeries::new(
            prof.iter()
                .enumerate()
                .map(|(i, v)| ((i as f64 + 0.5) * dx * 1e3, v * 1e6)),
            &BLUE,
        ))
        .map_err(|e| anyhow!("{e}"))?;
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, thr * 1e6), (x1, thr * 1e6)],
            BLACK.mix(0.5),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        let (a, b) = ((xk - width / 2.0) * 1e3, (xk + width / 2.0) * 1e3);
        c.draw_series(std::iter::once(Rectangle::new(
            [(a, 0.0), (b, ymax)],
            RED.mix(0.12).filled(),
        )))
        .map_err(|e| anyhow!("{e}"))?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    save_rgb_png(path, w, h, buf)
}
