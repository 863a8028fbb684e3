//! `kinkseg simulate`: a DEM scene (built in or a TOML file) prepared into a kinked layer and
//! run, writing SIMDIR (DESIGN §3); `--resume SIMDIR` continues from its last checkpoint, and
//! SIGINT/SIGTERM write a checkpoint before exiting.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use kinkseg_sim::run::{Ending, RunState};
use kinkseg_sim::scene::{Scene, SceneFile, prepare};

use crate::atomic::write_atomic;
use crate::sim_out::{SimFiles, finish_strobe, read_checkpoint};

/// Arguments of `kinkseg simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// The scene: a built-in name (see --list) or a TOML file.
    #[arg(long, required_unless_present_any = ["list", "resume"])]
    pub scene: Option<String>,
    /// Output folder.
    #[arg(long, required_unless_present_any = ["list", "resume"])]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint.
    #[arg(long, conflicts_with_all = ["scene", "out", "force"])]
    pub resume: Option<PathBuf>,
    /// Override the scene's production cycles (periods T; fractions allowed).
    #[arg(long)]
    pub cycles: Option<f64>,
    /// Replace an existing output folder.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// List the built-in DEM scenes and exit.
    #[arg(long)]
    pub list: bool,
}

/// The files a simulation folder holds (cleared by --force).
const SIM_FILES: [&str; 7] = [
    "scene.toml",
    "series.csv",
    "kinks.csv",
    "strobe.parquet",
    crate::sim_out::SPOOL,
    "checkpoint.bin",
    "run.toml",
];

/// Loads a scene by built-in name or path.
pub fn load_scene(spec: &str) -> anyhow::Result<SceneFile> {
    let (text, from) = crate::scenes::scene_text(spec, crate::scenes::DEM, "DEM")?;
    SceneFile::from_toml(&text).with_context(|| format!("in {from}"))
}

fn resolved_text(scene: &Scene) -> String {
    format!(
        "# resolved scene, written by kinkseg {} (git {}); every default filled in\n# grains: {:?} per species; dt = {} τ, τ = {} s; rotation: {}\n{}",
        env!("CARGO_PKG_VERSION"),
        env!("KINKSEG_GIT_HASH"),
        scene.counts,
        scene.dt,
        scene.scales.tau_s(),
        if scene.rotates() {
            "yes"
        } else {
            "no (μ = 0: no tangential force, no torque)"
        },
        scene.file.to_toml()
    )
}

/// Runs `kinkseg simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    if args.list {
        for s in crate::scenes::DEM {
            let f = SceneFile::from_toml(s.toml)?;
            println!("{:<16} {}", s.name, f.description);
        }
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    pool.install(|| match &args.resume {
        Some(dir) => resume(dir),
        None => start(args),
    })
}

fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    Ok(stop)
}

fn start(args: &SimulateArgs) -> anyhow::Result<()> {
    let (spec, out) = (
        args.scene.as_deref().expect("clap"),
        args.out.as_deref().expect("clap"),
    );
    let mut file = load_scene(spec)?;
    if let Some(c) = args.cycles {
        file.cycles = c;
    }
    let scene = file.resolve()?;
    if out.exists() && std::fs::read_dir(out)?.next().is_some() {
        if !args.force {
            bail!(
                "{} already exists and is not empty: use --resume {} to continue it, or --force to replace it",
                out.display(),
                out.display()
            );
        }
        for f in SIM_FILES {
            let p = out.join(f);
            if p.exists() {
                std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
            }
        }
        let analysis = out.join("analysis");
        if analysis.is_dir() {
            std::fs::remove_dir_all(&analysis)
                .with_context(|| format!("removing {}", analysis.display()))?;
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let text = resolved_text(&scene);
    write_atomic(&out.join("scene.toml"), |w| {
        Ok(w.write_all(text.as_bytes())?)
    })?;
    let stop = stop_flag()?;
    let started = Instant::now();
    let spinner = ProgressBar::new_spinner();
    spinner.set_message(format!(
        "preparing {} grains: deposition, settling, f/2 state, kink",
        scene.grains()
    ));
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let (world, prep) = prepare::prepare(&scene)?;
    spinner.finish_and_clear();
    eprintln!(
        "prepared {} grains in {:.1} s{}",
        world.particles().len(),
        started.elapsed().as_secs_f64(),
        match &prep.kink {
            Some(k) => format!(
                "; one kink at x = {:.4} m ({} grains removed at the seam)",
                scene.scales.length_to_si(k.mean_x()),
                prep.removed_at_seam
            ),
            None => String::new(),
        }
    );
    let state = RunState::start(&scene, world, scene.file.cycles);
    let files = SimFiles::open(out, &scene, None)?;
    drive(&scene, state, files, out, &stop)
}

fn resume(dir: &Path) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(dir.join("scene.toml"))
        .with_context(|| format!("{}: no scene.toml (not a simulation folder)", dir.display()))?;
    let scene = SceneFile::from_toml(&text)
        .with_context(|| format!("in {}/scene.toml", dir.display()))?
        .resolve()?;
    if dir.join("run.toml").exists() {
        bail!(
            "{}: this run has finished (run.toml is there); nothing to resume",
            dir.display()
        );
    }
    let (lengths, bytes) = read_checkpoint(dir)?;
    let state = RunState::from_bytes(&scene, |p, t| prepare::driven(&scene, p, t), &bytes)
        .with_context(|| format!("{}/checkpoint.bin", dir.display()))?;
    eprintln!(
        "resuming {} at t = {:.6} s (checkpoint {})",
        dir.display(),
        scene.scales.time_to_si(state.world.time),
        state.progress.checkpoints
    );
    let files = SimFiles::open(dir, &scene, Some(lengths))?;
    let stop = stop_flag()?;
    drive(&scene, state, files, dir, &stop)
}

fn drive(
    scene: &Scene,
    mut state: RunState,
    mut files: SimFiles,
    dir: &Path,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    let cycles = (state.progress.t_end - state.progress.t_start) / scene.period();
    let bar = ProgressBar::new(1000);
    bar.set_style(ProgressStyle::with_template(
        "simulate {bar:40} {msg} eta {eta}",
    )?);
    let (bar2, tau, period) = (bar.clone(), scene.scales.tau_s(), scene.period());
    let t_start = state.progress.t_start;
    let mut window = (Instant::now(), 0u64);
    let mut rate = 0.0;
    files.on_progress = Box::new(move |done, steps| {
        window.1 += steps;
        let dt = window.0.elapsed().as_secs_f64();
        if dt > 1.0 {
            rate = window.1 as f64 / dt;
            window = (Instant::now(), 0);
        }
        bar2.set_position((done * 1000.0) as u64);
        bar2.set_message(format!(
            "{:.1}/{cycles:.1} T, t = {:.4} s, {:.2e} particle-steps/s",
            done * cycles,
            (t_start + done * cycles * period) * tau,
            rate
        ));
    });
    let started = Instant::now();
    let steps0 = state.world.steps;
    let ending = state.run(scene, &mut files, stop).map_err(|e| e.0)?;
    bar.finish_and_clear();
    files.flush()?;
    let wall = started.elapsed().as_secs_f64();
    let psteps = (state.world.steps - steps0) as f64 * state.world.particles().len() as f64;
    let t = state.world.timings;
    let stages: Vec<String> = kinkseg_sim::dem::STAGES
        .iter()
        .zip(t.seconds)
        .map(|(n, s)| format!("{n} {:.1} s", s))
        .collect();
    match ending {
        Ending::Interrupted => {
            eprintln!(
                "interrupted: checkpoint written; continue with `kinkseg simulate --resume {}`",
                dir.display()
            );
            std::process::exit(130);
        }
        Ending::Finished => {
            let rows = finish_strobe(dir)?;
            let run_toml = format!(
                "grains = {}\nframes = {}\nstrobe_rows = {rows}\nwall_s = {wall}\nparticle_steps_per_s = {}\nthreads = {}\nlargest_overlap_m = {}\n",
                state.world.particles().len(),
                state.progress.frames,
                psteps / wall.max(1e-9),
                rayon::current_num_threads(),
                scene.scales.length_to_si(state.world.overlap_max)
            );
            write_atomic(&dir.join("run.toml"), |w| {
                Ok(w.write_all(run_toml.as_bytes())?)
            })?;
            println!(
                "simulate: {} cycles of {} grains in {:.1} s ({:.3e} particle-steps/s, {} threads); {} strobes; largest overlap {:.2} % σ",
                cycles,
                state.world.particles().len(),
                wall,
                psteps / wall.max(1e-9),
                rayon::current_num_threads(),
                state.progress.frames,
                100.0 * state.world.overlap_max
            );
            println!("stages: {}", stages.join(", "));
            println!(
                "wrote {}: scene.toml, series.csv, kinks.csv, strobe.parquet, checkpoint.bin, run.toml",
                dir.display()
            );
        }
    }
    Ok(())
}
