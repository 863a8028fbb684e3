//! `kinkseg demo`: the whole chain on the embedded default scene, as a user would run it, ending
//! in `report.html`:
//!
//! 0. `drive` → `drive.wav` (+ `drive.toml`): the scene's plate waveform for a shaker;
//! 1. `simulate --scene demo` → `sim/` (a kinked bidisperse layer);
//! 2. `analyze sim` → `sim/analysis/` (rolls, |u|² profile, zone width);
//! 3. `render sim` → `frames/` (synthetic top-view frames with truth);
//! 4. `track frames` → `tracks/` (located and linked large grains, kink lines);
//! 5. the tracker held against the truth (recall, precision, RMS error), and the report.
//!
//! Each step goes through the same command line a user types, so the demo tests the product.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Parser};

use crate::atomic::write_atomic;
use crate::cli::{Cli, run as run_cli};

/// Arguments of `kinkseg demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output folder (replaced on a rerun).
    #[arg(long, default_value = "kinkseg-demo")]
    pub out: PathBuf,
    /// Production cycles of the simulation (default: the demo scene's).
    #[arg(long)]
    pub cycles: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Pixels per σ of the demo's frames.
const PX_PER_SIGMA: f64 = 6.0;

fn step(words: &[&str]) -> anyhow::Result<()> {
    let mut argv = vec!["kinkseg"];
    argv.extend_from_slice(words);
    eprintln!("\n$ {}", argv.join(" "));
    let cli =
        Cli::try_parse_from(&argv).with_context(|| format!("demo step `{}`", words.join(" ")))?;
    run_cli(cli).with_context(|| format!("demo step `{}`", words.join(" ")))
}

fn csv_rows(path: &Path) -> anyhow::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    Ok((head, rows))
}

fn col(head: &[String], name: &str, path: &Path) -> anyhow::Result<usize> {
    head.iter()
        .position(|h| h == name)
        .with_context(|| format!("{}: no column `{name}`", path.display()))
}

/// Tracker against truth: (recall, precision, RMS error px, truth count), matching each truth
/// grain to the nearest feature of its frame within half a radius.
pub fn score(truth: &Path, features: &Path) -> anyhow::Result<(f64, f64, f64, usize)> {
    let (th, tr) = csv_rows(truth)?;
    let (fh, fr) = csv_rows(features)?;
    let (tf, tx, ty, trad) = (
        col(&th, "frame", truth)?,
        col(&th, "x", truth)?,
        col(&th, "y", truth)?,
        col(&th, "radius", truth)?,
    );
    let (ff, fx, fy) = (
        col(&fh, "frame", features)?,
        col(&fh, "x", features)?,
        col(&fh, "y", features)?,
    );
    let (mut hit, mut se) = (0usize, 0.0);
    for t in &tr {
        let best = fr
            .iter()
            .filter(|f| f[ff] == t[tf])
            .map(|f| (f[fx] - t[tx]).powi(2) + (f[fy] - t[ty]).powi(2))
            .fold(f64::INFINITY, f64::min);
        if best.sqrt() < 0.5 * t[trad] {
            hit += 1;
            se += best;
        }
    }
    let n = tr.len();
    let recall = hit as f64 / n.max(1) as f64;
    let precision = hit as f64 / fr.len().max(1) as f64;
    Ok((
        recall,
        precision.min(1.0),
        (se / hit.max(1) as f64).sqrt(),
        n,
    ))
}

/// Runs `kinkseg demo`.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let out = &args.out;
    if out.exists() {
        if !out.join("report.html").exists() && std::fs::read_dir(out)?.next().is_some() {
            bail!(
                "{} exists and is not a kinkseg demo folder (no report.html): choose another --out",
                out.display()
            );
        }
        eprintln!("replacing the earlier demo in {}", out.display());
        std::fs::remove_dir_all(out).with_context(|| format!("replacing {}", out.display()))?;
    }
    std::fs::create_dir_all(out)?;
    let started = std::time::Instant::now();
    let s = |p: &str| out.join(p).display().to_string();
    let (sim, frames, tracks) = (s("sim"), s("frames"), s("tracks"));
    let threads = args.threads.map(|t| t.to_string());
    let cycles = args.cycles.map(|c| c.to_string());
    let mut sim_args = vec!["simulate", "--scene", "demo", "--out", &sim];
    if let Some(c) = &cycles {
        sim_args.extend(["--cycles", c]);
    }
    if let Some(t) = &threads {
        sim_args.extend(["--threads", t]);
    }
    // The drive file of the scene: the same z(t) the simulated plate follows, for the shaker.
    let scene = crate::simulate_cmd::load_scene("demo")?;
    let d = &scene.drive;
    let (f, r) = (d.frequency_hz.to_string(), d.sub_ratio.to_string());
    let a = d
        .a_max_g
        .map(|g| g.to_string())
        .context("the demo scene gives a_max_g")?;
    let wav = s("drive.wav");
    step(&[
        "drive",
        "--freq",
        &f,
        "--a-max-g",
        &a,
        "--sub-ratio",
        &r,
        "--dphi",
        &d.dphi,
        "--duration",
        "10",
        "--sync",
        "--out",
        &wav,
    ])?;
    step(&sim_args)?;
    step(&["analyze", &sim, "--skip", "2"])?;
    let px = PX_PER_SIGMA.to_string();
    step(&["render", &sim, "--out", &frames, "--px-per-sigma", &px])?;
    let overlay = s("tracks/overlay.png");
    let diameter = (3.0 * PX_PER_SIGMA).to_string();
    let search = (2.0 * PX_PER_SIGMA).to_string();
    step(&[
        "track",
        &frames,
        "--out",
        &tracks,
        "--diameter",
        &diameter,
        "--search-range",
        &search,
        "--overlay",
        &overlay,
    ])?;
    let (recall, precision, rms, n) = score(
        &out.join("frames/truth_particles.csv"),
        &out.join("tracks/features.csv"),
    )?;
    let analysis: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(
        out.join("sim/analysis/analysis.json"),
    )?)?;
    let wall = started.elapsed().as_secs_f64();
    let mut html = String::new();
    let num = |k: &str| analysis.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    let _ = write!(
        html,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>kinkseg demo</title>\
<style>body{{font-family:sans-serif;max-width:1250px;margin:2em auto}}td,th{{padding:2px 10px;text-align:left}}img{{max-width:100%;border:1px solid #ccc}}</style></head><body>\
<h1>kinkseg demo</h1><p>The whole chain on the built-in <code>demo</code> scene: a kinked bidisperse layer simulated by the DEM, analysed, rendered into synthetic top-view frames and tracked. {wall:.0} s on {} threads.</p>\
<h2>Simulation</h2><table>\
<tr><th>trapping zone width</th><td>{:.3} mm ± {:.3} mm ({:.1} σ) at V<sub>max</sub> = {:.4} m/s</td></tr>\
<tr><th>kink drift over the run</th><td>{:.3} mm</td></tr>\
<tr><th>down-flow at the kink</th><td>{:.2} mm/s</td></tr>\
<tr><th>roll circulation (estimate)</th><td>{:.0} T</td></tr>\
<tr><th>large grains' mean distance to the kink</th><td>{:.2} mm at the start → {:.2} mm at the end</td></tr></table>\
<p><img src=\"sim/analysis/u_field.png\" alt=\"u field\"></p><p><img src=\"sim/analysis/u2_profile.png\" alt=\"|u|² profile\"></p>\
<h2>Tracking synthetic frames</h2><table>\
<tr><th>truth grains (all frames)</th><td>{n}</td></tr><tr><th>recall</th><td>{recall:.3}</td></tr><tr><th>precision</th><td>{precision:.3}</td></tr><tr><th>RMS position error</th><td>{rms:.3} px</td></tr></table>\
<p><img src=\"tracks/overlay.png\" alt=\"tracks over a frame\"></p>\
<p>Files: <code>drive.wav</code> (the scene's plate drive, with the f/2 sync channel), <code>sim/</code> (scene.toml, series.csv, strobe.parquet, kinks.csv), <code>frames/</code> (frames, truth, camera.toml), <code>tracks/</code> (features.csv, tracks.csv, kinks.csv, track.toml).</p></body></html>",
        rayon::current_num_threads(),
        num("zone_width_m") * 1e3,
        num("zone_width_err_m") * 1e3,
        num("zone_width_sigma"),
        num("v_max_m_s"),
        num("kink_drift_m") * 1e3,
        num("downflow_at_kink_m_s") * 1e3,
        num("roll_circulation_periods"),
        num("large_mean_distance_start_m") * 1e3,
        num("large_mean_distance_end_m") * 1e3,
    );
    write_atomic(&out.join("report.html"), |w| {
        Ok(w.write_all(html.as_bytes())?)
    })?;
    println!(
        "demo: {wall:.0} s; zone width {:.2} mm; tracker recall {recall:.3}, precision {precision:.3}, RMS {rms:.3} px; report: {}",
        num("zone_width_m") * 1e3,
        out.join("report.html").display()
    );
    Ok(())
}
