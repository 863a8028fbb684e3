//! `kinkseg bench dem`: throughput of the DEM on a built-in scene (`bench-layer` by default),
//! timing only the driven steps. The settled start is made once and cached beside the binary
//! (`<exe dir>/kinkseg-cache/`, or `$KINKSEG_CACHE`), never timed. Prints the per-stage times,
//! then as the very last line of output `particle_steps_per_s=X threads=T grains=N`.
//! `--write-lammps DIR` writes the same scene for LAMMPS (`sim/benches/peers/`) and exits.
//! `--contend N` runs N busy processes (`kinkseg bench busy`, a hidden subcommand) beside the
//! timed run, to measure the defaults on a busy machine.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand, ValueEnum};
use kinkseg_sim::dem::{ForceScheme, PairCoeffs, Particles, World};
use kinkseg_sim::scene::layer::{BUILTIN, LayerScene, builtin, start_from_text, start_to_text};

use crate::io::lammps::coeffs::Granular;

/// Arguments of `kinkseg bench`.
#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// What to benchmark.
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// The benchmarks.
#[derive(Debug, Clone, Subcommand)]
pub enum BenchWhat {
    /// The DEM engine on a built-in layer scene.
    Dem(DemBenchArgs),
    /// The whole `kinkseg track` run on synthetic 1024×1024 frames, scored against truth.
    Track(crate::commands::bench_track::TrackBenchArgs),
    /// A CPU-bound busy loop for SECONDS (the competitor that `bench dem --contend` starts).
    #[command(hide = true)]
    Busy {
        /// How long to spin.
        #[arg(long, default_value_t = 3600.0)]
        seconds: f64,
    },
}

/// The pair-force scheme (see `kinkseg_sim::dem::forces`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SchemeArg {
    /// Half list, per-entry slots, fixed-order gather (each pair once).
    Half,
    /// Full list, each grain gathers (each pair twice).
    Gather,
}

/// How the parallel regions pick their width (`kinkseg_sim::dem::Width`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WidthArg {
    /// Measure both and take the faster (the default of every command).
    Auto,
    /// Always every thread of the pool (the behaviour before the width was measured).
    Pool,
    /// Always one thread.
    One,
}

/// Arguments of `kinkseg bench dem`.
#[derive(Debug, Clone, Args)]
pub struct DemBenchArgs {
    /// Drive cycles T = 1/f to run (fractions allowed).
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    pub cycles: f64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
    /// Built-in scene: bench-layer (3,200 grains), paper-fig2 (12,800), bench-mini (96).
    #[arg(long, default_value = "bench-layer", value_name = "NAME")]
    pub scene: String,
    /// Pair-force scheme.
    #[arg(long, value_enum, default_value_t = SchemeArg::Half)]
    pub scheme: SchemeArg,
    /// Write the scene's settled start and parameters for LAMMPS into DIR, then exit.
    #[arg(long, value_name = "DIR")]
    pub write_lammps: Option<PathBuf>,
    /// Width of the parallel regions: measured and chosen as the machine allows (auto), or
    /// fixed to the whole pool or to one thread (for comparison).
    #[arg(long, value_enum, default_value_t = WidthArg::Auto)]
    pub width: WidthArg,
    /// Run N CPU-bound busy processes beside the timed run (a busy lab workstation or an
    /// oversubscribed node); they start before the timing and are stopped after it.
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub contend: usize,
}

/// Busy processes beside a benchmark, stopped (killed and reaped) on drop.
struct Competitors(Vec<std::process::Child>);

impl Competitors {
    fn start(n: usize) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("finding kinkseg's own executable")?;
        let mut children = Vec::with_capacity(n);
        for _ in 0..n {
            children.push(
                std::process::Command::new(&exe)
                    .args(["bench", "busy"])
                    .stdin(std::process::Stdio::null())
                    .stdout(std::process::Stdio::null())
                    .spawn()
                    .context("starting a busy process")?,
            );
        }
        Ok(Self(children))
    }
}

impl Drop for Competitors {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Spins on one core for `seconds` (never optimised away: the sum is printed).
fn busy(seconds: f64) -> anyhow::Result<()> {
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds {seconds}: give a positive number");
    }
    let t0 = std::time::Instant::now();
    let mut x = 0u64;
    while t0.elapsed().as_secs_f64() < seconds {
        for k in 0..1_000_000u64 {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(k);
        }
    }
    println!("{x}");
    Ok(())
}

/// Runs `kinkseg bench ...`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    match &args.what {
        BenchWhat::Dem(a) => run_dem(a),
        BenchWhat::Track(a) => crate::commands::bench_track::run(a),
        BenchWhat::Busy { seconds } => busy(*seconds),
    }
}

fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("KINKSEG_CACHE") {
        return PathBuf::from(d);
    }
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("kinkseg-cache")))
        .unwrap_or_else(|| std::env::temp_dir().join("kinkseg-cache"))
}

/// The settled start of `scene`, from the cache or made now (and cached).
fn settled(scene: &LayerScene, tty: bool) -> anyhow::Result<Particles> {
    let path = cache_dir().join(format!("{}-start-v1.txt", scene.name));
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Some(p) = start_from_text(scene, &text)
    {
        return Ok(p);
    }
    if tty {
        eprintln!(
            "settling {} ({} grains), once; cached at {}",
            scene.name,
            scene.grains(),
            path.display()
        );
    }
    let p = scene
        .settle()
        .with_context(|| format!("settling {}", scene.name))?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    write_file(&path, start_to_text(scene, &p).as_bytes())
        .with_context(|| format!("caching the settled start at {}", path.display()))?;
    Ok(p)
}

fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::io::atomic::write_atomic(path, |w| Ok(w.write_all(bytes)?))
}

fn run_dem(a: &DemBenchArgs) -> anyhow::Result<()> {
    let Some(scene) = builtin(&a.scene) else {
        bail!(
            "unknown scene `{}`; built-in scenes: {}",
            a.scene,
            BUILTIN.join(", ")
        );
    };
    if !(a.cycles.is_finite() && a.cycles > 0.0) {
        bail!("--cycles {}: must be a number > 0", a.cycles);
    }
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        bail!("--threads 0: need at least one thread");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let tty = std::io::stderr().is_terminal();
    let scheme = match a.scheme {
        SchemeArg::Half => ForceScheme::HalfList,
        SchemeArg::Gather => ForceScheme::Gather,
    };
    let start = pool.install(|| settled(&scene, tty))?;
    if let Some(dir) = &a.write_lammps {
        return write_lammps(&scene, &start, a.cycles, dir);
    }
    let mut world = pool.install(|| scene.driven_world(start, scheme))?;
    world.fix_width(match a.width {
        WidthArg::Auto => None,
        WidthArg::Pool => Some(1),
        WidthArg::One => Some(0),
    });
    let steps = (a.cycles * scene.steps_per_cycle()).round().max(1.0) as u64;
    let bar = if tty {
        indicatif::ProgressBar::new(steps)
    } else {
        indicatif::ProgressBar::hidden()
    };
    // Progress in ~50 parts, at least 500 steps each: each `run_steps` call is one parallel
    // region between neighbour rebuilds, and a region costs a wake-up of the other threads.
    let chunk = (steps / 50).max(500);
    let competitors = Competitors::start(a.contend)?;
    if a.contend > 0 {
        // Let the competitors reach their loops before the clock starts.
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let t0 = std::time::Instant::now();
    let mut said = t0;
    pool.install(|| -> anyhow::Result<()> {
        let mut done = 0;
        while done < steps {
            let n = chunk.min(steps - done);
            world.run_steps(n)?;
            done += n;
            bar.inc(n);
            if !tty && said.elapsed().as_secs_f64() >= 30.0 {
                eprintln!(
                    "bench dem: {done}/{steps} steps, {:.0} s",
                    t0.elapsed().as_secs_f64()
                );
                said = std::time::Instant::now();
            }
        }
        Ok(())
    })?;
    let wall = t0.elapsed().as_secs_f64();
    drop(competitors);
    bar.finish_and_clear();
    report(&world, &scene, threads, steps, wall, a)
}

fn report(
    w: &World,
    scene: &LayerScene,
    threads: usize,
    steps: u64,
    wall: f64,
    a: &DemBenchArgs,
) -> anyhow::Result<()> {
    let n = w.particles().len();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "scene {} ({} grains), {} cycles = {steps} steps of dt = {} τ, scheme {:?}, {threads} threads",
        scene.name, n, a.cycles, w.config.dt, w.config.scheme
    )?;
    let total = w.timings.total();
    writeln!(out, "{:<18} {:>10} {:>7}", "stage", "seconds", "share")?;
    for (name, s) in w.timings.named() {
        writeln!(
            out,
            "{name:<18} {s:>10.3} {:>6.1}%",
            100.0 * s / total.max(1e-300)
        )?;
    }
    writeln!(out, "{:<18} {:>10.3}", "wall", wall)?;
    writeln!(
        out,
        "neighbour rebuilds {} (every {:.0} steps), largest overlap {:.4} σ, memory {:.0} B/grain",
        w.neighbors.builds,
        steps as f64 / w.neighbors.builds.max(1) as f64,
        w.overlap_max,
        w.heap_bytes() as f64 / n as f64
    )?;
    let touching = w.neighbors.active.iter().filter(|&&a| a).count();
    writeln!(
        out,
        "listed pairs {:.2} per grain, touching at the end {:.2} per grain",
        w.neighbors.len() as f64 / n as f64,
        touching as f64 / n as f64
    )?;
    let regions = w.width().regions;
    writeln!(
        out,
        "parallel regions: {} on one thread, {} on the pool{}",
        regions[0],
        regions[1],
        if a.contend > 0 {
            format!(" ({} busy processes beside)", a.contend)
        } else {
            String::new()
        }
    )?;
    writeln!(
        out,
        "particle_steps_per_s={:.0} threads={threads} grains={n}",
        (n as f64 * steps as f64) / wall
    )?;
    out.flush()?;
    Ok(())
}

/// `DIR/start.data` (LAMMPS `read_data`, atom_style sphere) and `DIR/params.lmp` (variables).
fn write_lammps(scene: &LayerScene, p: &Particles, cycles: f64, dir: &Path) -> anyhow::Result<()> {
    // A deck folder: an earlier deck there is replaced, a folder kinkseg did not write refused.
    let mut od = crate::io::outdir::OutputDir::claim(
        dir,
        "bench dem --write-lammps",
        crate::io::outdir::Existing::Replace,
        false,
    )?;
    od.files(["start.data", "params.lmp"])?;
    // The same data-file writer and contact coefficients as `kinkseg export lammps`.
    let zmax = p.pos.iter().fold(0.0f64, |m, x| m.max(x.z));
    let d = crate::io::lammps::data_file::data_file(
        &format!(
            "kinkseg {} settled start (reduced units: sigma, m, tau)",
            scene.name
        ),
        p,
        &[kinkseg_sim::dem::Species::UNIT],
        &crate::io::lammps::data_file::DataBox {
            lx: scene.lx,
            ly: scene.ly,
            zlo: -4.0,
            zhi: zmax + 60.0,
        },
    );
    write_file(&dir.join("start.data"), d.as_bytes())?;
    let m = &scene.material;
    let e = m.restitution.stiffness_e();
    let pair = Granular::from_coeffs(&PairCoeffs::new(m, 0.5), e);
    let wall = Granular::from_coeffs(&PairCoeffs::new(m, 1.0), e);
    let drive = scene.drive()?;
    let sc = scene.scales();
    let amp = sc.length_to_red(drive.amplitude_m);
    let omega = drive.omega() * sc.tau_s();
    let gn = pair.gamma_n;
    let v0 = sc.velocity_to_red(drive.v(0.0));
    let steps = (cycles * scene.steps_per_cycle()).round().max(1.0) as u64;
    let vars = format!(
        "# kinkseg {} for LAMMPS (reduced units); generated by kinkseg bench dem --write-lammps\n\
         variable kn equal {}\nvariable kt equal {}\nvariable gn equal {gn}\nvariable gt equal {}\n\
         variable knw equal {}\nvariable ktw equal {}\nvariable mu equal {}\n\
         variable amp equal {amp}\nvariable omega equal {omega}\nvariable v0 equal {v0}\n\
         variable dt equal {}\nvariable lx equal {}\nvariable steps equal {steps}\n\
         variable grains equal {}\n",
        scene.name,
        pair.k_n,
        pair.k_t,
        gn * pair.x_gamma_t,
        wall.k_n,
        wall.k_t,
        pair.mu,
        scene.dt,
        scene.lx,
        p.len()
    );
    write_file(&dir.join("params.lmp"), vars.as_bytes())?;
    println!(
        "wrote {} and {}",
        dir.join("start.data").display(),
        dir.join("params.lmp").display()
    );
    Ok(())
}
