//! `kinkseg bench track`: the whole `kinkseg track` run (decode, locate, link, kinks, write)
//! timed on synthetic 1024×1024 frames of 300 large glass grains on a grainy bronze layer (a
//! moving kink with rafts of touching grains riding on it, the rest wandering), then scored
//! against the exact truth. The frames and `bench_truth.csv` (`frame, id, x, y, radius,
//! in_raft`) stay in `--dir` for the trackpy peer (`tracking/benches/peers/trackpy_peer.sh`).
//! The last line is machine-readable: `frames_per_s=… locate_link_frames_per_s=… threads=…`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use kinkseg_tracking::synth::{Grain, KinkShape, Style, raft, render, scatter, uniform};
use rayon::prelude::*;

/// Arguments of `kinkseg bench track`.
#[derive(Debug, Clone, Args)]
pub struct TrackBenchArgs {
    /// Frames to generate and track.
    #[arg(long, default_value_t = 40, value_name = "N")]
    pub frames: usize,
    /// Folder for the frames, the truth and the tracker's output (kept for the peer).
    #[arg(long, default_value = "kinkseg-bench-track", value_name = "DIR")]
    pub dir: PathBuf,
    /// Sub-pixel method to time (as `kinkseg track --refine`).
    #[arg(long, value_enum, default_value_t = crate::commands::track::RefineArg::Fit)]
    pub refine: crate::commands::track::RefineArg,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// Frame side, px.
pub const SIDE: usize = 1024;
/// Large grains per frame.
pub const GRAINS: usize = 300;
/// Large-grain radius, px.
pub const RADIUS: f64 = 8.0;

/// The benchmark's look: grainy bronze layer, glass grains with a moderate highlight.
pub fn style(kink: KinkShape) -> Style {
    Style {
        highlight: 90.0,
        kinks: vec![kink],
        domain_contrast: 30.0,
        ..Style::grainy(SIDE, SIDE)
    }
}

/// One truth row: frame, grain id, x, y (px), whether the grain is in a raft.
pub type TruthRow = (usize, usize, f64, f64, bool);

/// Writes the frames and the truth into `dir/frames`; returns the truth rows.
fn generate(dir: &Path, frames: usize) -> anyhow::Result<Vec<TruthRow>> {
    let fdir = dir.join("frames");
    let mut od = crate::io::outdir::OutputDir::claim(
        &fdir,
        "bench track",
        crate::io::outdir::Existing::Replace,
        false,
    )?;
    od.files((0..frames).map(|k| format!("frame_{k:05}.png")))?;
    // Three rafts of 4×5 touching grains on the kink, 240 loose grains away from it.
    let mut rafts: Vec<Grain> = Vec::new();
    for (k, y0) in [60.0, 400.0, 740.0].into_iter().enumerate() {
        rafts.extend(raft(
            480.0,
            y0,
            4,
            5,
            RADIUS,
            2.0 * RADIUS,
            0.3,
            10 + k as u64,
        ));
    }
    let loose: Vec<Grain> = scatter(SIDE, SIDE, 2000, RADIUS, 3.5 * RADIUS, RADIUS, 7)
        .into_iter()
        .filter(|g| g.x < 420.0 || g.x > 620.0)
        .take(GRAINS - rafts.len())
        .collect();
    let mut loose = loose;
    let vk = 1.5;
    let mut states = Vec::with_capacity(frames);
    for k in 0..frames {
        let kink = KinkShape {
            x0: 512.0 + vk * k as f64,
            amplitude: 10.0,
            wavelength: 700.0,
            phase: 0.0,
        };
        states.push((kink, rafts.clone(), loose.clone()));
        for g in rafts.iter_mut() {
            g.x += vk;
        }
        let u = uniform(2024 + k as u64, 2 * loose.len());
        for (i, g) in loose.iter_mut().enumerate() {
            g.x = (g.x + 2.0 * (u[2 * i] - 0.5)).clamp(RADIUS, SIDE as f64 - 1.0 - RADIUS);
            g.y = (g.y + 2.0 * (u[2 * i + 1] - 0.5)).clamp(RADIUS, SIDE as f64 - 1.0 - RADIUS);
        }
    }
    let rows: Vec<anyhow::Result<Vec<TruthRow>>> = states
        .par_iter()
        .enumerate()
        .map(|(k, (kink, rafts, loose))| {
            let mut all = rafts.clone();
            all.extend(loose.iter().copied());
            let f = render(&style(*kink), &all, k, 9000 + k as u64);
            let buf: Vec<u8> = f.pixels.iter().map(|&v| v as u8).collect();
            image::GrayImage::from_raw(SIDE as u32, SIDE as u32, buf)
                .context("frame buffer")?
                .save(fdir.join(format!("frame_{k:05}.png")))?;
            Ok(all
                .iter()
                .enumerate()
                .map(|(id, g)| (k, id, g.x, g.y, id < rafts.len()))
                .collect())
        })
        .collect();
    let mut truth = Vec::new();
    for r in rows {
        truth.extend(r?);
    }
    crate::io::atomic::write_atomic(&dir.join("bench_truth.csv"), |w| {
        writeln!(w, "frame,id,x,y,radius,in_raft")?;
        for &(k, id, x, y, r) in &truth {
            writeln!(w, "{k},{id},{x},{y},{RADIUS},{}", r as u8)?;
        }
        Ok(())
    })?;
    Ok(truth)
}

/// (recall, precision, RMS px, raft recall) of `found` (frame, x, y) against the truth.
pub fn score(
    truth: &[(usize, usize, f64, f64, bool)],
    found: &[(usize, f64, f64)],
    frames: usize,
) -> (f64, f64, f64, f64) {
    let (mut m, mut raft_m, mut raft_n, mut se) = (0usize, 0usize, 0usize, 0.0);
    for k in 0..frames {
        let t: Vec<(f64, f64)> = truth
            .iter()
            .filter(|r| r.0 == k)
            .map(|r| (r.2, r.3))
            .collect();
        let in_raft: Vec<bool> = truth.iter().filter(|r| r.0 == k).map(|r| r.4).collect();
        let f: Vec<(f64, f64)> = found
            .iter()
            .filter(|r| r.0 == k)
            .map(|r| (r.1, r.2))
            .collect();
        let (_, _, _, pairs) = kinkseg_tracking::synth::score(&t, &f, RADIUS);
        for &(i, j) in &pairs {
            se += (t[i].0 - f[j].0).powi(2) + (t[i].1 - f[j].1).powi(2);
            if in_raft[i] {
                raft_m += 1;
            }
        }
        raft_n += in_raft.iter().filter(|&&r| r).count();
        m += pairs.len();
    }
    (
        m as f64 / truth.len() as f64,
        m as f64 / found.len().max(1) as f64,
        (se / m.max(1) as f64).sqrt(),
        raft_m as f64 / raft_n.max(1) as f64,
    )
}

fn read_tracks(path: &Path) -> anyhow::Result<Vec<(usize, f64, f64)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        out.push((v[0].parse()?, v[2].parse()?, v[3].parse()?));
    }
    Ok(out)
}

/// Runs `kinkseg bench track`.
pub fn run(args: &TrackBenchArgs) -> anyhow::Result<()> {
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let mut od = crate::io::outdir::OutputDir::claim(
        &args.dir,
        "bench track",
        crate::io::outdir::Existing::Replace,
        false,
    )?;
    od.file("bench_truth.csv")?;
    od.subdir("frames")?;
    od.subdir("kinkseg-out")?;
    eprintln!(
        "generating {} frames of {SIDE}×{SIDE} with {GRAINS} grains in {} …",
        args.frames,
        args.dir.display()
    );
    let truth = generate(&args.dir, args.frames)?;
    let out = args.dir.join("kinkseg-out");
    let targs = crate::commands::track::TrackArgs {
        input: args.dir.join("frames").to_string_lossy().into_owned(),
        out: Some(out.clone()),
        preview: None,
        force: true,
        diameter: Some(2.0 * RADIUS),
        invert: crate::commands::track::InvertArg::Yes,
        separation: None,
        minmass: None,
        refine: args.refine,
        fixed_radius: false,
        noise_size: None,
        smoothing_size: None,
        search_range: Some(6.0),
        memory: 3,
        no_predict: false,
        max_subnet: 300,
        gap_close: 0,
        min_length: 1,
        frames: None,
        channel: None,
        max_frame_pixels: kinkseg_tracking::DEFAULT_MAX_PIXELS,
        skip_bad: false,
        format: crate::commands::track::FormatArg::Csv,
        overlay: None,
        kink_period: 0,
        kink_periods: 2,
        kink_min_contrast: 5.0,
        kink_method: crate::commands::track::KinkMethodArg::Crossing,
        kink_max_width: 160.0,
        kink_min_domain: 48.0,
        no_kinks: false,
        period_y: None,
        threads: Some(threads),
    };
    let t0 = std::time::Instant::now();
    crate::commands::track::run(&targs)?;
    let total = t0.elapsed().as_secs_f64();
    let toml_text = std::fs::read_to_string(out.join("track.toml"))?;
    let doc: toml::Table = toml::from_str(&toml_text)?;
    let t = doc["timings_s"].as_table().context("timings")?;
    let get = |k: &str| t[k].as_float().unwrap_or(0.0);
    // trackpy's locate + link has no kink profiles: they are timed apart (in the whole run).
    let locate_link = get("locate") + get("link") + get("resolve");
    let found = read_tracks(&out.join("tracks.csv"))?;
    let (recall, precision, rms, raft) = score(&truth, &found, args.frames);
    println!(
        "kinkseg track, {} frames {SIDE}×{SIDE}, {GRAINS} grains (d = {} px), refine {:?}, {threads} threads",
        args.frames,
        2.0 * RADIUS,
        args.refine
    );
    println!("| stage | s | frames/s |");
    println!("|---|---|---|");
    for (name, s) in [
        ("read+decode", get("read")),
        ("resolve (first frame)", get("resolve")),
        ("locate", get("locate")),
        ("kink profiles", get("kink_profiles")),
        ("link", get("link")),
        ("kinks", get("kinks")),
        ("write", get("write")),
    ] {
        println!(
            "| {name} | {s:.3} | {:.1} |",
            args.frames as f64 / s.max(1e-9)
        );
    }
    println!(
        "| locate+link | {locate_link:.3} | {:.1} |",
        args.frames as f64 / locate_link
    );
    println!(
        "| whole run | {total:.3} | {:.1} |",
        args.frames as f64 / total
    );
    println!(
        "accuracy: recall {recall:.4}, precision {precision:.4}, RMS {rms:.4} px, raft recall {raft:.4}"
    );
    println!(
        "frames_per_s={:.2} locate_link_frames_per_s={:.2} recall={recall:.4} precision={precision:.4} rms_px={rms:.4} raft_recall={raft:.4} threads={threads}",
        args.frames as f64 / total,
        args.frames as f64 / locate_link
    );
    Ok(())
}
