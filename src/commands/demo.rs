//! `kinkseg demo`: the whole chain on the embedded default scene, as a user would run it, ending
//! in `report.html`:
//!
//! 1. `drive` → `drive.wav` (+ `drive.toml`): the scene's plate waveform for a shaker;
//! 2. `simulate --scene demo` → `sim/` (a kinked bidisperse layer);
//! 3. `analyze sim` → `sim/analysis/` (rolls, |u|² profile, zone width);
//! 4. `render sim` → `frames/` (synthetic top-view frames with truth);
//! 5. `track frames` → `tracks/` (located and linked large grains, with the bandpass and least
//!    of [`GRAIN_NOISE_SIZE_PX`] and the automatic least mass; kink lines by the ramp fit,
//!    a two-domain model, to the f/2 demodulation over [`KINK_PERIODS`] periods centred on each
//!    frame);
//! 6. the tracker held against the truth (grains: recall, precision, RMS; kinks: frames found,
//!    RMS of the mean line); `analyze tracks` → `tracks/analysis/` (trapping from the video
//!    alone: the tracker's grains and kink lines); only where the tracker's kink lines miss the
//!    truth by more than [`KINK_TOLERANCE_SIGMA`] σ or are found in under half the frames does
//!    the trapping analysis fall back to the render's truth kink lines, and the report says so;
//! 7. `compare --measured tracks --simulated sim` → `tracks/compare/`;
//! 8. `report.html`: one self-contained page (plots embedded) with every number and the
//!    commands that reproduce it.
//!
//! Each step runs the command's own code with the arguments parsed from the words a user
//! types ([`super::words::run`]), so the demo tests the product and its report lists the
//! exact command lines.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;

use crate::analysis::flow::FlowSummary;
use crate::analysis::scoring::{GrainScore, KinkScore, TruthGrain, score_grains, score_kinks};
use crate::io::columns::read_columns;
use crate::io::outdir::{Existing, OutputDir};
use crate::report::demo::{Facts, Stage};

/// Arguments of `kinkseg demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output folder (an earlier demo's output in it is replaced on a rerun; a folder that
    /// kinkseg did not write is refused).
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

/// Bandpass σ (px) for the demo's grains, chosen on the first half of a demo run's 90 frames
/// against the render's truth and checked on the second half (the automatic σ = d/4 lost the
/// partly buried grains). The least mass is the tracker's automatic one (since 2026-12-25, the
/// candidates of the first 8 frames pooled: on one frame of 384 × 60 px it found no grain
/// class and chose 8,800, recall 0.67); the hand-set values it replaced and their trials are
/// in docs/demo.md.
///
/// The demo's grains are of known size (the render's 3 σ), so the disk fit holds its radius at
/// d/2 (`track --fixed-radius`): a grain in the raft at the kink or partly buried shows part of
/// its disk, and a free radius shrank onto that part. On the demo's frames at minmass 7,000 it
/// took the recall from 0.828 to 0.845, the precision from 0.874 to 0.893, the RMS error from
/// 1.50 to 1.27 px and the trajectories from 14 to 13.
pub const GRAIN_NOISE_SIZE_PX: f64 = 2.0;

/// Linking of the demo's grains: search range in grain diameters, memory in frames, no velocity
/// predictor, trajectories shorter than [`LINK_MIN_LENGTH`] frames dropped. At the strobe (one
/// frame a period) a large grain on the fluidised surface jumps 3–13 px (0.5–2 σ) in a random
/// direction, so a predictor from the last step misleads and 12 px lost it; the box is periodic
/// in y, which `track` takes from camera.toml. Measured on one 90-frame demo run (7 grains):
/// search 12 px, memory 3, predictor: 174 trajectories; with y periodic 166; search 24 px,
/// memory 5, no predictor: 45; and stubs under 4 frames dropped: 11 (1.6 a grain, one of
/// them false), docs/tracking.md.
pub const LINK_SEARCH_DIAMETERS: f64 = 4.0 / 3.0;
/// See [`LINK_SEARCH_DIAMETERS`].
pub const LINK_MEMORY: usize = 5;
/// See [`LINK_SEARCH_DIAMETERS`].
/// Raised to 6 (2026-12-25): with the radius held, the one trajectory that matched no grain was
/// a 4–5 frame stub (12 trajectories, all matching a grain; the recall, from the located
/// features, is unchanged).
pub const LINK_MIN_LENGTH: usize = 6;
/// Gap closing over up to 20 frames (periods): a grain buried for a while keeps its id. On a
/// demo run's 90 frames (8 grains, 2026-12-24) it took the trajectories from 36 to 27; 45 and 90
/// frames gave 24, with the same 21 of them matching a grain (the rest are swaps in the raft at
/// the kink, which no gap closing mends), docs/tracking.md.
pub const LINK_GAP_CLOSE: usize = 20;

/// Trajectories in `tracks` (distinct `particle`) and grains in `truth` (distinct `id`).
pub fn trajectory_count(truth: &Path, tracks: &Path) -> anyhow::Result<(usize, usize)> {
    let t = read_columns(truth, &["id"])?;
    let k = read_columns(tracks, &["particle"])?;
    let distinct = |v: &[f64]| {
        let mut v: Vec<u64> = v.iter().map(|&x| x as u64).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    Ok((distinct(&k[0]), distinct(&t[0])))
}

/// Periods of the f/2 demodulation behind each frame's kink line (measured on the demo's
/// frames: 8, 12, 16, 24, 32 periods gave 6.1, 5.1, 5.0, 5.5, 5.3 px RMS; see docs/tracking.md).
pub const KINK_PERIODS: usize = 16;

/// Tracker against truth (CSV files of `frame, x, y, radius` and `frame, x, y` px); `period_y`
/// (px) for frames that tile in y ([`score_grains`]).
pub fn score(truth: &Path, features: &Path, period_y: Option<f64>) -> anyhow::Result<GrainScore> {
    let t = read_columns(truth, &["frame", "x", "y", "radius"])?;
    let f = read_columns(features, &["frame", "x", "y"])?;
    let truth: Vec<TruthGrain> = (0..t[0].len())
        .map(|i| TruthGrain {
            frame: t[0][i] as u64,
            x: t[1][i],
            y: t[2][i],
            radius: t[3][i],
        })
        .collect();
    let found: Vec<(u64, f64, f64)> = (0..f[0].len())
        .map(|i| (f[0][i] as u64, f[1][i], f[2][i]))
        .collect();
    Ok(score_grains(&truth, &found, period_y))
}

/// The tracker's kink lines are used for the trapping analysis when their mean line is within
/// this many σ of the truth (RMS over frames) and found in at least half the frames.
pub const KINK_TOLERANCE_SIGMA: f64 = 1.0;

/// Tracker kinks against truth (kinks CSVs with `frame` and `x` px columns).
pub fn kink_score(truth: &Path, found: &Path) -> anyhow::Result<KinkScore> {
    Ok(score_kinks(&mean_kink_x(truth)?, &mean_kink_x(found)?))
}

/// The mean x (px) of every kink point per frame of a kinks CSV with `frame` and `x` columns
/// (the tracker's `kinks.csv`, the render's `truth_kinks.csv`); frames without a kink absent.
pub fn mean_kink_x(path: &Path) -> anyhow::Result<BTreeMap<u64, f64>> {
    let c = read_columns(path, &["frame", "x"])?;
    Ok(crate::analysis::scoring::mean_kink_x(
        c[0].iter().zip(&c[1]).map(|(f, x)| (*f as u64, *x)),
    ))
}

/// Runs `kinkseg demo`.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    let out = &args.out;
    // Every argument first: nothing on disk is touched before they hold.
    if let Some(c) = args.cycles
        && !(c.is_finite() && c > 0.0)
    {
        bail!("--cycles {c}: production cycles must be a positive number of periods T");
    }
    if args.threads == Some(0) {
        bail!("--threads 0: give at least 1 (or leave it out for all cores)");
    }
    // Replaces only an earlier demo's output (the files its manifest lists); a folder that
    // kinkseg did not write is refused.
    let mut od = OutputDir::claim(out, "demo", Existing::Replace, false)?;
    od.files(["drive.wav", "drive.toml", "drive.png", "report.html"])?;
    for d in ["sim", "frames", "tracks"] {
        od.subdir(d)?;
    }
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
    let scene = crate::io::scenes::load_dem("demo")?;
    let (noise, periods) = (GRAIN_NOISE_SIZE_PX.to_string(), KINK_PERIODS.to_string());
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
    let search = (LINK_SEARCH_DIAMETERS * 3.0 * PX_PER_SIGMA).to_string();
    let (memory, min_length) = (LINK_MEMORY.to_string(), LINK_MIN_LENGTH.to_string());
    let gap_close = LINK_GAP_CLOSE.to_string();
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
                "--memory",
                &memory,
                "--no-predict",
                "--gap-close",
                &gap_close,
                "--min-length",
                &min_length,
                "--noise-size",
                &noise,
                "--fixed-radius",
                "--kink-period",
                "1",
                "--kink-method",
                "ramp",
                "--kink-periods",
                &periods,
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
        super::words::run(words)?;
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
    let grains = score(
        &out.join("frames/truth_particles.csv"),
        &out.join("tracks/features.csv"),
        super::track::tile_period(&out.join("frames/camera.toml")),
    )?;
    let (trajectories, truth_grains) = trajectory_count(
        &out.join("frames/truth_particles.csv"),
        &out.join("tracks/tracks.csv"),
    )?;
    let kinks = kink_score(
        &out.join("frames/truth_kinks.csv"),
        &out.join("tracks/kinks.csv"),
    )?;
    let tracker_kinks_ok = kinks.usable(KINK_TOLERANCE_SIGMA * PX_PER_SIGMA);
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
    let facts = Facts {
        wall_s: wall,
        threads: args.threads.unwrap_or_else(rayon::current_num_threads),
        grains,
        trajectories,
        truth_grains,
        kinks,
        tracker_kinks_used: tracker_kinks_ok,
        px_per_sigma: PX_PER_SIGMA,
        kink_tolerance_sigma: KINK_TOLERANCE_SIGMA,
        stages,
    };
    let report = out.join("report.html");
    crate::report::demo::write(out, &facts, &report)?;
    let analysis: FlowSummary = crate::io::summary::read(&out.join("sim/analysis/analysis.json"))?;
    println!(
        "demo: {wall:.0} s; zone width {:.2} mm; tracker recall {:.3}, precision {:.3}, RMS {:.3} px, {trajectories} trajectories for {truth_grains} grains; kinks found in {}/{} frames (RMS {:.1} px); trapping from {}; report: {}",
        analysis.zone_width_m * 1e3,
        grains.recall,
        grains.precision,
        grains.rms_px,
        kinks.found_frames,
        kinks.truth_frames,
        kinks.rms_px,
        if tracker_kinks_ok {
            "the video alone (the tracker's kink lines)"
        } else {
            "the tracker's grains and the truth's kink lines"
        },
        report.display()
    );
    Ok(())
}
