//! `kinkseg track INPUT --out TRACKDIR`: frames (folder, glob, multi-page TIFF, video, .cine)
//! → `features.csv`, `tracks.csv`, `kinks.csv` (or Parquet), `track.toml` with every parameter
//! used, a copy of the input's `camera.toml`, and an optional overlay PNG (docs/file-formats.md). The
//! work is [`kinkseg_tracking::pipeline::track`]; this module parses, reports and writes.
//! Units: px and frames (calibration stays in camera.toml, applied in analysis).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use crate::commands::track_preview::{dot, grey, line};
use crate::commands::track_toml::{RunInputs, track_toml};
use crate::io::outdir::{Existing, OutputDir};
use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use kinkseg_tracking::kinks::{KinkMethod, KinkParams};
use kinkseg_tracking::link::LinkParams;
use kinkseg_tracking::locate::RefineMethod;
use kinkseg_tracking::pipeline::{LocateOptions, TrackConfig, TrackOutput, track};
use kinkseg_tracking::{FrameReader, FrameSelection, InputOptions, Invert};

/// `--invert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InvertArg {
    /// Decide from the first frame (dark grains give a negatively skewed frame).
    Auto,
    /// Dark grains on a bright layer.
    Yes,
    /// Bright grains.
    No,
}

/// `--refine`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RefineArg {
    /// trackpy's iterative centre of brightness (with trackpy's defaults: compatible output).
    Centroid,
    /// Radial symmetry (Parthasarathy 2012).
    Radial,
    /// Robust soft-edged disk fit (default: the most accurate measured).
    Fit,
}

/// `--format`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Comma-separated text.
    Csv,
    /// Apache Parquet.
    Parquet,
}

/// `--kink-method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum KinkMethodArg {
    /// Crossing on single frames; with --kink-period, per frame crossing where the transition
    /// is sharp, ramp where it is wide (> 24 px); the choice counted in track.toml.
    Auto,
    /// Threshold crossings chained along y: curved kinks, sharp transitions.
    Crossing,
    /// Domain model (two plateaus, a linear ramp) over periods centred on the frame: wide ones.
    Ramp,
}

/// Arguments of `kinkseg track`.
#[derive(Debug, Clone, Args)]
pub struct TrackArgs {
    /// Frames: a PNG/TIFF folder, a glob ('frames/*.png'), a multi-page TIFF, a .cine, a video.
    pub input: String,
    /// Output folder (created; a folder of an earlier track run is replaced only with --force).
    #[arg(long, value_name = "TRACKDIR", required_unless_present = "preview")]
    pub out: Option<PathBuf>,
    /// Preview instead of a run: locate on 3 frames spread over the input, draw the kept and
    /// rejected candidates and the mass histogram into DIR, and stop (no linking).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["out", "overlay"])]
    pub preview: Option<PathBuf>,
    /// Replace an earlier `kinkseg track` output in --out (only the files it wrote).
    #[arg(long)]
    pub force: bool,
    /// Grain diameter, px (default: estimated from the first frame and reported).
    #[arg(long, value_name = "PX")]
    pub diameter: Option<f64>,
    /// Dark grains on a bright layer (yes), bright grains (no), or decide (auto).
    #[arg(long, value_enum, default_value_t = InvertArg::Auto)]
    pub invert: InvertArg,
    /// Minimum centre separation, px (default: d + 1 for centroid as trackpy, else 0.35 d).
    #[arg(long, value_name = "PX")]
    pub separation: Option<f64>,
    /// Minimum integrated brightness (trackpy's minmass; default: automatic, see track.toml).
    #[arg(long, value_name = "COUNTS")]
    pub minmass: Option<f64>,
    /// Sub-pixel method.
    #[arg(long, value_enum, default_value_t = RefineArg::Fit)]
    pub refine: RefineArg,
    /// With `--refine fit`: hold the fitted disk's radius at diameter/2, for grains of known
    /// size (rendered frames, a lab's large grains with --diameter their size in px): a grain
    /// in a raft or partly buried keeps its centre instead of the centre of its visible part.
    #[arg(long)]
    pub fixed_radius: bool,
    /// Bandpass Gaussian σ, px (default 1 for centroid, d/4 otherwise).
    #[arg(long, value_name = "PX")]
    pub noise_size: Option<f64>,
    /// Bandpass background box, px, odd (default d for centroid, 8d + 1 otherwise).
    #[arg(long, value_name = "PX")]
    pub smoothing_size: Option<usize>,
    /// Largest displacement between frames after prediction, px (default d/2).
    #[arg(long, value_name = "PX")]
    pub search_range: Option<f64>,
    /// Frames a grain may vanish and keep its id.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub memory: usize,
    /// Switch off the velocity predictor (trackpy's default linking).
    #[arg(long)]
    pub no_predict: bool,
    /// After the last frame, join trajectories across gaps of up to N frames, within the
    /// search range times √gap (a grain buried for a while keeps its id); 0: off.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub gap_close: usize,
    /// Largest linking subnetwork solved at full range (larger ones are split and counted).
    #[arg(long, default_value_t = 300, value_name = "N")]
    pub max_subnet: usize,
    /// Shortest trajectory written to tracks.csv, points (trackpy's filter_stubs).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub min_length: usize,
    /// Frames to use, A:B[:STEP] (B exclusive; numbers stay those of the input).
    #[arg(long, value_name = "A:B[:STEP]")]
    pub frames: Option<String>,
    /// Colour frames: which channel (0-based; 1 = green).
    #[arg(long, value_name = "N")]
    pub channel: Option<usize>,
    /// Largest frame the tracker decodes, in pixels (a frame over it is refused before its
    /// pixels are read: about 4 B a pixel in memory).
    #[arg(long, value_name = "PX", default_value_t = kinkseg_tracking::DEFAULT_MAX_PIXELS)]
    pub max_frame_pixels: usize,
    /// Skip unreadable frames with a warning (they stay gaps), instead of stopping.
    #[arg(long)]
    pub skip_bad: bool,
    /// Table format.
    #[arg(long, value_enum, default_value_t = FormatArg::Csv)]
    pub format: FormatArg,
    /// Draw the trajectories and kinks over the first frame into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub overlay: Option<PathBuf>,
    /// Frames per drive period T: kinks from the change over one period (0: brightness only).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub kink_period: usize,
    /// With --kink-period N: demodulate the f/2 alternation over this many periods (≥ 2; 2 is
    /// the plain difference). More periods: more contrast against the grains' texture.
    #[arg(long, default_value_t = 2, value_name = "M")]
    pub kink_periods: usize,
    /// Least domain contrast for a kink, in within-domain standard deviations of the profile
    /// (pure noise gives about 2.7; lower finds weaker kinks and more false ones).
    #[arg(long, default_value_t = 5.0, value_name = "C")]
    pub kink_min_contrast: f64,
    /// How kink lines are found in the (demodulated) profile.
    #[arg(long, value_enum, default_value_t = KinkMethodArg::Auto)]
    pub kink_method: KinkMethodArg,
    /// With --kink-method ramp: the widest domain transition fitted, px.
    #[arg(long, default_value_t = 160.0, value_name = "PX")]
    pub kink_max_width: f64,
    /// With --kink-method ramp: the narrowest domain either side of a kink, px.
    #[arg(long, default_value_t = 48.0, value_name = "PX")]
    pub kink_min_domain: f64,
    /// Do not look for kinks.
    #[arg(long)]
    pub no_kinks: bool,
    /// The period of y in px for linking (a grain leaving through the top edge comes back
    /// through the bottom); 0: none. Default: the frames' height when their camera.toml says
    /// they render a periodic simulation box (`source = "dem:…"`), else none.
    #[arg(long, value_name = "PX")]
    pub period_y: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

impl TrackArgs {
    /// The tracker configuration these arguments ask for.
    pub fn config(&self) -> TrackConfig {
        let d = TrackConfig::default();
        TrackConfig {
            locate: LocateOptions {
                diameter: self.diameter,
                invert: match self.invert {
                    InvertArg::Auto => Invert::Auto,
                    InvertArg::Yes => Invert::Yes,
                    InvertArg::No => Invert::No,
                },
                separation: self.separation,
                minmass: self.minmass,
                refine: match self.refine {
                    RefineArg::Centroid => RefineMethod::Centroid,
                    RefineArg::Radial => RefineMethod::Radial,
                    RefineArg::Fit => RefineMethod::Fit,
                },
                noise_size: self.noise_size,
                smoothing_size: self.smoothing_size,
                edges: None,
                fixed_radius: self.fixed_radius,
            },
            link: LinkParams {
                search_range: self.search_range.unwrap_or(0.0),
                memory: self.memory,
                predict: !self.no_predict,
                max_subnet: self.max_subnet,
                period_y: self.period_y.filter(|&p| p > 0.0),
                gap_close: self.gap_close,
            },
            min_length: self.min_length,
            kinks: KinkParams {
                period_frames: self.kink_period,
                periods: self.kink_periods,
                min_contrast: self.kink_min_contrast,
                enabled: !self.no_kinks,
                method: match self.kink_method {
                    KinkMethodArg::Auto => KinkMethod::Auto,
                    KinkMethodArg::Crossing => KinkMethod::Crossing,
                    KinkMethodArg::Ramp => KinkMethod::Ramp,
                },
                ramp_max_px: self.kink_max_width,
                min_domain_px: self.kink_min_domain,
                ..KinkParams::default()
            },
            skip_bad: self.skip_bad,
            batch: d.batch,
            tile_y: false,
        }
    }
}

/// Runs `kinkseg track`.
pub fn run(args: &TrackArgs) -> anyhow::Result<()> {
    match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(|| run_inner(args)),
        None => run_inner(args),
    }
}

/// The run's configuration with what the input's camera.toml in `folder` says: the periodic
/// view's height as the linking period (unless `--period-y` is given) and whether frames tile
/// in y.
fn camera_config(args: &TrackArgs, folder: &Path) -> TrackConfig {
    let mut cfg = args.config();
    let camera = folder.join("camera.toml");
    if args.period_y.is_none() {
        cfg.link.period_y = periodic_view_height(&camera);
    }
    cfg.tile_y = camera_says(&camera, "tiles_y");
    cfg
}

/// The frames' height in px when `camera` (the input's camera.toml, if any) says they render a
/// simulation box, which is periodic in y with the view one period high; else `None`.
fn periodic_view_height(camera: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(camera).ok()?;
    let t: toml::Table = toml::from_str(&text).ok()?;
    let dem = t
        .get("source")
        .and_then(toml::Value::as_str)
        .is_some_and(|s| s.starts_with("dem:"));
    let h = t.get("height_px").and_then(toml::Value::as_integer)?;
    (dem && h > 0).then_some(h as f64)
}

/// Whether `camera` (the input's camera.toml, if any) sets the boolean `key` true.
fn camera_says(camera: &Path, key: &str) -> bool {
    std::fs::read_to_string(camera)
        .ok()
        .and_then(|text| toml::from_str::<toml::Table>(&text).ok())
        .and_then(|t| t.get(key).and_then(toml::Value::as_bool))
        .unwrap_or(false)
}

/// The period in y (px) of frames that tile in y (camera.toml `tiles_y = true`, its
/// `height_px`), for scoring them against their truth; `None` otherwise.
pub(crate) fn tile_period(camera: &Path) -> Option<f64> {
    if !camera_says(camera, "tiles_y") {
        return None;
    }
    std::fs::read_to_string(camera)
        .ok()
        .and_then(|text| toml::from_str::<toml::Table>(&text).ok())
        .and_then(|t| t.get("height_px").and_then(toml::Value::as_integer))
        .filter(|&h| h > 0)
        .map(|h| h as f64)
}

/// The largest grain diameter `--diameter` may give (px): the locate's kernels and margins
/// grow with it (10,000 px asked 6.2 GB; 1e9 never finished). Larger grains than this on a
/// camera frame are not grains to locate; bin the frames instead.
pub const MAX_DIAMETER_PX: f64 = 1000.0;

/// Every numeric flag checked before anything is read or written: the flag and its value named.
fn check_numbers(args: &TrackArgs) -> anyhow::Result<()> {
    let positive = [
        ("--diameter", args.diameter),
        ("--separation", args.separation),
        ("--noise-size", args.noise_size),
        ("--search-range", args.search_range),
    ];
    for (flag, v) in positive {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            bail!("{flag} {v}: must be a finite number of px > 0");
        }
    }
    if let Some(d) = args.diameter
        && d > MAX_DIAMETER_PX
    {
        bail!(
            "--diameter {d}: at most {MAX_DIAMETER_PX} px (the locate's kernels grow with the diameter); bin the frames for grains this large"
        );
    }
    if let Some(p) = args.period_y
        && !(p.is_finite() && p >= 0.0)
    {
        bail!("--period-y {p}: must be a finite period in px > 0, or 0 for none");
    }
    if let Some(m) = args.minmass
        && !(m.is_finite() && m >= 0.0)
    {
        bail!(
            "--minmass {m}: must be a finite integrated brightness ≥ 0 (or leave it out: automatic)"
        );
    }
    if !(args.kink_min_contrast.is_finite() && args.kink_min_contrast >= 0.0) {
        bail!(
            "--kink-min-contrast {}: must be a finite number ≥ 0",
            args.kink_min_contrast
        );
    }
    if args.fixed_radius && !matches!(args.refine, RefineArg::Fit) {
        bail!(
            "--fixed-radius with --refine {}: only with --refine fit (the radius held is the disk fit's)",
            match args.refine {
                RefineArg::Radial => "radial",
                _ => "centroid",
            }
        );
    }
    Ok(())
}

fn run_inner(args: &TrackArgs) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    check_numbers(args)?;
    if !(args.kink_max_width.is_finite() && args.kink_max_width > 0.0) {
        bail!(
            "--kink-max-width {}: must be a positive width in px",
            args.kink_max_width
        );
    }
    if !(args.kink_min_domain.is_finite() && args.kink_min_domain >= 0.0) {
        bail!(
            "--kink-min-domain {}: must be a width ≥ 0 px",
            args.kink_min_domain
        );
    }
    if args.kink_periods < 2 {
        bail!(
            "--kink-periods {}: at least 2 (2 is the plain difference of two frames one period apart)",
            args.kink_periods
        );
    }
    let selection = match &args.frames {
        Some(s) => FrameSelection::parse(s)?,
        None => FrameSelection::default(),
    };
    let opts = InputOptions {
        channel: args.channel,
        selection,
        max_pixels: Some(args.max_frame_pixels),
    };
    let out_dir = match (&args.preview, &args.out) {
        (Some(dir), _) => {
            // The preview resolves and locates as the run will: the camera's periodic view too.
            let folder = FrameReader::open(&args.input, &opts)
                .with_context(|| format!("opening {}", args.input))?
                .folder();
            let pa = crate::commands::track_preview::PreviewArgs {
                input: &args.input,
                opts: &opts,
                cfg: camera_config(args, &folder),
                force: args.force,
            };
            return crate::commands::track_preview::run(&pa, dir);
        }
        (None, Some(o)) => o.as_path(),
        (None, None) => bail!("--out TRACKDIR is needed (or --preview DIR)"),
    };
    let mut reader =
        FrameReader::open(&args.input, &opts).with_context(|| format!("opening {}", args.input))?;
    let overlay_inside = match &args.overlay {
        Some(p) => overlay_name(p, out_dir)?,
        None => None,
    };
    let mut od = OutputDir::claim(out_dir, "track", Existing::RefuseUnlessForced, args.force)?;
    let ext = match args.format {
        FormatArg::Csv => "csv",
        FormatArg::Parquet => "parquet",
    };
    let mut names: Vec<String> = ["features", "tracks", "kinks"]
        .iter()
        .map(|n| format!("{n}.{ext}"))
        .collect();
    names.extend(["track.toml".into(), "camera.toml".into()]);
    names.extend(overlay_inside);
    od.files(&names)?;
    let cfg = camera_config(args, &reader.folder());
    let tty = std::io::stderr().is_terminal();
    let bar = if tty {
        let b = match reader.total() {
            Some(n) => indicatif::ProgressBar::new(n as u64),
            None => indicatif::ProgressBar::no_length(),
        };
        b.set_style(indicatif::ProgressStyle::with_template(
            "track {bar:40} {pos}/{len} frames ({per_sec}, eta {eta})",
        )?);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let description = reader.describe();
    let kind = reader.kind();
    let cine = reader.cine_info().cloned();
    let folder = reader.folder();
    let mut warnings = Vec::new();
    let out = track(
        &mut reader,
        &cfg,
        &mut |p| bar.set_position(p.done as u64),
        &mut |w| {
            bar.suspend(|| eprintln!("warning: {w}"));
            warnings.push(w.to_string());
        },
    )?;
    bar.finish_and_clear();
    let t_write = std::time::Instant::now();
    write_tables(&out, out_dir, args.format)?;
    let camera = folder.join("camera.toml");
    let camera_copied = camera.is_file();
    if camera_copied {
        let text =
            std::fs::read(&camera).with_context(|| format!("reading {}", camera.display()))?;
        crate::io::atomic::write_atomic(&out_dir.join("camera.toml"), |w| Ok(w.write_all(&text)?))?;
    }
    if let Some(path) = &args.overlay {
        write_overlay(&out, path)?;
    }
    let write_s = t_write.elapsed().as_secs_f64();
    let p = out.params.as_ref().expect("params resolved");
    let toml_text = track_toml(
        &RunInputs {
            input: &args.input,
            frames: args.frames.as_deref(),
            channel: args.channel,
            format: match args.format {
                FormatArg::Csv => "csv",
                FormatArg::Parquet => "parquet",
            },
            threads: args.threads.unwrap_or_else(rayon::current_num_threads),
        },
        &cfg,
        &out,
        &description,
        kind,
        cine.as_ref(),
        camera_copied,
        write_s,
        started.elapsed().as_secs_f64(),
    )?;
    crate::io::atomic::write_atomic(&out_dir.join("track.toml"), |w| {
        Ok(w.write_all(toml_text.as_bytes())?)
    })?;
    let kept = out.features.keep.iter().filter(|&&k| k).count();
    let particles: std::collections::BTreeSet<usize> = out
        .features
        .particle
        .iter()
        .zip(&out.features.keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    let kinks: std::collections::BTreeSet<usize> = out.kinks.kink.iter().copied().collect();
    println!("input: {description}");
    println!(
        "diameter {:.2} px{}, invert {}{}, minmass {:.1}{}, refine {:?}{}",
        p.diameter,
        if out.diameter_estimated {
            " (estimated)"
        } else {
            ""
        },
        p.invert,
        if out.invert_auto { " (auto)" } else { "" },
        p.minmass,
        if out.minmass_auto { " (auto)" } else { "" },
        p.refine,
        if p.fixed_radius {
            " (radius held at d/2)"
        } else {
            ""
        }
    );
    println!(
        "{} frames, {} features, {} in {} trajectories of ≥ {} points, {} kink(s); {} frame(s) skipped",
        out.frames.len(),
        out.features.frame.len(),
        kept,
        particles.len(),
        args.min_length,
        kinks.len(),
        out.bad_frames.len()
    );
    if out.features.frame.is_empty() {
        println!(
            "no grains found in any frame: the tables are empty (if there are grains, check --invert, --minmass and --diameter)"
        );
    }
    if out.link_stats.oversize_subnets > 0 {
        println!(
            "note: {} linking subnetwork(s) larger than {} sources were split by shrinking the search range (largest {})",
            out.link_stats.oversize_subnets, args.max_subnet, out.link_stats.largest_subnet
        );
    }
    let t = &out.timings;
    let total = started.elapsed().as_secs_f64();
    println!(
        "time: read {:.2} s, locate {:.2} s, kink profiles {:.2} s, link {:.2} s, kinks {:.2} s, write {:.2} s, total {:.2} s ({:.1} frames/s)",
        t.read_s,
        t.locate_s,
        t.profiles_s,
        t.link_s,
        t.kinks_s,
        write_s,
        total,
        out.frames.len() as f64 / total
    );
    println!(
        "wrote {}/{{features,tracks,kinks}}.{ext}, track.toml{}",
        out_dir.display(),
        if camera_copied { ", camera.toml" } else { "" }
    );
    Ok(())
}

/// The overlay's name inside `out` (named in its manifest), or `None` for a path elsewhere,
/// which must not exist: kinkseg keeps no record of files outside an output folder, so it never
/// replaces one (even with --force).
fn overlay_name(path: &Path, out: &Path) -> anyhow::Result<Option<String>> {
    let parent = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let same = match (parent.canonicalize(), out.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => parent == out,
    };
    if same && let Some(name) = path.file_name() {
        return Ok(Some(name.to_string_lossy().into_owned()));
    }
    if path.exists() {
        bail!(
            "--overlay {}: exists, outside --out {} (where kinkseg keeps a record of what it wrote): choose a new file, or a name inside --out",
            path.display(),
            out.display()
        );
    }
    Ok(None)
}

/// Writes features, tracks and kinks in the chosen format.
fn write_tables(out: &TrackOutput, dir: &Path, format: FormatArg) -> anyhow::Result<()> {
    let ft = &out.features;
    let f = &ft.f;
    let n = ft.frame.len();
    let kept: Vec<usize> = (0..n).filter(|&i| ft.keep[i]).collect();
    let k = &out.kinks;
    match format {
        FormatArg::Csv => {
            crate::io::atomic::write_atomic(&dir.join("features.csv"), |w| {
                writeln!(w, "frame,x,y,mass,size,ecc,signal,raw_mass,ep")?;
                for i in 0..n {
                    writeln!(
                        w,
                        "{},{},{},{},{},{},{},{},{}",
                        ft.frame[i],
                        f.x[i],
                        f.y[i],
                        f.mass[i],
                        f.size[i],
                        f.ecc[i],
                        f.signal[i],
                        f.raw_mass[i],
                        f.ep[i]
                    )?;
                }
                Ok(())
            })?;
            crate::io::atomic::write_atomic(&dir.join("tracks.csv"), |w| {
                writeln!(w, "frame,particle,x,y,mass,size,ecc,signal,raw_mass,ep")?;
                for &i in &kept {
                    writeln!(
                        w,
                        "{},{},{},{},{},{},{},{},{},{}",
                        ft.frame[i],
                        ft.particle[i],
                        f.x[i],
                        f.y[i],
                        f.mass[i],
                        f.size[i],
                        f.ecc[i],
                        f.signal[i],
                        f.raw_mass[i],
                        f.ep[i]
                    )?;
                }
                Ok(())
            })?;
            crate::io::atomic::write_atomic(&dir.join("kinks.csv"), |w| {
                writeln!(w, "frame,kink,y,x")?;
                for i in 0..k.frame.len() {
                    writeln!(w, "{},{},{},{}", k.frame[i], k.kink[i], k.y[i], k.x[i])?;
                }
                Ok(())
            })?;
        }
        FormatArg::Parquet => {
            use polars::prelude::*;
            // Integers as int64, as pandas and trackpy keep `frame` and `particle`.
            let u = |v: Vec<i64>, name: &str| Column::new(name.into(), v);
            let fl = |v: Vec<f64>, name: &str| Column::new(name.into(), v);
            let pick = |v: &[f64], idx: &[usize]| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
            let all: Vec<usize> = (0..n).collect();
            let table = |idx: &[usize], with_particle: bool| -> PolarsResult<DataFrame> {
                let mut cols = vec![u(
                    idx.iter().map(|&i| ft.frame[i] as i64).collect(),
                    "frame",
                )];
                if with_particle {
                    cols.push(u(
                        idx.iter().map(|&i| ft.particle[i] as i64).collect(),
                        "particle",
                    ));
                }
                for (name, v) in [
                    ("x", &f.x),
                    ("y", &f.y),
                    ("mass", &f.mass),
                    ("size", &f.size),
                    ("ecc", &f.ecc),
                    ("signal", &f.signal),
                    ("raw_mass", &f.raw_mass),
                    ("ep", &f.ep),
                ] {
                    cols.push(fl(pick(v, idx), name));
                }
                DataFrame::new(idx.len(), cols)
            };
            let mut features = table(&all, false)?;
            let mut tracks = table(&kept, true)?;
            let mut kinks = DataFrame::new(
                k.frame.len(),
                vec![
                    u(k.frame.iter().map(|&v| v as i64).collect(), "frame"),
                    u(k.kink.iter().map(|&v| v as i64).collect(), "kink"),
                    fl(k.y.clone(), "y"),
                    fl(k.x.clone(), "x"),
                ],
            )?;
            for (name, df) in [
                ("features.parquet", &mut features),
                ("tracks.parquet", &mut tracks),
                ("kinks.parquet", &mut kinks),
            ] {
                crate::io::atomic::write_atomic(&dir.join(name), |w| {
                    ParquetWriter::new(w).finish(df)?;
                    Ok(())
                })?;
            }
        }
    }
    Ok(())
}

/// Draws the trajectories (one colour per particle) and the kinks (red) over the first frame.
fn write_overlay(out: &TrackOutput, path: &Path) -> anyhow::Result<()> {
    let Some(frame) = &out.first_frame else {
        bail!("no frame to draw on")
    };
    let mut img = grey(frame);
    let ft = &out.features;
    // Trajectories: points in frame order per particle.
    let mut by_particle: std::collections::BTreeMap<usize, Vec<(f64, f64)>> =
        std::collections::BTreeMap::new();
    for i in 0..ft.frame.len() {
        if ft.keep[i] {
            by_particle
                .entry(ft.particle[i])
                .or_default()
                .push((ft.f.x[i], ft.f.y[i]));
        }
    }
    for (p, pts) in &by_particle {
        let hsh = (*p as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let colour = image::Rgb([
            (64 + (hsh >> 56) % 192) as u8,
            (64 + (hsh >> 48) % 192) as u8,
            (32 + (hsh >> 40) % 96) as u8,
        ]);
        for win in pts.windows(2) {
            line(&mut img, win[0], win[1], colour);
        }
        if let Some(&(x, y)) = pts.first() {
            for d in -2i64..=2 {
                dot(&mut img, x + d as f64, y, colour);
                dot(&mut img, x, y + d as f64, colour);
            }
        }
    }
    let k = &out.kinks;
    let first = out.frames.first().copied();
    let mut by_kink: std::collections::BTreeMap<usize, Vec<(f64, f64)>> =
        std::collections::BTreeMap::new();
    for i in 0..k.frame.len() {
        if Some(k.frame[i]) == first {
            by_kink.entry(k.kink[i]).or_default().push((k.x[i], k.y[i]));
        }
    }
    for pts in by_kink.values() {
        for win in pts.windows(2) {
            line(&mut img, win[0], win[1], image::Rgb([255, 40, 40]));
        }
    }
    crate::io::atomic::write_atomic(path, |wr| {
        img.write_to(wr, image::ImageFormat::Png)?;
        Ok(())
    })
}
