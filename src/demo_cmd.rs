//! `kinkseg demo`: the whole chain on the embedded default scene, as a user would run it, ending
//! in `report.html`:
//!
//! 1. `drive` → `drive.wav` (+ `drive.toml`): the scene's plate waveform for a shaker;
//! 2. `simulate --scene demo` → `sim/` (a kinked bidisperse layer);
//! 3. `analyze sim` → `sim/analysis/` (rolls, |u|² profile, zone width);
//! 4. `render sim` → `frames/` (synthetic top-view frames with truth);
//! 5. `track frames` → `tracks/` (located and linked large grains, kink lines from the f/2
//!    demodulation over 8 periods);
//! 6. the tracker held against the truth (grains: recall, precision, RMS; kinks: frames found,
//!    RMS of the mean line); `analyze tracks` → `tracks/analysis/` (trapping from the video);
//!    where the tracker's kink lines miss the truth by more than [`KINK_TOLERANCE_SIGMA`] σ or
//!    are found in under half the frames, the trapping analysis uses the render's truth kink
//!    lines instead, and the report says so;
//! 7. `compare --measured tracks --simulated sim` → `tracks/compare/`;
//! 8. `report.html`: one self-contained page (plots embedded) with every number and the
//!    commands that reproduce it.
//!
//! Each step goes through the same command line a user types, so the demo tests the product.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Parser};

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
pub const PX_PER_SIGMA: f64 = 6.0;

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

/// The tracker's kink lines are used for the trapping analysis when their mean line is within
/// this many σ of the truth (RMS over frames) and found in at least half the frames.
pub const KINK_TOLERANCE_SIGMA: f64 = 1.0;

/// Tracker kinks against truth: (frames with truth, frames where the tracker found a kink,
/// RMS of the mean-line x error over those frames, px).
pub fn score_kinks(truth: &Path, found: &Path) -> anyhow::Result<(usize, usize, f64)> {
    let mean_x = |path: &Path| -> anyhow::Result<std::collections::BTreeMap<u64, (f64, usize)>> {
        let (h, rows) = csv_rows(path)?;
        let (cf, cx) = (col(&h, "frame", path)?, col(&h, "x", path)?);
        let mut m = std::collections::BTreeMap::new();
        for r in rows {
            let e = m.entry(r[cf] as u64).or_insert((0.0, 0));
            e.0 += r[cx];
            e.1 += 1;
        }
        Ok(m)
    };
    let (t, f) = (mean_x(truth)?, mean_x(found)?);
    let (mut n, mut se) = (0usize, 0.0);
    for (frame, (sx, c)) in &t {
        if let Some((fx, fc)) = f.get(frame) {
            n += 1;
            se += (fx / *fc as f64 - sx / *c as f64).powi(2);
        }
    }
    Ok((t.len(), n, (se / n.max(1) as f64).sqrt()))
}

/// One stage of the demo: its title and the command line it ran.
pub struct Stage {
    /// What it does.
    pub title: &'static str,
    /// `kinkseg …` as typed.
    pub command: String,
    /// Seconds it took.
    pub seconds: f64,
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
    let drive_png = s("drive.png");
    let px = PX_PER_SIGMA.to_string();
    let overlay = s("tracks/overlay.png");
    let diameter = (3.0 * PX_PER_SIGMA).to_string();
    let search = (2.0 * PX_PER_SIGMA).to_string();
    let plan: Vec<(&'static str, Vec<&str>)> = vec![
        (
            "plate drive file",
            vec![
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
                "--plot",
                &drive_png,
            ],
        ),
        ("DEM simulation", sim_args.clone()),
        (
            "analysis of the simulation",
            vec!["analyze", &sim, "--skip", "2"],
        ),
        (
            "synthetic camera frames",
            vec!["render", &sim, "--out", &frames, "--px-per-sigma", &px],
        ),
        (
            "tracking",
            vec![
                "track",
                &frames,
                "--out",
                &tracks,
                "--diameter",
                &diameter,
                "--search-range",
                &search,
                "--kink-period",
                "1",
                "--kink-periods",
                "8",
                "--kink-min-contrast",
                "3",
                "--overlay",
                &overlay,
            ],
        ),
    ];
    let total = plan.len() + 3;
    let mut stages: Vec<Stage> = Vec::new();
    // Runs stage `k` (1-based) of `total`, timed, and records it for the report.
    let mut run_stage = |k: usize, title: &'static str, words: &[&str]| -> anyhow::Result<()> {
        eprintln!("\n[{k}/{total}] {title}");
        let t = std::time::Instant::now();
        step(words)?;
        stages.push(Stage {
            title,
            command: format!("kinkseg {}", words.join(" ")),
            seconds: t.elapsed().as_secs_f64(),
        });
        Ok(())
    };
    for (k, (title, words)) in plan.iter().enumerate() {
        run_stage(k + 1, title, words)?;
    }
    let (recall, precision, rms, n) = score(
        &out.join("frames/truth_particles.csv"),
        &out.join("tracks/features.csv"),
    )?;
    let kinks = score_kinks(
        &out.join("frames/truth_kinks.csv"),
        &out.join("tracks/kinks.csv"),
    )?;
    let tracker_kinks_ok = 2 * kinks.1 >= kinks.0 && kinks.2 <= KINK_TOLERANCE_SIGMA * PX_PER_SIGMA;
    let truth_kinks = s("frames/truth_kinks.csv");
    let mut analyze_words = vec!["analyze", &tracks];
    let mut compare_words = vec!["compare", "--measured", &tracks, "--simulated", &sim];
    if !tracker_kinks_ok {
        analyze_words.extend(["--kinks", &truth_kinks]);
        compare_words.extend(["--kinks", &truth_kinks]);
    }
    run_stage(
        plan.len() + 1,
        "trapping from the tracked video",
        &analyze_words,
    )?;
    run_stage(plan.len() + 2, "measured vs simulated", &compare_words)?;
    eprintln!("\n[{total}/{total}] report");
    let wall = started.elapsed().as_secs_f64();
    let facts = crate::demo_report::Facts {
        wall_s: wall,
        threads: args.threads.unwrap_or_else(rayon::current_num_threads),
        grains: (recall, precision, rms, n),
        kinks,
        tracker_kinks_used: tracker_kinks_ok,
        stages,
    };
    let report = out.join("report.html");
    crate::demo_report::write(out, &facts, &report)?;
    let analysis: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(
        out.join("sim/analysis/analysis.json"),
    )?)?;
    let num = |k: &str| analysis.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    println!(
        "demo: {wall:.0} s; zone width {:.2} mm; tracker recall {recall:.3}, precision {precision:.3}, RMS {rms:.3} px; kinks found in {}/{} frames (RMS {:.1} px); report: {}",
        num("zone_width_m") * 1e3,
        kinks.1,
        kinks.0,
        kinks.2,
        report.display()
    );
    Ok(())
}
