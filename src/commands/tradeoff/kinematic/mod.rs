//! `kinkseg tradeoff kinematic` (issue #8): kinematic frames against DEM frames as material to
//! test the tracker on, and what the kinematic model misses.
//!
//! 1. a short DEM run of the `demo` scene (or `--sim SIMDIR`; `--quick`: a 24 σ × 10 σ, 3-deep
//!    cut of it, 4 cycles), rendered at [`PX_PER_SIGMA`] as `kinkseg demo` does;
//! 2. a kinematic scene matched to it ([`matching_scene`]: the same box, σ, large grains, kink
//!    position, frame interval and pixel scale), rendered;
//! 3. both tracked by `kinkseg track` twice: with the default kink lines (brightness of the two
//!    domains) and as `kinkseg demo` does, with the ramp fit to the f/2 demodulation over 16
//!    periods (`--kink-period 1 --kink-method ramp --kink-periods 16`; 2 periods under 32 frames);
//! 4. both measured alike ([`measures`]): grain recall, precision and RMS, kink found and RMS,
//!    how much of each large grain shows, the domains' contrast and its alternation, the
//!    layer's texture and its correlation between frames, raft density, and the cost of making
//!    and tracking the frames.
//!
//! Every step runs through the command line a user types. Writes `kinematic.csv`, `.md`,
//! `.png` (error against cost) and the frames, tracks and scenes into `--out`.

pub mod measures;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use kinkseg_sim::kinematic::KinematicScene;
use kinkseg_sim::render::{Drawn, Look, draw};
use kinkseg_sim::scene::SceneFile;

use super::table::{Cell, Table, error_cost_plot};
use crate::analysis::scoring::{GrainScore, KinkScore};
use crate::io::atomic::write_atomic;

/// Arguments of `kinkseg tradeoff kinematic`.
#[derive(Debug, Clone, Args)]
pub struct KinematicArgs {
    /// Output folder (tables, plot, frames, tracks); default kinkseg-tradeoff/kinematic.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A reduced DEM scene and 4 cycles: runs in seconds (for tests).
    #[arg(long)]
    pub quick: bool,
    /// Use this simulation folder (from `kinkseg simulate`) instead of running the demo scene.
    #[arg(long, value_name = "SIMDIR", conflicts_with = "quick")]
    pub sim: Option<PathBuf>,
    /// Production cycles of the demo run (one frame per cycle).
    #[arg(long, default_value_t = FULL_CYCLES)]
    pub cycles: f64,
}

/// Pixels per σ of both sets of frames (as `kinkseg demo`).
pub use crate::commands::demo::PX_PER_SIGMA;
/// Production cycles of the full study's DEM run.
pub const FULL_CYCLES: f64 = 24.0;
/// Production cycles of the quick one.
pub const QUICK_CYCLES: f64 = 4.0;

/// The columns of `kinematic.csv`.
pub const COLUMNS: [&str; 4] = ["quantity", "unit", "dem", "kinematic"];

/// Runs a step and returns its wall time (s).
fn cli(words: &[&str]) -> anyhow::Result<f64> {
    let t = Instant::now();
    crate::commands::words::run(words)?;
    Ok(t.elapsed().as_secs_f64())
}

/// The quick DEM scene: the demo cut to 24 σ × 10 σ, 3 layers, 3 large grains of its first
/// species started within ±4 σ of the kink, no subharmonic (a still kink), 4 periods to form the
/// f/2 state.
pub fn quick_scene() -> anyhow::Result<String> {
    let text = crate::io::scenes::dem("demo")
        .map(|s| s.toml)
        .context("built-in demo scene")?;
    let mut t: toml::Table = toml::from_str(text)?;
    let sigma = 165e-6;
    let set = |t: &mut toml::Table, path: &[&str], v: toml::Value| {
        let mut cur = t;
        for k in &path[..path.len() - 1] {
            cur = cur
                .get_mut(*k)
                .and_then(|v| v.as_table_mut())
                .expect("demo scene table");
        }
        cur.insert(path[path.len() - 1].into(), v);
    };
    set(&mut t, &["name"], "demo-quick".into());
    set(&mut t, &["cycles"], QUICK_CYCLES.into());
    set(&mut t, &["layer", "lx_m"], (24.0 * sigma).into());
    set(&mut t, &["layer", "depth"], 3.0.into());
    set(&mut t, &["kink", "f2_cycles"], 4.0.into());
    // A still kink: no subharmonic, so no Δφ step.
    set(&mut t, &["drive", "sub_ratio"], 0.0.into());
    set(&mut t, &["drive", "dphi"], "const:0".into());
    // One species, in one band near the kink.
    let species = t
        .get_mut("large")
        .and_then(|v| v.as_array_mut())
        .context("demo scene's [[large]]")?;
    species.truncate(1);
    let large = species
        .first_mut()
        .and_then(|v| v.as_table_mut())
        .context("demo scene's [[large]]")?;
    large.insert("count".into(), 3.into());
    large.insert("x_min_m".into(), (8.0 * sigma).into());
    large.insert("x_max_m".into(), (16.0 * sigma).into());
    Ok(format!(
        "# The demo scene cut down for `kinkseg tradeoff kinematic --quick`\n{}",
        toml::to_string(&t)?
    ))
}

/// A kinematic scene matched to the DEM scene `f`: its box, σ, layer depth, large grains (count,
/// diameter, started within the span of the bands the DEM grains start in), a still kink at `kink_x_m`,
/// `frames` frames one strobe interval apart, at [`PX_PER_SIGMA`]. The rest (fills, flight
/// height, motion) is the `kin-still` scene's.
pub fn matching_scene(
    f: &SceneFile,
    frames: usize,
    kink_x_m: f64,
) -> anyhow::Result<KinematicScene> {
    let text = crate::io::scenes::kinematic("kin-still")
        .map(|s| s.toml)
        .context("built-in kin-still scene")?;
    let mut s = KinematicScene::from_toml(text)?;
    let large = f
        .large
        .first()
        .context("the DEM scene has no large grains")?;
    let sigma = f.layer.sigma_m;
    s.name = format!("{}-kinematic", f.name);
    s.description = format!("kinematic scene matched to the DEM scene {}", f.name);
    s.seed = f.seed;
    s.frames = frames.max(1);
    s.frame_interval_s = f64::from(f.output.strobe_every_periods) / f.drive.frequency_hz;
    s.drive_frequency_hz = f.drive.frequency_hz;
    s.strobe_phase_rad = f.output.strobe_phase_rad;
    s.lx_m = f.layer.lx_m;
    s.ly_m = f.layer.ly_m;
    s.layer.sigma_m = sigma;
    s.layer.depth_m = f.layer.depth * sigma;
    // Every species of the first one's diameter (the demo's two bands, either side of the
    // kink), started within the span of their bands.
    let alike: Vec<_> = f
        .large
        .iter()
        .filter(|g| g.diameter_m == large.diameter_m)
        .collect();
    s.large.count = alike.iter().map(|g| g.count).sum();
    s.large.diameter_m = large.diameter_m;
    s.large.start = "zone".into();
    let a = alike
        .iter()
        .map(|g| g.x_min_m.unwrap_or(0.0))
        .fold(f64::INFINITY, f64::min);
    let b = alike
        .iter()
        .map(|g| g.x_max_m.unwrap_or(f.layer.lx_m))
        .fold(f64::NEG_INFINITY, f64::max);
    s.large.motion.zone_half_width_m = 0.5 * (b - a);
    s.kink.program = kinkseg_sim::kinematic::kink::KinkProgram::Still { x0_m: kink_x_m };
    s.kink.waviness_m = 0.5 * sigma;
    s.camera.px_per_sigma = PX_PER_SIGMA;
    s.validate()?;
    Ok(s)
}

/// Mean truth kink column per frame (`truth_kinks.csv`: frame, kink, y, x px), `fallback`
/// where a frame has none.
fn kink_columns(path: &Path, frames: usize, fallback: f64) -> anyhow::Result<Vec<f64>> {
    let mean = crate::commands::demo::mean_kink_x(path)?;
    Ok((0..frames as u64)
        .map(|f| mean.get(&f).copied().unwrap_or(fallback))
        .collect())
}

/// Everything measured on one set of frames.
#[derive(Debug, Clone, Default)]
struct Measured {
    frames: usize,
    size: (usize, usize),
    make_s: f64,
    render_s: f64,
    track_s: f64,
    visibility: (f64, f64, f64, f64),
    grains: GrainScore,
    kinks_bright: KinkScore,
    kinks_demod: KinkScore,
    layer: measures::Layer,
    rafts: (f64, f64),
}

struct Source<'a> {
    dir: &'a Path,
    drawn: Vec<Vec<Drawn>>,
    size: (usize, usize),
    ly_mm: f64,
    periods: usize,
}

fn measure(src: &Source, d_px: f64, render_s: f64) -> anyhow::Result<Measured> {
    let frames_dir = src.dir.join("frames");
    let n = src.drawn.len();
    let (d, sr) = (d_px.to_string(), (2.0 * PX_PER_SIGMA).to_string());
    let fd = frames_dir.display().to_string();
    let (tb, tdm) = (
        src.dir.join("tracks").display().to_string(),
        src.dir.join("tracks-demod").display().to_string(),
    );
    let common = ["--diameter", &d, "--search-range", &sr, "--invert", "yes"];
    let mut words = vec!["track", &fd, "--out", &tb];
    words.extend(common);
    let track_s = cli(&words)?;
    let p = src.periods.to_string();
    let mut words = vec!["track", &fd, "--out", &tdm];
    words.extend(common);
    words.extend([
        "--kink-period",
        "1",
        "--kink-method",
        "ramp",
        "--kink-periods",
        &p,
        "--kink-min-contrast",
        "3",
    ]);
    cli(&words)?;
    let truth = frames_dir.join("truth_particles.csv");
    let tk = frames_dir.join("truth_kinks.csv");
    let kink_x = kink_columns(&tk, n, 0.5 * src.size.0 as f64)?;
    let images = measures::read_frames(&frames_dir, n)?;
    Ok(Measured {
        frames: n,
        size: src.size,
        make_s: 0.0,
        render_s,
        track_s,
        visibility: measures::visibility(&src.drawn, src.size.0, src.size.1),
        grains: crate::commands::demo::score(
            &truth,
            &src.dir.join("tracks/features.csv"),
            crate::commands::track::tile_period(&frames_dir.join("camera.toml")),
        )?,
        kinks_bright: crate::commands::demo::kink_score(&tk, &src.dir.join("tracks/kinks.csv"))?,
        kinks_demod: crate::commands::demo::kink_score(
            &tk,
            &src.dir.join("tracks-demod/kinks.csv"),
        )?,
        layer: measures::layer(&images, &src.drawn, &kink_x, PX_PER_SIGMA),
        rafts: measures::rafts(&src.drawn, &kink_x, src.ly_mm),
    })
}

fn rows(dem: &Measured, kin: &Measured, periods: usize) -> Vec<(String, &'static str, f64, f64)> {
    let both = |f: &dyn Fn(&Measured) -> f64| (f(dem), f(kin));
    let frac = |k: KinkScore| k.found_frames as f64 / k.truth_frames.max(1) as f64;
    // No frame with a kink found: no RMS (score_kinks gives 0 there).
    let kink_rms = |k: KinkScore| {
        if k.found_frames == 0 {
            f64::NAN
        } else {
            k.rms_px
        }
    };
    let v: Vec<(String, &'static str, (f64, f64))> = vec![
        ("frames".into(), "", both(&|m| m.frames as f64)),
        ("frame width".into(), "px", both(&|m| m.size.0 as f64)),
        ("frame height".into(), "px", both(&|m| m.size.1 as f64)),
        (
            "large grains wholly inside the frame".into(),
            "per frame",
            both(&|m| m.visibility.0),
        ),
        (
            "visible part of their disk (mean)".into(),
            "fraction",
            both(&|m| m.visibility.1),
        ),
        (
            "partly buried (< 0.9 visible)".into(),
            "fraction",
            both(&|m| m.visibility.2),
        ),
        (
            "hidden (< 0.5 visible: not in the truth)".into(),
            "fraction",
            both(&|m| m.visibility.3),
        ),
        (
            "grains: recall (fit)".into(),
            "",
            both(&|m| m.grains.recall),
        ),
        (
            "grains: precision".into(),
            "",
            both(&|m| m.grains.precision),
        ),
        ("grains: RMS error".into(), "px", both(&|m| m.grains.rms_px)),
        (
            "kink found with the default (domain brightness)".into(),
            "fraction of frames",
            both(&|m| frac(m.kinks_bright)),
        ),
        (
            "kink RMS with the default".into(),
            "px",
            both(&|m| kink_rms(m.kinks_bright)),
        ),
        (
            format!("kink found with the ramp fit to the f/2 demodulation over {periods} periods"),
            "fraction of frames",
            both(&|m| frac(m.kinks_demod)),
        ),
        (
            "kink RMS with the ramp fit".into(),
            "px",
            both(&|m| kink_rms(m.kinks_demod)),
        ),
        (
            "domain contrast |L − R| / mean".into(),
            "",
            both(&|m| m.layer.domain_contrast),
        ),
        (
            "domain contrast changes sign from frame to frame".into(),
            "fraction",
            both(&|m| m.layer.contrast_flips),
        ),
        (
            "layer texture: std / mean in a domain".into(),
            "",
            both(&|m| m.layer.texture),
        ),
        (
            "layer correlation between frames 1 apart".into(),
            "",
            both(&|m| m.layer.correlation_lag1),
        ),
        (
            "layer correlation between frames 2 apart".into(),
            "",
            both(&|m| m.layer.correlation_lag2),
        ),
        (
            "large grains with a neighbour within 1.1 D".into(),
            "fraction",
            both(&|m| m.rafts.0),
        ),
        (
            "large grains within 2 D of the kink".into(),
            "per mm of kink",
            both(&|m| m.rafts.1),
        ),
        (
            "render".into(),
            "frames/s",
            both(&|m| m.frames as f64 / m.render_s),
        ),
        (
            "make the frames (simulation run + render)".into(),
            "s per frame",
            both(&|m| (m.make_s + m.render_s) / m.frames.max(1) as f64),
        ),
        (
            "track (whole `kinkseg track` run)".into(),
            "frames/s",
            both(&|m| m.frames as f64 / m.track_s),
        ),
    ];
    v.into_iter().map(|(q, u, (a, b))| (q, u, a, b)).collect()
}

fn drawn_lists(
    camera: &kinkseg_sim::render::Camera,
    look: &Look,
    n: usize,
    spheres: &(
         dyn Fn(usize) -> (kinkseg_sim::render::Spheres, kinkseg_sim::render::Spheres) + Sync
     ),
) -> Vec<Vec<Drawn>> {
    use rayon::prelude::*;
    (0..n)
        .into_par_iter()
        .map(|k| {
            let (layer, large) = spheres(k);
            draw(camera, look, &layer, &large, 2).1
        })
        .collect()
}

/// Runs the study.
pub fn run(args: &KinematicArgs) -> anyhow::Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| super::default_out("kinematic"));
    let _od = super::claim_out(
        &out,
        &[
            "kinematic.csv",
            "kinematic.md",
            "kinematic.png",
            "quick-scene.toml",
            "kinematic-scene.toml",
        ],
        &["sim", "dem", "kinematic"],
    )?;
    let load = super::table::load_average();
    let t0 = Instant::now();
    let p = |s: &str| out.join(s).display().to_string();
    let sim = match &args.sim {
        Some(dir) => dir.clone(),
        None => {
            let (scene, cycles) = if args.quick {
                let path = out.join("quick-scene.toml");
                let text = quick_scene()?;
                write_atomic(&path, |w| {
                    Ok(std::io::Write::write_all(w, text.as_bytes())?)
                })?;
                (path.display().to_string(), QUICK_CYCLES)
            } else {
                ("demo".to_string(), args.cycles)
            };
            let c = cycles.to_string();
            cli(&[
                "simulate",
                "--scene",
                &scene,
                "--out",
                &p("sim"),
                "--cycles",
                &c,
                "--force",
            ])?;
            out.join("sim")
        }
    };
    // The simulation's cost: its production run's wall time (`run.toml`; preparation not counted).
    let sim_s = std::fs::read_to_string(sim.join("run.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .and_then(|t| t.get("wall_s").and_then(toml::Value::as_float))
        .unwrap_or(f64::NAN);
    let sim_text = std::fs::read_to_string(sim.join("scene.toml"))
        .with_context(|| format!("{}: no scene.toml", sim.display()))?;
    let f = SceneFile::from_toml(&sim_text)?;
    let px = PX_PER_SIGMA.to_string();
    let sd = sim.display().to_string();
    let dem_render_s = cli(&[
        "render",
        &sd,
        "--out",
        &p("dem/frames"),
        "--px-per-sigma",
        &px,
        "--force",
    ])?;
    let dem = crate::io::dem_frames::DemFrames::load(&sim, None, Some(PX_PER_SIGMA))?;
    let n = dem.frames();
    // The look `kinkseg render SIMDIR` uses (render_cmd): occlusion over 1.5 σ, more ambient.
    let dem_look = Look {
        occlusion_depth_m: 1.5 * dem.sigma_m,
        ambient: 0.4,
        ..Look::lab(dem.sigma_m)
    };
    let dem_drawn = drawn_lists(&dem.camera, &dem_look, n, &|k| dem.spheres(k));
    let kinks0 = dem.kink_points(0);
    let kink_x = if kinks0.is_empty() {
        0.5 * f.layer.lx_m
    } else {
        kinks0.iter().map(|k| k.2).sum::<f64>() / kinks0.len() as f64
    };
    let kscene = matching_scene(&f, n, kink_x)?;
    let kpath = out.join("kinematic-scene.toml");
    let ktext = format!(
        "# matched to {} by kinkseg tradeoff kinematic\n{}",
        sim.display(),
        toml::to_string(&kscene)?
    );
    write_atomic(&kpath, |w| {
        Ok(std::io::Write::write_all(w, ktext.as_bytes())?)
    })?;
    let kin_render_s = cli(&[
        "render",
        "--scene",
        &kpath.display().to_string(),
        "--out",
        &p("kinematic/frames"),
        "--force",
    ])?;
    let krun = kscene.run()?;
    let kcam = kscene.camera();
    let kin_drawn = drawn_lists(&kcam, &kscene.look(), n, &|k| krun.spheres(k));
    let periods = if n >= 32 { 16 } else { 2 };
    let d_px = f.large[0].diameter_m / dem.camera.m_per_px;
    let ly_mm = f.layer.ly_m * 1e3;
    let dem_dir = out.join("dem");
    let kin_dir = out.join("kinematic");
    let mut dm = measure(
        &Source {
            dir: &dem_dir,
            drawn: dem_drawn,
            size: (dem.camera.width, dem.camera.height),
            ly_mm,
            periods,
        },
        d_px,
        dem_render_s,
    )?;
    dm.make_s = sim_s;
    let km = measure(
        &Source {
            dir: &kin_dir,
            drawn: kin_drawn,
            size: (kcam.width, kcam.height),
            ly_mm,
            periods,
        },
        d_px,
        kin_render_s,
    )?;
    let mut table = Table::new(&COLUMNS, "");
    for (q, u, a, b) in rows(&dm, &km, periods) {
        table.push(vec![q.into(), u.into(), Cell::Num(a), Cell::Num(b)]);
    }
    let command = match (&args.sim, args.quick) {
        (Some(s), _) => format!("kinkseg tradeoff kinematic --sim {}", s.display()),
        (None, true) => "kinkseg tradeoff kinematic --quick".into(),
        (None, false) => format!("kinkseg tradeoff kinematic --cycles {}", args.cycles),
    };
    table.provenance = super::table::provenance(&command, &load, t0.elapsed().as_secs_f64());
    table.write(&out, "kinematic")?;
    let cost = |m: &Measured| 1e3 * (m.make_s + m.render_s) / m.frames.max(1) as f64;
    // A kink error is plotted only where the ramp fit found the kink in half the frames or more.
    let kink = |m: &Measured| {
        let (n, found, rms) = (
            m.kinks_demod.truth_frames,
            m.kinks_demod.found_frames,
            m.kinks_demod.rms_px,
        );
        if found > 0 && 2 * found >= n {
            rms
        } else {
            f64::NAN
        }
    };
    let points = vec![
        ("DEM: grains".to_string(), cost(&dm), dm.grains.rms_px),
        ("kinematic: grains".to_string(), cost(&km), km.grains.rms_px),
        ("DEM: kink (ramp fit)".to_string(), cost(&dm), kink(&dm)),
        (
            "kinematic: kink (ramp fit)".to_string(),
            cost(&km),
            kink(&km),
        ),
    ];
    error_cost_plot(
        &out.join("kinematic.png"),
        "tracker error on DEM and kinematic frames",
        "ms per frame to make the frames (simulation run + render)",
        "RMS error, px",
        &points,
    )?;
    println!(
        "tradeoff kinematic: {n} frames each; grains RMS {:.3} px (DEM) vs {:.3} px (kinematic); tables in {}",
        dm.grains.rms_px,
        km.grains.rms_px,
        out.display()
    );
    Ok(())
}
