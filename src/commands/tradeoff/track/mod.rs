//! `kinkseg tradeoff track` (issue #8): what the camera's scale, noise and blur and the
//! tracker's sub-pixel method cost and change, measured on rendered kinematic frames with exact
//! truth.
//!
//! For each pixel scale (px per σ, σ the small-grain diameter; the large glass grains are
//! 650/165 = 3.94 σ across), the two scenes of [`frames`] are drawn once without noise; then
//! for each blur (Gaussian PSF σ, px) and noise level (white Gaussian, as a fraction of the
//! grain–background contrast) the frames are exposed and located with each `--refine` method
//! (`centroid`, `radial`, `fit`), the diameter given and `minmass` chosen automatically on the
//! first frame, as `kinkseg track` does. Per row:
//! - `rms_px`: the 2-D RMS error of isolated large grains against the truth;
//! - `crlb_px`: the Cramér–Rao bound on that RMS for the noise ([`crlb`]; s² includes the
//!   1/12 ADU² of rounding), and `rms_over_crlb`;
//! - `raft_recall`, `raft_rms_px`: grains with a neighbour within 1.1 diameters, found within one
//!   radius;
//! - `locate_fps`, `locate_link_fps`: frames per second of locate (and link) on the raft frames,
//!   one thread (the machine's load is in the provenance).
//!
//! Writes `track.csv`, `track.md` and `track.png` (error/CRLB against the cost per frame, one
//! series per method) into `--out`.

pub mod crlb;
pub mod frames;

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use kinkseg_tracking::link::{LinkParams, Linker};
use kinkseg_tracking::locate::{Features, LocateParams, RefineMethod, locate};
use kinkseg_tracking::pipeline::resolve;
use kinkseg_tracking::{Invert, LocateOptions};
use rayon::prelude::*;

use super::table::{Cell, Table, error_cost_plot, load_average, provenance};
use frames::{DrawnFrame, Kind, SHIFT_PX};

/// Arguments of `kinkseg tradeoff track`.
#[derive(Debug, Clone, Args)]
pub struct TrackArgs {
    /// Output folder (tables, plot); default kinkseg-tradeoff/track.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A small grid that runs in seconds (4 px per σ, blur 1 px, noise 0 and 30 %).
    #[arg(long)]
    pub quick: bool,
}

/// The grid of settings.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Pixels per small-grain diameter σ.
    pub px_per_sigma: Vec<f64>,
    /// PSF σ (px).
    pub blur_px: Vec<f64>,
    /// Noise standard deviation / grain–background contrast.
    pub noise_rel: Vec<f64>,
    /// Frames of the isolated-grain scene.
    pub isolated_frames: usize,
    /// Frames of the raft scene.
    pub raft_frames: usize,
}

impl Grid {
    /// The full study.
    pub fn full() -> Self {
        Grid {
            px_per_sigma: vec![3.0, 4.0, 6.0, 8.0],
            blur_px: vec![0.0, 1.0],
            noise_rel: vec![0.0, 0.01, 0.03, 0.1, 0.3],
            isolated_frames: 8,
            raft_frames: 6,
        }
    }
    /// The quick one (for tests).
    pub fn quick() -> Self {
        Grid {
            px_per_sigma: vec![4.0],
            blur_px: vec![1.0],
            noise_rel: vec![0.0, 0.3],
            isolated_frames: 3,
            raft_frames: 2,
        }
    }
}

/// The refinement methods, in table order.
pub const METHODS: [(RefineMethod, &str); 3] = [
    (RefineMethod::Centroid, "centroid"),
    (RefineMethod::Radial, "radial"),
    (RefineMethod::Fit, "fit"),
];

/// The columns of `track.csv`.
pub const COLUMNS: [&str; 19] = [
    "px_per_sigma",
    "large_diameter_px",
    "blur_px",
    "noise_rel",
    "noise_adu",
    "contrast_adu",
    "method",
    "isolated_grains",
    "recall",
    "precision",
    "rms_px",
    "crlb_px",
    "rms_over_crlb",
    "raft_grains",
    "raft_recall",
    "raft_rms_px",
    "raft_precision",
    "locate_fps",
    "locate_link_fps",
];

/// Extra clearance (px) beyond one diameter, plus 6 PSF σ, for a grain to count as isolated:
/// the derivative images of two grains then do not overlap.
const CLEARANCE_PX: f64 = 4.0;

/// Accuracy of one method on one set of frames.
#[derive(Debug, Default, Clone, Copy)]
struct Score {
    truth: usize,
    found: usize,
    matched: usize,
    se: f64,
    n_se: usize,
    raft: usize,
    raft_matched: usize,
    raft_se: f64,
}

fn located(frames: &[kinkseg_tracking::Frame], p: &LocateParams) -> (Vec<Features>, f64) {
    let mut secs = 0.0;
    let feats = frames
        .iter()
        .map(|f| {
            let t = Instant::now();
            let r = locate(f, p);
            secs += t.elapsed().as_secs_f64();
            r
        })
        .collect();
    (feats, secs)
}

/// Matches `feats` to the truth of `drawn`; `select(frame, grain)` picks the grains whose
/// error enters the RMS.
fn score(
    drawn: &[DrawnFrame],
    feats: &[Features],
    select: &dyn Fn(&DrawnFrame, usize) -> bool,
) -> Score {
    let mut s = Score::default();
    for (f, feat) in drawn.iter().zip(feats) {
        let t = frames::truth(f);
        let tp: Vec<(f64, f64)> = t.iter().map(|&(_, x, y)| (x, y)).collect();
        let fp: Vec<(f64, f64)> = feat.x.iter().copied().zip(feat.y.iter().copied()).collect();
        let r = f.grains.first().map_or(1.0, |g| g.r_px);
        let (_, _, _, pairs) = kinkseg_tracking::synth::score(&tp, &fp, r);
        s.truth += tp.len();
        s.found += fp.len();
        s.matched += pairs.len();
        let rafted: Vec<bool> = t.iter().map(|&(i, _, _)| frames::in_raft(f, i)).collect();
        s.raft += rafted.iter().filter(|&&b| b).count();
        for &(i, j) in &pairs {
            let e2 = (tp[i].0 - fp[j].0).powi(2) + (tp[i].1 - fp[j].1).powi(2);
            if select(f, t[i].0) {
                s.se += e2;
                s.n_se += 1;
            }
            if rafted[i] {
                s.raft_matched += 1;
                s.raft_se += e2;
            }
        }
    }
    s
}

/// Per isolated grain of every frame: the Fisher sums at `blur_px`.
fn fishers(
    drawn: &[DrawnFrame],
    sensor: &kinkseg_sim::render::Sensor,
    clearance: f64,
    margin: f64,
) -> Vec<crlb::Fisher> {
    drawn
        .par_iter()
        .map(|f| {
            let sh = f
                .shifted
                .as_ref()
                .expect("isolated frames are drawn with shifts");
            let mu: Vec<Vec<f64>> = sh.iter().map(|r| frames::mean_counts(r, sensor)).collect();
            let dx = crlb::derivative(&mu[0], &mu[1], SHIFT_PX);
            let dy = crlb::derivative(&mu[2], &mu[3], SHIFT_PX);
            let w = f.base.width;
            (0..f.grains.len())
                .filter(|&i| frames::isolated(f, i, clearance, margin))
                .map(|i| {
                    let g = &f.grains[i];
                    let reach = g.r_px + 2.0 + 3.0 * sensor.psf_sigma_px;
                    crlb::fisher(&dx, &dy, w, (g.x_px, g.y_px), reach)
                })
                .collect::<Vec<_>>()
        })
        .flatten()
        .collect()
}

fn ratio(a: usize, b: usize) -> f64 {
    a as f64 / b.max(1) as f64
}

fn rms(se: f64, n: usize) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        (se / n as f64).sqrt()
    }
}

/// The study's rows, one per (px per σ, blur, noise, method), in that nesting.
pub fn study(grid: &Grid, log: &mut dyn FnMut(&str)) -> anyhow::Result<Table> {
    let mut table = Table::new(&COLUMNS, "");
    let blur_max = grid.blur_px.iter().copied().fold(0.0, f64::max);
    for (ip, &px) in grid.px_per_sigma.iter().enumerate() {
        let t0 = Instant::now();
        let iso = frames::scene(Kind::Isolated, px, grid.isolated_frames)?;
        let raft = frames::scene(Kind::Raft, px, grid.raft_frames)?;
        let iso_drawn = frames::draw_all(&iso, true);
        let raft_drawn = frames::draw_all(&raft, false);
        let d_px = iso.run.scene.large.diameter_m / iso.camera.m_per_px;
        log(&format!(
            "{px} px/σ: {} × {} px, large grains {d_px:.1} px, drawn in {:.1} s",
            iso.camera.width,
            iso.camera.height,
            t0.elapsed().as_secs_f64()
        ));
        let clearance = d_px + CLEARANCE_PX + 6.0 * blur_max;
        let margin = 0.5 * d_px + CLEARANCE_PX + 3.0 * blur_max;
        let contrast = frames::contrast(&iso_drawn, &frames::sensor(0.0, 0.0));
        for (ib, &blur_px) in grid.blur_px.iter().enumerate() {
            let fisher = fishers(&iso_drawn, &frames::sensor(blur_px, 0.0), clearance, margin);
            for (inz, &noise_rel) in grid.noise_rel.iter().enumerate() {
                let noise_adu = noise_rel * contrast;
                let sensor = frames::sensor(blur_px, noise_adu);
                let s2 = noise_adu * noise_adu + 1.0 / 12.0;
                let crlb_sq =
                    fisher.iter().map(|f| f.crlb_sq(s2)).sum::<f64>() / fisher.len().max(1) as f64;
                let seed = |k: usize, set: u64| {
                    (((ip * 16 + ib) * 16 + inz) as u64) << 32 | set << 24 | k as u64
                };
                let expose = |drawn: &[DrawnFrame], set: u64| -> Vec<kinkseg_tracking::Frame> {
                    drawn
                        .par_iter()
                        .enumerate()
                        .map(|(k, f)| frames::exposure(&f.base, &sensor, seed(k, set), k))
                        .collect()
                };
                let (iso_frames, raft_frames) = (expose(&iso_drawn, 1), expose(&raft_drawn, 2));
                for (method, name) in METHODS {
                    let opts = LocateOptions {
                        diameter: Some(d_px),
                        invert: Invert::Yes,
                        refine: method,
                        ..LocateOptions::default()
                    };
                    let (p_iso, ..) = resolve(&iso_frames[0], &opts)?;
                    let (iso_feats, _) = located(&iso_frames, &p_iso);
                    let is_iso =
                        |f: &DrawnFrame, i: usize| frames::isolated(f, i, clearance, margin);
                    let si = score(&iso_drawn, &iso_feats, &is_iso);
                    let (p_raft, ..) = resolve(&raft_frames[0], &opts)?;
                    let (raft_feats, locate_s) = located(&raft_frames, &p_raft);
                    let mut linker = Linker::new(LinkParams {
                        search_range: 0.5 * d_px,
                        memory: 3,
                        predict: true,
                        max_subnet: 300,
                        period_y: None,
                        gap_close: 0,
                    });
                    let t = Instant::now();
                    for (slot, f) in raft_feats.iter().enumerate() {
                        linker.push(slot, &f.y, &f.x);
                    }
                    let link_s = t.elapsed().as_secs_f64();
                    let sr = score(&raft_drawn, &raft_feats, &|_, _| false);
                    let n = raft_frames.len() as f64;
                    let rms_px = rms(si.se, si.n_se);
                    let crlb_px = crlb_sq.sqrt();
                    table.push(vec![
                        px.into(),
                        d_px.into(),
                        blur_px.into(),
                        noise_rel.into(),
                        noise_adu.into(),
                        contrast.into(),
                        name.into(),
                        Cell::Num(si.n_se as f64),
                        ratio(si.matched, si.truth).into(),
                        ratio(si.matched, si.found).into(),
                        rms_px.into(),
                        crlb_px.into(),
                        (rms_px / crlb_px).into(),
                        Cell::Num(sr.raft as f64),
                        ratio(sr.raft_matched, sr.raft).into(),
                        rms(sr.raft_se, sr.raft_matched).into(),
                        ratio(sr.matched, sr.found).into(),
                        (n / locate_s).into(),
                        (n / (locate_s + link_s)).into(),
                    ]);
                }
            }
        }
        log(&format!(
            "{px} px/σ done in {:.1} s ({} isolated grain images, contrast {contrast:.1} ADU)",
            t0.elapsed().as_secs_f64(),
            iso_drawn
                .iter()
                .map(|f| (0..f.grains.len())
                    .filter(|&i| frames::isolated(f, i, clearance, margin))
                    .count())
                .sum::<usize>()
        ));
    }
    Ok(table)
}

/// Runs the study.
pub fn run(args: &TrackArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out("track"));
    let _od = super::claim_out(&out, &["track.csv", "track.md", "track.png"], &[])?;
    let grid = if args.quick {
        Grid::quick()
    } else {
        Grid::full()
    };
    let load = load_average();
    let t0 = Instant::now();
    let mut table = study(&grid, &mut |m| eprintln!("tradeoff track: {m}"))?;
    let command = format!(
        "kinkseg tradeoff track{}",
        if args.quick { " --quick" } else { "" }
    );
    table.provenance = provenance(&command, &load, t0.elapsed().as_secs_f64());
    table.write(&out, "track")?;
    let col = |n: &str| table.column(n);
    let (ratio, lf) = (col("rms_over_crlb"), col("locate_link_fps"));
    let noise = col("noise_rel");
    let mi = COLUMNS
        .iter()
        .position(|c| *c == "method")
        .expect("method column");
    let points: Vec<(String, f64, f64)> = table
        .rows
        .iter()
        .enumerate()
        .filter(|(i, _)| noise[*i].is_some_and(|n| n > 0.0))
        .filter_map(|(i, r)| {
            let Cell::Text(m) = &r[mi] else { return None };
            Some((m.clone(), 1e3 / lf[i]?, ratio[i]?))
        })
        .collect();
    error_cost_plot(
        &out.join("track.png"),
        "localisation error against cost (noise > 0)",
        "locate + link, ms per frame (1 thread)",
        "RMS error / Cramér–Rao bound",
        &points,
    )?;
    println!(
        "tradeoff track: {} rows in {} (track.csv, track.md, track.png), {:.0} s",
        table.rows.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
