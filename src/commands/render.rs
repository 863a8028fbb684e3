//! `kinkseg render`: synthetic top-view frames with ground truth, from a kinematic scene (built
//! in or a TOML file) or, once `kinkseg simulate` writes one, a DEM run's strobe snapshots.
//!
//! Writes `FRAMES/frame_NNNNN.png|tif` (or one `frames.tif` stack), `truth_particles.csv`,
//! `truth_kinks.csv`, `camera.toml` (docs/file-formats.md) and `scene.toml` (the resolved scene).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use kinkseg_sim::kinematic::KinematicScene;
use kinkseg_sim::render::{Camera, Look, Rendered, Sensor, Spheres, render_frame};
use rayon::prelude::*;

use crate::io::atomic::write_atomic;
use crate::io::camera::{CameraMeta, CameraToml};
use crate::io::frames::{FrameFormat, StackWriter, frame_path, write_frame};
use crate::io::outdir::{Existing, OutputDir};

/// Arguments of `kinkseg render`.
#[derive(Debug, Clone, Args)]
pub struct RenderArgs {
    /// A DEM run folder (from `kinkseg simulate`) to render; or use --scene.
    pub simdir: Option<PathBuf>,
    /// A kinematic scene: a built-in name (see --list) or a TOML file.
    #[arg(long, conflicts_with = "simdir")]
    pub scene: Option<String>,
    /// List the built-in kinematic scenes and exit.
    #[arg(long)]
    pub list: bool,
    /// Output folder for the frames and truth.
    #[arg(long, default_value = "frames")]
    pub out: PathBuf,
    /// Number of frames (default: the scene's).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Pixels per small-grain diameter σ (default: the scene's).
    #[arg(long)]
    pub px_per_sigma: Option<f64>,
    /// Bits per pixel, 8 or 16 (default: the scene's sensor).
    #[arg(long)]
    pub bits: Option<u32>,
    /// Frame file type.
    #[arg(long, value_enum, default_value = "png")]
    pub format: FrameFormat,
    /// Write one multi-page TIFF `frames.tif` instead of one file per frame.
    #[arg(long)]
    pub stack: bool,
    /// No shot or read noise, no vignetting (reference frames).
    #[arg(long)]
    pub noiseless: bool,
    /// Override the scene's master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Let the surface cast shadows under the low light (slower; off by default: it does not
    /// raise the contrast of the two f/2 domains, see docs/rendering.md).
    #[arg(long)]
    pub cast_shadows: bool,
    /// Replace an earlier render's output in --out (only the files it wrote; a file kinkseg
    /// did not write is never replaced).
    #[arg(long)]
    pub force: bool,
}

/// Claims `--out` for `frames` frames (every file named before any is written: a file in the
/// way that kinkseg did not write is refused, and `--force` removes only an earlier render's
/// files).
fn prepare_out(args: &RenderArgs, frames: usize, with_scene: bool) -> anyhow::Result<OutputDir> {
    let mut od = OutputDir::claim(
        &args.out,
        "render",
        Existing::RefuseUnlessForced,
        args.force,
    )?;
    let mut names: Vec<String> = if args.stack {
        vec!["frames.tif".into()]
    } else {
        (0..frames)
            .map(|k| {
                frame_path(Path::new(""), k, args.format)
                    .to_string_lossy()
                    .into_owned()
            })
            .collect()
    };
    names.extend(
        ["truth_particles.csv", "truth_kinks.csv", "camera.toml"]
            .into_iter()
            .map(String::from),
    );
    if with_scene {
        names.push("scene.toml".into());
    }
    od.files(&names)?;
    Ok(od)
}

/// Runs `kinkseg render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    if args.list {
        for s in crate::io::scenes::KINEMATIC {
            let scene = KinematicScene::from_toml(s.toml)?;
            println!("{:<12} {}", s.name, scene.description);
        }
        return Ok(());
    }
    if let Some(dir) = &args.simdir {
        let strobe = dir.join("strobe.parquet");
        if !strobe.exists() {
            bail!(
                "{}: no strobe.parquet here; render a `kinkseg simulate` output folder, or a kinematic scene with --scene",
                dir.display()
            );
        }
        let sensor = adjust_sensor(kinkseg_sim::render::Sensor::lab_8bit(), args)?;
        OutputDir::preflight(
            &args.out,
            "render",
            Existing::RefuseUnlessForced,
            args.force,
        )?;
        let source = crate::io::dem_frames::DemFrames::load(dir, args.frames, args.px_per_sigma)?;
        let _od = prepare_out(args, source.frames(), false)?;
        // A DEM surface is a random packing, rougher than the kinematic lattice: occlusion over
        // 1.5 σ and more ambient light keep the top grains' texture bright, as in the lab.
        let look = kinkseg_sim::render::Look {
            occlusion_depth_m: 1.5 * source.sigma_m,
            ambient: 0.4,
            cast_shadows: args.cast_shadows,
            ..kinkseg_sim::render::Look::lab(source.sigma_m)
        };
        let job = Job {
            camera: source.camera.clone(),
            look,
            sensor,
            supersample: 2,
            seed: args.seed.unwrap_or(source.seed),
            frames: source.frames(),
            meta: source.meta.clone(),
        };
        return write_all(&job, args, |k| source.spheres(k), |k| source.kink_points(k));
    }
    let Some(spec) = &args.scene else {
        bail!("give a SIMDIR or --scene NAME|FILE (built-in scenes: kinkseg render --list)");
    };
    let mut scene = crate::io::scenes::load_kinematic(spec)?;
    if let Some(n) = args.frames {
        scene.frames = n;
    }
    if let Some(p) = args.px_per_sigma {
        scene.camera.px_per_sigma = p;
    }
    if let Some(s) = args.seed {
        scene.seed = s;
    }
    let sensor = adjust_sensor(scene.sensor(), args)?;
    scene.sensor = Some(sensor);
    scene.validate()?;
    let _od = prepare_out(args, scene.frames, true)?;
    let run = scene.run()?;
    let camera = scene.camera();
    let meta = CameraMeta {
        frame_interval_s: scene.frame_interval_s,
        drive_frequency_hz: scene.drive_frequency_hz,
        strobe_phase_rad: scene.strobe_phase_rad,
        strobe_parity: scene.strobe_parity,
        layer_depth_m: scene.layer.depth_m,
        source: format!("kinematic:{spec}"),
        sigma_m: scene.layer.sigma_m,
        large_diameter_m: scene.large.diameter_m,
        tiles_y: false,
    };
    let job = Job {
        camera,
        look: kinkseg_sim::render::Look {
            cast_shadows: args.cast_shadows,
            ..scene.look()
        },
        sensor: scene.sensor(),
        supersample: scene.camera.supersample,
        seed: scene.seed,
        frames: scene.frames,
        meta,
    };
    write_all(
        &job,
        args,
        |k| run.spheres(k),
        |k| {
            run.kink_points(k)
                .into_iter()
                .map(|(y, x)| (0, y, x))
                .collect()
        },
    )?;
    let mut resolved = toml::to_string(&scene)?;
    resolved.insert_str(
        0,
        &format!(
            "# resolved by kinkseg {} from `{spec}`\n",
            env!("CARGO_PKG_VERSION")
        ),
    );
    write_atomic(&args.out.join("scene.toml"), |w| {
        Ok(w.write_all(resolved.as_bytes())?)
    })
}

fn adjust_sensor(mut sensor: Sensor, args: &RenderArgs) -> anyhow::Result<Sensor> {
    if let Some(b) = args.bits {
        if b != 8 && b != 16 {
            bail!("--bits {b}: allowed 8 or 16");
        }
        if b != sensor.bits {
            let scale = f64::from((1u32 << b) - 1) / sensor.max_count();
            sensor.gain_adu_per_e *= scale;
            sensor.offset_adu *= scale;
            sensor.bits = b;
        }
    }
    if args.noiseless {
        sensor.shot_noise = false;
        sensor.read_noise_e = 0.0;
        sensor.vignetting = 0.0;
    }
    sensor.validate()?;
    Ok(sensor)
}

/// One rendering job: camera, look, sensor and how many frames.
struct Job {
    camera: Camera,
    look: Look,
    sensor: Sensor,
    supersample: usize,
    seed: u64,
    frames: usize,
    meta: CameraMeta,
}

fn write_all<S, K>(job: &Job, args: &RenderArgs, spheres: S, kink_points: K) -> anyhow::Result<()>
where
    S: Fn(usize) -> (Spheres, Spheres) + Sync,
    K: Fn(usize) -> Vec<(u32, f64, f64)>,
{
    let (camera, look, sensor) = (&job.camera, &job.look, &job.sensor);
    let n = job.frames;
    let bar = ProgressBar::new(n as u64);
    bar.set_style(ProgressStyle::with_template(
        "render {bar:40} {pos}/{len} frames ({per_sec}, eta {eta})",
    )?);
    let started = std::time::Instant::now();
    let mut truth_rows: Vec<String> = Vec::new();
    let mut stack = if args.stack {
        Some(StackWriter::create(&args.out.join("frames.tif"))?)
    } else {
        None
    };
    // Frames in chunks: rendered in parallel, written (and their truth gathered) in order, so
    // memory stays at one chunk and the files do not depend on the thread count.
    let chunk = (rayon::current_num_threads() * 2).max(1);
    for start in (0..n).step_by(chunk) {
        let ks: Vec<usize> = (start..(start + chunk).min(n)).collect();
        let rendered: Vec<anyhow::Result<Rendered>> = ks
            .par_iter()
            .map(|&k| {
                let (layer, large) = spheres(k);
                let seed = job.seed ^ (0x5EED_0000_0000 + k as u64);
                let r = render_frame(
                    camera,
                    look,
                    sensor,
                    (&layer, &large),
                    job.supersample,
                    seed,
                )?;
                if stack.is_none() {
                    write_frame(
                        &frame_path(&args.out, k, args.format),
                        &r.frame,
                        args.format,
                    )?;
                }
                Ok(r)
            })
            .collect();
        for (k, r) in ks.iter().zip(rendered) {
            let r = r?;
            if let Some(s) = stack.as_mut() {
                s.push(&r.frame)?;
            }
            for t in &r.truth {
                truth_rows.push(format!(
                    "{k},{},{},{},{},{}",
                    t.id, t.x, t.y, t.radius, t.species
                ));
            }
            bar.inc(1);
        }
    }
    if let Some(s) = stack {
        s.finish()?;
    }
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    write_atomic(&args.out.join("truth_particles.csv"), |w| {
        writeln!(w, "frame,id,x,y,radius,species")?;
        for row in &truth_rows {
            writeln!(w, "{row}")?;
        }
        Ok(())
    })?;
    let mut kink_rows = 0usize;
    write_atomic(&args.out.join("truth_kinks.csv"), |w| {
        writeln!(w, "frame,kink,y,x")?;
        for k in 0..n {
            for (id, y, x) in kink_points(k) {
                let (col, row) = camera.to_px(x, y);
                writeln!(w, "{k},{id},{row},{col}")?;
                kink_rows += 1;
            }
        }
        Ok(())
    })?;
    let m = &job.meta;
    let cam = CameraToml {
        m_per_px: Some(camera.m_per_px),
        origin_m: Some(camera.origin_m),
        frame_interval_s: Some(m.frame_interval_s),
        drive_frequency_hz: Some(m.drive_frequency_hz),
        strobe_phase_rad: Some(m.strobe_phase_rad),
        strobe_parity: Some(m.strobe_parity),
        layer_depth_m: Some(m.layer_depth_m),
        source: Some(m.source.clone()),
        width_px: Some(camera.width),
        height_px: Some(camera.height),
        frames: Some(n),
        sigma_m: Some(m.sigma_m),
        large_diameter_m: Some(m.large_diameter_m),
        bits: Some(sensor.bits),
        tiles_y: m.tiles_y.then_some(true),
        provenance: None,
    };
    let text = toml::to_string(&cam)?;
    write_atomic(&args.out.join("camera.toml"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })?;
    println!(
        "render: {n} frames of {} × {} px ({}-bit, {:.2} px per σ) from {} into {}",
        camera.width,
        camera.height,
        sensor.bits,
        m.sigma_m / camera.m_per_px,
        m.source,
        args.out.display()
    );
    println!(
        "truth: {} large-grain rows, {kink_rows} kink points; {:.1} frames/s",
        truth_rows.len(),
        n as f64 / elapsed.max(1e-9)
    );
    Ok(())
}
