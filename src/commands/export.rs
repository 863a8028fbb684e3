//! `kinkseg export lammps --scene NAME|FILE --out DECK`: a scene prepared by kinkseg
//! (deposited, settled, driven into the f/2 state, kink seeded: the same preparation as
//! `simulate`, bit for bit) written as a LAMMPS deck that runs its production: `data.lmp`,
//! `in.kinkseg`, `deck.toml`, `scene.toml`, `README.md` (every departure from kinkseg's model,
//! the command lines) and `run.sbatch`. `kinkseg import lammps DECK --out SIMDIR` reads the
//! run back (docs/lammps.md).

use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use kinkseg_sim::scene::{Scene, prepare};

use crate::io::atomic::write_atomic;
use crate::io::lammps::data_file::{DataBox, data_file};
use crate::io::lammps::deck::{self, DECK_FORMAT, DeckToml};
use crate::io::lammps::lattice::Lattice;
use crate::io::outdir::{Existing, OutputDir};

/// Arguments of `kinkseg export`.
#[derive(Debug, Clone, Args)]
pub struct ExportArgs {
    /// What to export to.
    #[command(subcommand)]
    pub to: ExportTo,
}

/// The targets of `kinkseg export`.
#[derive(Debug, Clone, Subcommand)]
pub enum ExportTo {
    /// A LAMMPS deck (GRANULAR package, any MPI rank count) of a scene that kinkseg prepares.
    Lammps(ExportLammpsArgs),
}

/// Arguments of `kinkseg export lammps`.
#[derive(Debug, Clone, Args)]
pub struct ExportLammpsArgs {
    /// The scene: a built-in name (`simulate --list`) or a TOML file.
    #[arg(long)]
    pub scene: String,
    /// The deck's folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Override the scene's production cycles (periods T; fractions allowed).
    #[arg(long)]
    pub cycles: Option<f64>,
    /// Replace a deck kinkseg wrote there (a folder that also holds a LAMMPS run's outputs is
    /// renamed aside, never emptied).
    #[arg(long)]
    pub force: bool,
    /// Threads of the preparation (default: all cores); the deck does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// A folder of settled deposits, as `simulate --deposits`.
    #[arg(long, value_name = "DIR")]
    pub deposits: Option<PathBuf>,
    /// MPI ranks of the deck's batch script and README command lines (the deck itself runs on
    /// any number).
    #[arg(long, default_value_t = 4)]
    pub ranks: usize,
    /// Who prepares the layer: `prepared` (kinkseg, here: settled, f/2 state, kink seeded,
    /// bit for bit as `simulate`) or `lattice` (kinkseg's packed lattice at rest, and the deck
    /// settles, drives and seeds the kink itself: for scenes too large to prepare here).
    #[arg(long, value_parser = ["prepared", "lattice"], default_value = "prepared")]
    pub start: String,
    /// Export a drive outside the usual ranges (as `simulate --allow-unusual`).
    #[arg(long)]
    pub allow_unusual: bool,
}

/// The command's name in a folder's manifest.
const COMMAND: &str = "export lammps";

/// The files a deck holds (those `--force` replaces).
const DECK_FILES: [&str; 6] = [
    "data.lmp",
    "in.kinkseg",
    "deck.toml",
    "scene.toml",
    "README.md",
    "run.sbatch",
];

/// A deck's rate on one MPI rank here (particle-steps/s): the exported `paper-fig2` deck,
/// 12,769 grains, 1 T, 54.6–57.8 s (AMD EPYC, 2026-12-24, load average 3 from two niced runs;
/// docs/lammps.md), for the deck's cost estimate.
pub const LAMMPS_PARTICLE_STEPS_PER_CORE_S: f64 = 8.0e6;

/// The same deck's parallel efficiency on 2 ranks (1.62× the speed of one: 32.5–36.7 s), which
/// the estimate for a run on several ranks assumes.
pub const LAMMPS_TWO_RANK_EFFICIENCY: f64 = 0.81;

/// Runs `kinkseg export`.
pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    match &args.to {
        ExportTo::Lammps(a) => lammps(a),
    }
}

fn lammps(a: &ExportLammpsArgs) -> anyhow::Result<()> {
    let mut file = crate::io::scenes::load_dem(&a.scene)?;
    if let Some(c) = a.cycles {
        if !(c.is_finite() && c > 0.0) {
            bail!("--cycles {c}: production cycles must be a positive number of periods T");
        }
        file.cycles = c;
    }
    if a.ranks == 0 {
        bail!("--ranks 0: a deck runs on at least one MPI rank");
    }
    let scene = file.resolve()?;
    let unusual = scene.drive.unusual();
    if !unusual.is_empty() && !a.allow_unusual {
        bail!(
            "scene {}: {}; give --allow-unusual to export it anyway",
            a.scene,
            unusual.join("; ")
        );
    }
    super::simulate::fits_in_memory(scene.grains(), &a.scene)?;
    // Everything the deck's texts need from the scene alone is checked before the disk.
    deck::dphi_variables(&scene).with_context(|| format!("scene {}", a.scene))?;
    OutputDir::preflight(&a.out, COMMAND, Existing::RefuseUnlessForced, a.force)?;
    let cached = match &a.deposits {
        Some(dir) => super::simulate::read_deposit(dir, &scene)?,
        None => None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    let started = Instant::now();
    let lattice = a.start == "lattice";
    if !lattice {
        // kinkseg's preparation here: at most 100 τ of settling at t_c/20 = 0.001 τ, then the
        // f/2 periods at the scene's step (simulate's one-thread rate).
        let settle_steps = lattice_plan_settle_steps();
        let f2_steps = scene.file.kink.f2_cycles * scene.period() / scene.dt;
        let seconds = scene.grains() as f64 * (settle_steps + f2_steps) / 1.0e7;
        if seconds > 86_400.0 {
            bail!(
                "scene {}: kinkseg's preparation of {} grains here would take up to {:.1} days (settling and {} T of the f/2 state at 1e7 particle-steps/s): give --start lattice, so that the deck settles, drives and seeds the kink in LAMMPS",
                a.scene,
                scene.grains(),
                seconds / 86_400.0,
                scene.file.kink.f2_cycles
            );
        }
    }
    let (particles, t0, plan, kink_note) = if lattice {
        // Step 1 only (cheap at any size): the deck does the rest.
        let z0 = scene.scales.length_to_red(scene.drive.z(0.0));
        let packed = prepare::pack(&scene, z0);
        let c = deck::clock(&scene, 0.0, scene.file.cycles);
        let plan = Lattice::plan(&scene, c.dt, c.steps_per_period);
        let t0 = plan.t_production;
        let note = match scene.kink_x {
            Some(x) => format!(
                "; the deck seeds the kink at x = {:.4} m",
                scene.scales.length_to_si(x)
            ),
            None => String::new(),
        };
        (packed, t0, Some(plan), note)
    } else {
        eprintln!(
            "export: preparing {} grains as `simulate` does (deposition, settling, f/2 state, kink)",
            scene.grains()
        );
        // The preparation asks this every 2000 steps: a line every 30 s, so that a long one
        // shows it is alive (Ctrl-C stops it; nothing is written before it ends).
        let (world, prep, deposit) = pool.install(|| {
            let said = std::cell::Cell::new(Instant::now());
            let alive = || {
                if said.get().elapsed().as_secs_f64() >= 30.0 {
                    eprintln!(
                        "export: preparing {} grains, {:.0} s so far",
                        scene.grains(),
                        started.elapsed().as_secs_f64()
                    );
                    said.set(Instant::now());
                }
                false
            };
            prepare::prepare_from(&scene, &alive, cached.as_ref().map(|c| c.1.clone()))
        })?;
        if let (Some(dir), None) = (&a.deposits, &cached)
            && let Err(e) = super::simulate::write_deposit(dir, &scene, &deposit)
        {
            eprintln!(
                "warning: the settled deposit was not stored in {}: {e:#}",
                dir.display()
            );
        }
        let note = match &prep.kink {
            Some(k) => format!(
                ", one kink at x = {:.4} m",
                scene.scales.length_to_si(k.mean_x())
            ),
            None => String::new(),
        };
        let t0 = world.time;
        (world.particles().clone(), t0, None, note)
    };
    let clock = deck::clock(&scene, t0, scene.file.cycles);
    let (bins_x, bins_y) = deck::bins(&scene);
    let p = &particles;
    let (amp, r) = (
        scene.scales.length_to_red(scene.drive.amplitude_m),
        scene.drive.sub_ratio,
    );
    let zmax = p.pos.iter().fold(0.0f64, |m, x| m.max(x.z));
    let data = data_file(
        &format!(
            "kinkseg scene {} {} (reduced units: sigma, small-grain mass, tau)",
            scene.file.name,
            if lattice {
                "packed at rest: the deck settles it".to_string()
            } else {
                format!("prepared at t = {t0} tau")
            }
        ),
        p,
        &scene.species,
        &DataBox {
            lx: scene.lx,
            ly: scene.ly,
            zlo: -(amp * (1.0 + r) + 2.0),
            zhi: zmax + 20.0,
        },
    );
    let id = deck::deck_id(
        &data,
        &deck::input_script(&scene, &clock, t0, "", plan.as_ref())?,
    );
    let script = deck::input_script(&scene, &clock, t0, &id, plan.as_ref())?;
    let (e, v_at) = crate::io::lammps::coeffs::deck_restitution(&scene);
    let numbers = DeckToml {
        format: DECK_FORMAT,
        deck_id: id.clone(),
        kinkseg: format!(
            "{} (git {})",
            env!("CARGO_PKG_VERSION"),
            env!("KINKSEG_GIT_HASH")
        ),
        scene: scene.file.name.clone(),
        start: a.start.clone(),
        grains: p.len(),
        sigma_m: scene.scales.sigma_m,
        tau_s: scene.scales.tau_s(),
        t0_tau: t0,
        dt_tau: clock.dt,
        steps_per_period: clock.steps_per_period,
        sample_every_steps: clock.sample_every,
        strobe_first_step: clock.strobe_first_step,
        strobe_first_index: clock.strobe_first_index,
        strobe_every_steps: clock.strobe_every,
        run_steps: clock.run_steps,
        restitution: e,
        restitution_at_m_s: if matches!(
            scene.material.restitution,
            kinkseg_sim::dem::Restitution::Constant(_)
        ) {
            0.0
        } else {
            scene.scales.velocity_to_si(v_at)
        },
        bins_x,
        bins_y,
    };
    // The deck's own preparation (lattice): settling up to its limit, the f/2 state, T.
    let prep_steps = plan.as_ref().map_or(0.0, |l| {
        lattice_plan_settle_steps() + (l.f2_steps + l.steps_per_period) as f64
    });
    let particle_steps = p.len() as f64 * (clock.run_steps as f64 + prep_steps);
    // What the run writes (text): series and height field every sample, every grain a strobe.
    let samples = clock.run_steps / clock.sample_every + 1;
    let strobes = clock.run_steps / clock.strobe_every + 1;
    let output_gb = (samples as f64 * (bins_x * bins_y) as f64 * 50.0
        + strobes as f64 * p.len() as f64 * 230.0)
        / 1e9;
    // Core-hours on several ranks, at the 2-rank efficiency measured here.
    let core_hours =
        particle_steps / (LAMMPS_PARTICLE_STEPS_PER_CORE_S * LAMMPS_TWO_RANK_EFFICIENCY) / 3600.0;
    let readme = crate::io::lammps::deck::readme(&scene, &numbers, core_hours, a.ranks, output_gb);
    let sbatch = crate::io::lammps::deck::sbatch(&scene, core_hours, a.ranks);
    let mut od = OutputDir::claim(&a.out, COMMAND, Existing::RefuseUnlessForced, a.force)?;
    od.files(DECK_FILES)?;
    let texts: [(&str, String); 6] = [
        ("data.lmp", data),
        ("in.kinkseg", script),
        ("deck.toml", toml::to_string(&numbers)?),
        ("scene.toml", super::simulate::resolved_text(&scene)),
        ("README.md", readme),
        ("run.sbatch", sbatch),
    ];
    for (name, text) in &texts {
        write_atomic(&a.out.join(name), |w| Ok(w.write_all(text.as_bytes())?))?;
    }
    println!(
        "export: deck {id} of {} grains in {} ({} in {:.1} s{kink_note}); {} steps of dt = {:.4e} τ ({} a period), e = {e} for every contact",
        p.len(),
        a.out.display(),
        if lattice { "packed" } else { "prepared" },
        started.elapsed().as_secs_f64(),
        clock.run_steps,
        clock.dt,
        clock.steps_per_period
    );
    println!(
        "run it: cd {} && lmp -in in.kinkseg   (about {core_hours:.2} core-hours on several ranks: {LAMMPS_PARTICLE_STEPS_PER_CORE_S:.1e} particle-steps/s on one, {LAMMPS_TWO_RANK_EFFICIENCY} efficiency on two, measured here; {output_gb:.2} GB of outputs); then kinkseg import lammps {} --out SIMDIR",
        a.out.display(),
        a.out.display()
    );
    Ok(())
}

/// The settling's longest run in steps (kinkseg's and the lattice deck's: 100 τ at 0.001 τ).
fn lattice_plan_settle_steps() -> f64 {
    crate::io::lammps::lattice::SETTLE_MAX_TAU / (kinkseg_sim::scene::prepare::SETTLE.t_c / 20.0)
}

/// The scene a deck was written from (its scene.toml), for the import.
pub fn deck_scene(dir: &std::path::Path) -> anyhow::Result<Scene> {
    let path = dir.join("scene.toml");
    let text = crate::io::scenes::read_scene_toml(&path)?;
    Ok(kinkseg_sim::scene::SceneFile::from_toml(&text)
        .with_context(|| format!("in {}", path.display()))?
        .resolve()?)
}
