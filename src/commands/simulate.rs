//! `kinkseg simulate`: a DEM scene (built in or a TOML file) prepared into a kinked layer and
//! run, writing SIMDIR (docs/file-formats.md); `--resume SIMDIR` continues from its last checkpoint, and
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
use kinkseg_sim::scene::{Scene, SceneError, SceneFile, prepare};

use crate::io::atomic::write_atomic;
use crate::io::outdir::{self, Existing, OutDirError, OutputDir};
use crate::io::simdir::{SimFiles, finish_strobe, read_checkpoint};

/// Arguments of `kinkseg simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// The scene: a built-in name (see --list) or a TOML file.
    #[arg(long, required_unless_present_any = ["list", "resume", "print_scene"])]
    pub scene: Option<String>,
    /// Output folder.
    #[arg(long, required_unless_present_any = ["list", "resume", "print_scene"])]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint.
    #[arg(long, conflicts_with_all = ["scene", "out", "force"])]
    pub resume: Option<PathBuf>,
    /// Override the scene's production cycles (periods T; fractions allowed). With --resume:
    /// end the unfinished run at this many cycles instead (shorter, at least what it has run,
    /// or longer), or extend a finished run to this many; the folder's scene.toml records the
    /// change.
    #[arg(long)]
    pub cycles: Option<f64>,
    /// Replace an existing output folder.
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Run a drive outside the usual ranges (a_max over 20 g, A over 1 cm, r over 0.5:
    /// docs/scenes.md says why each is unusual).
    #[arg(long)]
    pub allow_unusual: bool,
    /// Start a run whose production alone is estimated at over a day.
    #[arg(long)]
    pub allow_long: bool,
    /// A folder of settled deposits: the preparation's settling is read from it when a deposit
    /// of the same inputs is there (bit-identical to settling again), else settled and stored
    /// there (`sweep` passes DIR/deposits; docs/simulation.md).
    #[arg(long, value_name = "DIR", conflicts_with = "resume")]
    pub deposits: Option<PathBuf>,
    /// List the built-in DEM scenes and exit.
    #[arg(long)]
    pub list: bool,
    /// Print a scene (a built-in name or a file) as a commented template, every key with its
    /// unit, default and allowed range (docs/scenes.md), and exit.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["scene", "out", "resume", "list"])]
    pub print_scene: Option<String>,
}

/// The command's name in a folder's manifest.
const COMMAND: &str = "simulate";

/// The files a simulation folder holds (the only ones --force removes).
const SIM_FILES: [&str; 7] = [
    "scene.toml",
    "series.csv",
    "kinks.csv",
    "strobe.parquet",
    crate::io::simdir::SPOOL,
    "checkpoint.bin",
    "run.toml",
];

pub(crate) fn resolved_text(scene: &Scene) -> String {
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
        for s in crate::io::scenes::DEM {
            let f = SceneFile::from_toml(s.toml)?;
            println!("{:<16} {}", s.name, f.description);
        }
        return Ok(());
    }
    if let Some(spec) = &args.print_scene {
        let file = crate::io::scenes::load_dem(spec)?;
        // Every default filled in, so that the template shows each value a run would use.
        let resolved = file.resolve()?.file;
        let title = format!(
            "scene `{spec}` from kinkseg {}: {}",
            env!("CARGO_PKG_VERSION"),
            resolved.description
        );
        print!(
            "{}",
            kinkseg_sim::scene::template::template(&resolved, &title)
        );
        return Ok(());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    pool.install(|| match &args.resume {
        Some(dir) => resume(dir, args.cycles),
        None => start(args),
    })
}

/// The signals that stop a run after a checkpoint: either raises `any`; SIGTERM also `term`,
/// so that the exit status says which (130 after SIGINT, 143 after SIGTERM, as a shell reports
/// a process killed by them).
struct Stop {
    any: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

fn stop_flag() -> anyhow::Result<Stop> {
    let stop = Stop {
        any: Arc::new(AtomicBool::new(false)),
        term: Arc::new(AtomicBool::new(false)),
    };
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop.any))?;
    }
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&stop.term))?;
    Ok(stop)
}

/// Refuses, with the estimate, a scene whose grains cannot fit in this machine's available
/// memory (`MemAvailable` of /proc/meminfo; not checked where that is unknown).
pub(crate) fn fits_in_memory(grains: usize, spec: &str) -> anyhow::Result<()> {
    let need = grains as f64 * kinkseg_sim::scene::BYTES_PER_GRAIN as f64;
    let available = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<f64>().ok())
            .map(|kb| kb * 1024.0)
    });
    if let Some(a) = available
        && need > a
    {
        bail!(
            "scene {spec}: {grains} grains need about {:.1} GB ({} B a grain), more than the {:.1} GB of memory available here: make the box smaller or the layer shallower",
            need / 1e9,
            kinkseg_sim::scene::BYTES_PER_GRAIN,
            a / 1e9
        );
    }
    Ok(())
}

/// A round figure under the one-thread rates measured on this kind of machine (1.3–2.7 × 10⁷
/// particle-steps/s, docs/benchmarks.md), for the run-time estimate.
const ESTIMATE_PARTICLE_STEPS_PER_S: f64 = 1.0e7;

/// Runs longer than this (s) need --allow-long.
const LONG_RUN_S: f64 = 86_400.0;

/// Refuses a drive outside the usual ranges unless --allow-unusual, and a run estimated at
/// over a day unless --allow-long; both print the numbers.
fn check_ranges(
    scene: &kinkseg_sim::scene::Scene,
    spec: &str,
    args: &SimulateArgs,
) -> anyhow::Result<()> {
    let unusual = scene.drive.unusual();
    if !unusual.is_empty() && !args.allow_unusual {
        bail!(
            "scene {spec}: {}; give --allow-unusual to run it anyway",
            unusual.join("; ")
        );
    }
    let steps = scene.file.cycles / scene.drive.frequency_hz / (scene.dt * scene.scales.tau_s());
    let seconds = steps * scene.grains() as f64 / ESTIMATE_PARTICLE_STEPS_PER_S;
    if seconds > LONG_RUN_S && !args.allow_long {
        bail!(
            "scene {spec}: {:.3e} steps of {} grains would take about {:.1} days of production at {ESTIMATE_PARTICLE_STEPS_PER_S:e} particle-steps/s (one thread here) and {:.1} GB of memory: lower --cycles, give --allow-long to start it (it checkpoints and resumes), or run it past one machine with `kinkseg export lammps --scene {spec} --start lattice` (docs/lammps.md)",
            steps,
            scene.grains(),
            seconds / 86_400.0,
            scene.grains() as f64 * kinkseg_sim::scene::BYTES_PER_GRAIN as f64 / 1e9
        );
    }
    Ok(())
}

fn start(args: &SimulateArgs) -> anyhow::Result<()> {
    let (spec, out) = (
        args.scene.as_deref().expect("clap"),
        args.out.as_deref().expect("clap"),
    );
    let mut file = crate::io::scenes::load_dem(spec)?;
    if let Some(c) = args.cycles {
        if !(c.is_finite() && c > 0.0) {
            bail!("--cycles {c}: production cycles must be a positive number of periods T");
        }
        file.cycles = c;
    }
    let scene = file.resolve()?;
    fits_in_memory(scene.grains(), spec)?;
    check_ranges(&scene, spec, args)?;
    // A deposit is read (and a bad one refused) before the output folder is touched.
    let cached = match &args.deposits {
        Some(dir) => read_deposit(dir, &scene)?,
        None => None,
    };
    // Everything is validated: only now is the folder looked at. A scene file inside the
    // folder that --force replaces would be rewritten by its resolved copy: refused.
    if args.force && Path::new(spec).is_file() {
        outdir::refuse_input_inside(Path::new(spec), out)?;
    }
    let mut od = OutputDir::claim(out, COMMAND, Existing::RefuseUnlessForced, args.force)
        .map_err(|e| match e {
            OutDirError::Own { dir, .. } => anyhow::anyhow!(
                "{} already holds a simulation: use --resume {} to continue it, or --force to replace it",
                dir.display(),
                dir.display()
            ),
            e => e.into(),
        })?;
    od.files(SIM_FILES)?;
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
    // The preparation asks this every 2000 steps: the stop flag, and (without a terminal,
    // where the spinner is hidden) a line every 30 s so that a batch log shows it is alive.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let said = std::cell::Cell::new(Instant::now());
    let grains = scene.grains();
    let asked = || {
        if !tty && said.get().elapsed().as_secs_f64() >= 30.0 {
            eprintln!(
                "simulate: preparing {grains} grains, {:.0} s so far",
                started.elapsed().as_secs_f64()
            );
            said.set(Instant::now());
        }
        stop.any.load(std::sync::atomic::Ordering::Relaxed)
    };
    let prepared = prepare::prepare_from(&scene, &asked, cached.as_ref().map(|c| c.1.clone()));
    let (world, prep) = match prepared {
        Err(SceneError::Interrupted) => {
            spinner.finish_and_clear();
            eprintln!(
                "interrupted during the preparation, which is not checkpointed: {} holds only scene.toml; start again with `kinkseg simulate --scene {spec} --out {} --force`",
                out.display(),
                out.display()
            );
            drop(od); // releases the lock: process::exit runs no destructors
            let by_term = stop.term.load(std::sync::atomic::Ordering::Relaxed);
            std::process::exit(if by_term { 143 } else { 130 });
        }
        Ok((w, p, deposit)) => {
            if let (Some(dir), None) = (&args.deposits, &cached) {
                // A cache: a deposit that cannot be stored costs the next run its settling,
                // not this run its results.
                if let Err(e) = write_deposit(dir, &scene, &deposit) {
                    eprintln!(
                        "warning: the settled deposit was not stored in {}: {e:#}",
                        dir.display()
                    );
                }
            }
            (w, p)
        }
        Err(e) => return Err(e.into()),
    };
    spinner.finish_and_clear();
    eprintln!(
        "prepared {} grains in {:.1} s (settling {}, f/2 state and kink {:.1} s){}",
        world.particles().len(),
        started.elapsed().as_secs_f64(),
        match &cached {
            Some((path, _)) => format!("reused from {}", path.display()),
            None => format!("{:.1} s", prep.settle_s),
        },
        prep.f2_s,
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
    drive(&scene, state, files, od, &stop)
}

/// The deposit file of `scene` in `dir`: named by its key ([`prepare::deposit_key`]).
fn deposit_path(dir: &Path, scene: &Scene) -> PathBuf {
    dir.join(format!("{:016x}.deposit", prepare::deposit_key(scene)))
}

/// The settled deposit of `scene` from `dir`, if one is there. A file of that name that is
/// not a deposit of this key is refused (never replaced: kinkseg did not write it so).
pub(crate) fn read_deposit(
    dir: &Path,
    scene: &Scene,
) -> anyhow::Result<Option<(PathBuf, kinkseg_sim::dem::Particles)>> {
    if dir.exists() && !dir.is_dir() {
        bail!("--deposits {}: not a folder", dir.display());
    }
    let path = deposit_path(dir, scene);
    if !path.is_file() {
        return Ok(None);
    }
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let key = prepare::deposit_key(scene);
    match kinkseg_sim::scene::deposit::from_bytes(key, &bytes) {
        Ok(p) => Ok(Some((path, p))),
        Err(e) => bail!(
            "{}: {e}; remove it (kinkseg settles again and rewrites it) or choose another --deposits folder",
            path.display()
        ),
    }
}

/// Stores `scene`'s settled deposit in `dir` (created if missing), by a temporary name and a
/// rename, so that a point running beside this one reads either nothing or the whole file.
pub(crate) fn write_deposit(
    dir: &Path,
    scene: &Scene,
    deposit: &kinkseg_sim::dem::Particles,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = deposit_path(dir, scene);
    if path.exists() {
        // Another point settled the same deposit meanwhile: keep its file (same bytes).
        return Ok(());
    }
    let bytes = kinkseg_sim::scene::deposit::to_bytes(prepare::deposit_key(scene), deposit);
    write_atomic(&path, |w| Ok(w.write_all(&bytes)?))
}

/// What a resume found in the folder, all checked before any file is opened for writing.
enum Resumable {
    /// A run to continue from its checkpoint, each output cut back to the recorded length.
    Continue(RunState, [u64; 3]),
    /// A run killed after its spool became strobe.parquet, before run.toml: only the last
    /// step of finishing is left.
    Finishing(RunState),
}

/// Checks the checkpoint's recorded lengths against the files (a line boundary in the two
/// CSVs, whole strobe rows of every grain in the spool) before anything is touched.
fn check_lengths(dir: &Path, lengths: [u64; 3], state: &RunState) -> anyhow::Result<bool> {
    let ckpt = dir.join("checkpoint.bin");
    for (name, len) in [("series.csv", lengths[0]), ("kinks.csv", lengths[1])] {
        let path = dir.join(name);
        let have = std::fs::metadata(&path)
            .with_context(|| {
                format!(
                    "{}: missing (the checkpoint records {len} bytes)",
                    path.display()
                )
            })?
            .len();
        if have < len {
            bail!(
                "{}: {have} bytes, shorter than the {len} that {} records: the folder was changed; nothing was touched",
                path.display(),
                ckpt.display()
            );
        }
        if len > 0 {
            use std::io::{Read, Seek, SeekFrom};
            let mut f = std::fs::File::open(&path)?;
            f.seek(SeekFrom::Start(len - 1))?;
            let mut b = [0u8];
            f.read_exact(&mut b)?;
            if b[0] != b'\n' {
                bail!(
                    "{}: the checkpoint's length for {} ({len} bytes) is not at the end of a line: corrupt checkpoint; nothing was touched",
                    ckpt.display(),
                    path.display()
                );
            }
        }
    }
    let rows = state.progress.frames * state.world.particles().len() as u64;
    let expected = rows * crate::io::simdir::STROBE_ROW_BYTES;
    if lengths[2] != expected {
        bail!(
            "{}: the checkpoint records {} spool bytes, but {} strobes of {} grains are {expected} bytes ({} bytes a row): corrupt checkpoint; nothing was touched",
            ckpt.display(),
            lengths[2],
            state.progress.frames,
            state.world.particles().len(),
            crate::io::simdir::STROBE_ROW_BYTES
        );
    }
    let spool = dir.join(crate::io::simdir::SPOOL);
    match std::fs::metadata(&spool) {
        Ok(m) if m.len() >= lengths[2] => Ok(false),
        Ok(m) => bail!(
            "{}: {} bytes, shorter than the {} that {} records: the folder was changed; nothing was touched",
            spool.display(),
            m.len(),
            lengths[2],
            ckpt.display()
        ),
        Err(_) if state.finished() && dir.join("strobe.parquet").is_file() => Ok(true),
        Err(_) => bail!(
            "{}: missing, and the run has not finished (t = {:.6} of {:.6}): nothing to resume from",
            spool.display(),
            state.world.time,
            state.progress.t_end
        ),
    }
}

fn resume(dir: &Path, cycles: Option<f64>) -> anyhow::Result<()> {
    let scene_path = dir.join("scene.toml");
    let text = crate::io::scenes::read_scene_toml(&scene_path)?;
    let mut scene = SceneFile::from_toml(&text)
        .with_context(|| format!("in {}", scene_path.display()))?
        .resolve()?;
    if let Some(c) = cycles
        && !(c.is_finite() && c > 0.0)
    {
        bail!("--cycles {c}: production cycles must be a positive number of periods T");
    }
    // A folder written before manifests existed is taken as is (force: nothing is removed);
    // its files are adopted only once the checkpoint's checksum has held.
    let legacy = outdir::Manifest::read(dir)?.is_none();
    let mut od = OutputDir::claim(dir, COMMAND, Existing::Continue, legacy)?;
    let finished = dir.join("run.toml").exists();
    let extend = cycles.filter(|&c| c > scene.file.cycles);
    if finished && extend.is_none() {
        println!(
            "{}: this run has finished (run.toml is there); nothing to resume (give --cycles above its {} to extend it)",
            dir.display(),
            scene.file.cycles
        );
        return Ok(());
    }
    let (lengths, bytes) = read_checkpoint(dir)?;
    let mut state = RunState::from_bytes(&scene, |p, t| prepare::driven(&scene, p, t), &bytes)
        .with_context(|| format!("{}/checkpoint.bin", dir.display()))?;
    if finished {
        // Extending a finished run: its last checkpoint is its end; the strobes go back into
        // the spool (the runner appends to it), run.toml goes (the run is unfinished again),
        // and the resume below goes on as for a run cut short. A kill in between leaves a
        // folder that this same command (or a plain --resume, which finishes it again) takes.
        if !state.finished() {
            bail!(
                "{}: run.toml says the run finished, but its checkpoint is at t = {:.6} of {:.6}: corrupt folder; nothing was touched",
                dir.display(),
                state.world.time,
                state.progress.t_end
            );
        }
        let rows = state.progress.frames * state.world.particles().len() as u64;
        if lengths[2] != rows * crate::io::simdir::STROBE_ROW_BYTES {
            bail!(
                "{}/checkpoint.bin: records {} spool bytes, not {rows} strobe rows: corrupt checkpoint; nothing was touched",
                dir.display(),
                lengths[2]
            );
        }
        if legacy {
            od.adopt(&SIM_FILES)?;
        }
        od.files(SIM_FILES)?;
        crate::io::spool_back::spool_from_strobe(dir, rows)?;
        std::fs::remove_file(dir.join("run.toml"))
            .with_context(|| format!("removing {}/run.toml", dir.display()))?;
        eprintln!(
            "{}: extending the finished run from {} T to {} T",
            dir.display(),
            scene.file.cycles,
            extend.unwrap_or_default()
        );
    }
    let new_text = match cycles {
        Some(c) if c != scene.file.cycles => Some(end_at(dir, &text, &mut scene, &state, c)?),
        _ => None,
    };
    // The end of production as the folder's scene.toml says (the same sum as at the start, so
    // an unchanged run resumes bit for bit; a --cycles given before a kill holds after it).
    state.progress.t_end = state.progress.t_start + scene.file.cycles * scene.period();
    let what = if check_lengths(dir, lengths, &state)? {
        if new_text.is_some() {
            bail!(
                "{}: the run has written its strobe file already; --cycles cannot change it (resume without --cycles to finish it)",
                dir.display()
            );
        }
        Resumable::Finishing(state)
    } else {
        Resumable::Continue(state, lengths)
    };
    if legacy {
        od.adopt(&SIM_FILES)?;
    }
    od.files(SIM_FILES)?;
    if let Some(t) = &new_text {
        write_atomic(&scene_path, |w| Ok(w.write_all(t.as_bytes())?))?;
        println!(
            "{}: production now ends at {} T (scene.toml updated)",
            dir.display(),
            scene.file.cycles
        );
    }
    match what {
        Resumable::Finishing(state) => {
            eprintln!(
                "{}: the run had finished its strobe file; writing run.toml",
                dir.display()
            );
            let ran = Ran {
                wall_s: 0.0,
                particle_steps: 0.0,
            };
            finish(&scene, &state, &od, ran)
        }
        Resumable::Continue(state, lengths) => {
            eprintln!(
                "resuming {} at t = {:.6} s (checkpoint {})",
                dir.display(),
                scene.scales.time_to_si(state.world.time),
                state.progress.checkpoints
            );
            let files = SimFiles::open(dir, &scene, Some(lengths))?;
            let stop = stop_flag()?;
            drive(&scene, state, files, od, &stop)
        }
    }
}

/// The production a call of [`drive`] ran (for run.toml).
struct Ran {
    wall_s: f64,
    particle_steps: f64,
}

fn drive(
    scene: &Scene,
    mut state: RunState,
    mut files: SimFiles,
    od: OutputDir,
    stop: &Stop,
) -> anyhow::Result<()> {
    let dir = od.path().to_path_buf();
    let cycles = (state.progress.t_end - state.progress.t_start) / scene.period();
    let bar = ProgressBar::new(1000);
    bar.set_style(ProgressStyle::with_template(
        "simulate {bar:40} {msg} eta {eta}",
    )?);
    let (bar2, tau, period) = (bar.clone(), scene.scales.tau_s(), scene.period());
    let t_start = state.progress.t_start;
    let mut window = (Instant::now(), 0u64);
    let mut rate = 0.0;
    // Without a terminal (a batch job, a log file) the bar is hidden: a line every 30 s.
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut said = Instant::now();
    files.on_progress = Box::new(move |done, steps| {
        window.1 += steps;
        let dt = window.0.elapsed().as_secs_f64();
        if dt > 1.0 {
            rate = window.1 as f64 / dt;
            window = (Instant::now(), 0);
        }
        let msg = format!(
            "{:.1}/{cycles:.1} T, t = {:.4} s, {:.2e} particle-steps/s",
            done * cycles,
            (t_start + done * cycles * period) * tau,
            rate
        );
        if !tty && said.elapsed().as_secs_f64() >= 30.0 {
            eprintln!("simulate: {msg}");
            said = Instant::now();
        }
        bar2.set_position((done * 1000.0) as u64);
        bar2.set_message(msg);
    });
    let started = Instant::now();
    let (steps0, builds0) = (state.world.steps, state.world.neighbors.builds);
    let ending = state.run(scene, &mut files, &stop.any).map_err(|e| e.0)?;
    bar.finish_and_clear();
    files.flush()?;
    let wall = started.elapsed().as_secs_f64();
    let psteps = (state.world.steps - steps0) as f64 * state.world.particles().len() as f64;
    let t = state.world.timings;
    let stages: Vec<String> = t
        .named()
        .iter()
        .map(|(n, s)| format!("{n} {s:.1} s"))
        .collect();
    match ending {
        Ending::Interrupted => {
            eprintln!(
                "interrupted: checkpoint written; continue with `kinkseg simulate --resume {}`",
                dir.display()
            );
            drop(files);
            drop(od); // releases the lock: process::exit runs no destructors
            let by_term = stop.term.load(std::sync::atomic::Ordering::Relaxed);
            std::process::exit(if by_term { 143 } else { 130 });
        }
        Ending::Finished => {
            drop(files);
            let ran = Ran {
                wall_s: wall,
                particle_steps: psteps,
            };
            finish(scene, &state, &od, ran)?;
            println!(
                "simulate: {} cycles of {} grains in {:.1} s ({:.3e} particle-steps/s, {} threads); {} strobes; largest overlap {:.2} % σ",
                // The count summed from periods of dt: 150, not 149.99999999999997.
                (cycles * 1e9).round() / 1e9,
                state.world.particles().len(),
                wall,
                psteps / wall.max(1e-9),
                rayon::current_num_threads(),
                state.progress.frames,
                100.0 * state.world.overlap_max
            );
            let (steps, builds) = (
                state.world.steps - steps0,
                state.world.neighbors.builds - builds0,
            );
            println!(
                "stages: {}; neighbour rebuilds {builds} (every {:.1} steps)",
                stages.join(", "),
                steps as f64 / builds.max(1) as f64
            );
            println!(
                "wrote {}: scene.toml, series.csv, kinks.csv, strobe.parquet, checkpoint.bin, run.toml",
                dir.display()
            );
        }
    }
    Ok(())
}

/// Finishes a run: the spool into strobe.parquet (skipped when a kill came after that and
/// before run.toml: finishing is idempotent), then run.toml, last.
fn finish(scene: &Scene, state: &RunState, od: &OutputDir, ran: Ran) -> anyhow::Result<()> {
    let dir = od.path();
    let rows = finish_strobe(dir)?;
    let run_toml = format!(
        "grains = {}\nframes = {}\nstrobe_rows = {rows}\nwall_s = {}\nparticle_steps_per_s = {}\nthreads = {}\nlargest_overlap_m = {}\n",
        state.world.particles().len(),
        state.progress.frames,
        ran.wall_s,
        ran.particle_steps / ran.wall_s.max(1e-9),
        rayon::current_num_threads(),
        scene.scales.length_to_si(state.world.overlap_max)
    );
    write_atomic(&dir.join("run.toml"), |w| {
        Ok(w.write_all(run_toml.as_bytes())?)
    })
}

/// `--resume DIR --cycles C`: checks that the run can end at C cycles (not before the
/// checkpoint it resumes from) and returns the folder's scene.toml with its `cycles` line set to
/// C and a comment saying so; `scene` takes the new count.
fn end_at(
    dir: &Path,
    text: &str,
    scene: &mut Scene,
    state: &RunState,
    c: f64,
) -> anyhow::Result<String> {
    let done = (state.world.time - state.progress.t_start) / scene.period();
    if c < done - 1e-9 {
        bail!(
            "--cycles {c}: {} has run {done:.3} T of production already (its last checkpoint); give at least that many",
            dir.display()
        );
    }
    let old = scene.file.cycles;
    let mut out = String::new();
    let mut replaced = false;
    for line in text.lines() {
        if !replaced && line.trim_start().starts_with("cycles = ") {
            out.push_str(&format!(
                "# production cycles set to {c} by `kinkseg simulate --resume --cycles {c}` (the run began with {old})\ncycles = {c}\n"
            ));
            replaced = true;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if !replaced {
        bail!(
            "{}: no top-level `cycles = ` line to change",
            dir.join("scene.toml").display()
        );
    }
    scene.file.cycles = c;
    Ok(out)
}
