//! A deck: the numbers that tie a LAMMPS run to kinkseg's clock (`deck.toml`), and the texts
//! of `in.kinkseg`, `README.md` and `run.sbatch`.
//!
//! The clock: LAMMPS step 0 is kinkseg's time t0 (the end of the preparation, in τ), and its
//! step dt_L = T/N_T is the scene's dt shortened until the period T is a whole number N_T of
//! steps, itself a multiple of the series' samples per period. So the series' samples fall
//! on steps k·N_S (N_S = N_T/samples), and the strobes of phase φ on the steps S_1 + j·N_E (the
//! first step at or after each strobe instant, as in kinkseg's runner; N_E = N_T × strobe
//! periods). The height field (the mean z of the grains in 1 σ × 2 σ columns, the bins of
//! kinkseg's own kink detector) is written at every sample, so that an import finds the
//! kinks by the same code on the same bins.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

use kinkseg_sim::run::{first_strobe, strobe_time};
use kinkseg_sim::scene::Scene;

use super::coeffs::{deck_restitution, table};
pub use super::script::{DeckError, MAX_TABLE_KNOTS, dphi_variables, physics};
use super::script::{PLATE_REGION, max2, walls_text};

/// The version of deck.toml's layout.
pub const DECK_FORMAT: u32 = 1;

/// The files LAMMPS writes in the deck's folder, read by an import.
pub const LAMMPS_OUTPUTS: [&str; 4] = ["log.lammps", "series.txt", "height.txt", "strobe.dump"];

/// `deck.toml`: what an import needs to put the run back on kinkseg's clock and in SI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeckToml {
    /// [`DECK_FORMAT`].
    pub format: u32,
    /// A checksum of data.lmp and in.kinkseg, which the run's series.txt and height.txt carry
    /// in their title, so that an import refuses the outputs of another deck.
    pub deck_id: String,
    /// The kinkseg that wrote it, and its git hash.
    pub kinkseg: String,
    /// The scene's name.
    pub scene: String,
    /// `prepared`: kinkseg prepared the grains (data.lmp holds them).
    pub start: String,
    /// Grains.
    pub grains: usize,
    /// σ (m) and τ (s): the deck's length and time units.
    pub sigma_m: f64,
    /// τ = √(σ/g) (s).
    pub tau_s: f64,
    /// kinkseg's time at LAMMPS step 0 (τ).
    pub t0_tau: f64,
    /// LAMMPS's step dt_L (τ).
    pub dt_tau: f64,
    /// N_T: steps a period T.
    pub steps_per_period: u64,
    /// N_S: steps between samples of the series and the height field.
    pub sample_every_steps: u64,
    /// S_1: the step of the first strobe.
    pub strobe_first_step: u64,
    /// The index m of the first strobe (kinkseg's strobe instants are (m + φ/2π) T).
    pub strobe_first_index: u64,
    /// N_E: steps between strobes.
    pub strobe_every_steps: u64,
    /// Steps the run takes.
    pub run_steps: u64,
    /// The constant e every contact uses.
    pub restitution: f64,
    /// The speed e was taken at (m/s): V_max for the paper's e(v), 0 for a constant e.
    pub restitution_at_m_s: f64,
    /// Columns of the height field along x and y.
    pub bins_x: usize,
    /// Columns along y.
    pub bins_y: usize,
}

/// The clock of a deck for `scene` starting at kinkseg time `t0` (τ), for `cycles` periods.
pub fn clock(scene: &Scene, t0: f64, cycles: f64) -> DeckClock {
    let period = scene.period();
    let spp = u64::from(scene.file.output.series_per_period.max(1));
    let per_sample = (period / (scene.dt * spp as f64) - 1e-9).ceil().max(1.0) as u64;
    let steps_per_period = per_sample * spp;
    let dt = period / steps_per_period as f64;
    let every = u64::from(scene.file.output.strobe_every_periods.max(1));
    // kinkseg's runner's strobe clock, so that both engines strobe at the same instants.
    let m = first_strobe(scene, t0);
    let first = ((strobe_time(scene, m) - t0) / dt - 1e-9).ceil().max(0.0) as u64;
    DeckClock {
        dt,
        steps_per_period,
        sample_every: per_sample,
        strobe_first_step: first,
        strobe_first_index: m,
        strobe_every: every * steps_per_period,
        run_steps: (cycles * steps_per_period as f64).round().max(1.0) as u64,
    }
}

/// The step counts of [`clock`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckClock {
    /// dt_L (τ).
    pub dt: f64,
    /// N_T.
    pub steps_per_period: u64,
    /// N_S.
    pub sample_every: u64,
    /// S_1.
    pub strobe_first_step: u64,
    /// m of the first strobe.
    pub strobe_first_index: u64,
    /// N_E.
    pub strobe_every: u64,
    /// Steps in all.
    pub run_steps: u64,
}

/// The input script (`in.kinkseg`) of a run from kinkseg time `t0` (τ), to be run in the
/// deck's folder. `id` is the deck's id (empty while it is being computed).
pub fn input_script(
    scene: &Scene,
    c: &DeckClock,
    t0: f64,
    id: &str,
    lattice: Option<&super::lattice::Lattice>,
) -> Result<String, DeckError> {
    let sc = &scene.scales;
    let (_, walls) = table(scene);
    let (e, v_at) = deck_restitution(scene);
    let (lx, ly) = (scene.lx, scene.ly);
    let (nx, ny) = bins(scene);
    let mut s = String::new();
    let _ = write!(
        s,
        "# kinkseg deck of scene `{name}`{id_part}: written by kinkseg {ver} (git {git}).\n\
         # Run it in this folder: `lmp -in in.kinkseg`, or `mpirun -np N lmp -in in.kinkseg`,\n\
         # or `sbatch run.sbatch`; then `kinkseg import lammps THIS_FOLDER --out SIMDIR`.\n\
         # Reduced units (units lj): σ = {sigma:e} m, the small grain's mass, g = 1, τ = {tau:e} s.\n\
         # Every departure from kinkseg's model is in README.md; e = {e} for every contact{e_note}.\n\
         units           lj\n\
         atom_style      sphere\n\
         dimension       3\n\
         boundary        f p m\n\
         newton          off\n\
         comm_modify     vel yes\n\
         read_data       data.lmp\n\
         neighbor        {skin:e} bin\n\
         neigh_modify    delay 0 every 1 check yes\n\
         pair_style      granular\n",
        name = scene.file.name,
        id_part = if id.is_empty() {
            String::new()
        } else {
            format!(" (deck {id})")
        },
        ver = env!("CARGO_PKG_VERSION"),
        git = env!("KINKSEG_GIT_HASH"),
        sigma = sc.sigma_m,
        tau = sc.tau_s(),
        e_note = if v_at > 0.0
            && matches!(
                scene.material.restitution,
                kinkseg_sim::dem::Restitution::VelocityDependent { .. }
            ) {
            format!(
                " (the scene's e(v) at V_max = {:.4} m/s)",
                sc.velocity_to_si(v_at)
            )
        } else {
            String::new()
        },
        skin = scene.file.contact.neighbor_skin,
    );
    s.push_str(
        "fix             integrate all nve/sphere\n\
         fix             gravity all gravity 1.0 vector 0 0 -1\n",
    );
    match lattice {
        None => {
            s.push_str(&physics(scene, c.dt, t0)?);
            s.push_str(PLATE_REGION);
            s.push_str(&walls_text(&walls, lx, ""));
        }
        Some(l) => {
            s.push_str(&super::lattice::stages(scene, l, c.dt)?);
            let _ = write!(
                s,
                "# Production: kinkseg's time t0 = {t0:e} τ at step 0.\n\
                 reset_timestep  0\n\
                 variable        t equal {t0:e}+step*dt\n"
            );
        }
    }
    let sigma_small = 1.0;
    let _ = write!(
        s,
        "# Outputs: the series (series.txt), the height field in the kink detector's columns\n\
         # (height.txt), every grain at the strobe phase (strobe.dump).\n\
         compute         ke_translation all ke\n\
         compute         ke_rotation all erotate/sphere\n\
         compute         pairs all pair/local dist\n\
         compute         closest all reduce min c_pairs\n\
         compute         radius all property/atom radius\n\
         variable        wall_overlap atom {wall_overlap}\n\
         compute         wall_overlap all reduce max v_wall_overlap\n\
         variable        com_z equal xcm(all,z)\n\
         variable        kinetic equal c_ke_translation+c_ke_rotation\n\
         variable        overlap equal {overlap}\n\
         fix             series all ave/time {ns} 1 {ns} v_t v_zp v_com_z v_kinetic v_overlap file series.txt format \" %.17g\" title1 \"# kinkseg deck {id}\"\n\
         compute         columns all chunk/atom bin/2d x 0.0 {dx:e} y 0.0 {dy:e} units box bound x 0.0 {lx:e} bound y 0.0 {ly:e}\n\
         variable        height atom z\n\
         fix             height all ave/chunk {ns} 1 {ns} columns v_height file height.txt format \" %.17g\" title1 \"# kinkseg deck {id}\"\n\
         variable        strobe_step equal stride({s1},{last},{ne})\n\
         dump            strobe all custom {ne} strobe.dump id type radius x y z vx vy vz ix iy iz\n\
         dump_modify     strobe sort id every v_strobe_step format float %.17g\n\
         thermo          {nt}\n\
         thermo_style    custom step v_t v_zp v_com_z v_kinetic v_overlap atoms\n\
         thermo_modify   norm no lost error\n\
         run             {steps}\n",
        wall_overlap = max2(
            &max2("c_radius-(z-v_zp)", "c_radius-x"),
            &format!("c_radius-({lx:e}-x)")
        ),
        overlap = max2(
            &max2(&format!("{sigma_small}-c_closest"), "c_wall_overlap"),
            "0"
        ),
        ns = c.sample_every,
        dx = lx / nx as f64,
        dy = ly / ny as f64,
        s1 = c.strobe_first_step,
        last = c.run_steps + 2 * c.strobe_every,
        ne = c.strobe_every,
        nt = c.steps_per_period,
        steps = c.run_steps,
    );
    Ok(s)
}

/// The height field's columns (kinkseg's kink detector's bins: about 1 σ along x, 2 σ along y).
pub fn bins(scene: &Scene) -> (usize, usize) {
    let acc = kinkseg_sim::observe::kinks::F2Accumulator::new(
        scene.lx,
        scene.ly,
        1.0,
        2.0,
        1.0 / scene.period(),
    );
    (acc.nx, acc.ny)
}

/// The deck's id: the CRC-32 of its data file and script, in hex.
pub fn deck_id(data: &str, script: &str) -> String {
    let mut bytes = Vec::with_capacity(data.len() + script.len());
    bytes.extend_from_slice(data.as_bytes());
    bytes.extend_from_slice(script.as_bytes());
    format!("{:08x}", crate::io::simdir::crc32(&bytes))
}

/// The deck's `README.md`: what it is, how to run it, and every departure from kinkseg's
/// model (docs/lammps.md has the measured consequences).
pub fn readme(
    scene: &Scene,
    d: &DeckToml,
    core_hours: f64,
    ranks: usize,
    output_gb: f64,
) -> String {
    let sc = &scene.scales;
    let e_line = match scene.material.restitution {
        kinkseg_sim::dem::Restitution::Constant(e) => format!(
            "- **Restitution**: the scene's constant e = {e}: the same law as kinkseg's (no departure)."
        ),
        kinkseg_sim::dem::Restitution::VelocityDependent { eps, .. } => format!(
            "- **Restitution**: kinkseg sets each contact's damping from its own impact speed (the paper's \
             e(v) = 1 − (1 − ε)(v/√(gσ))^(3/4) below √(gσ), ε = {eps} above). LAMMPS has no such model: \
             every contact here has e = {} (the rule's value at the plate's peak speed V_max = {:.4} m/s). \
             Slow contacts are therefore more dissipative here than in kinkseg. To compare the engines on \
             this deck's own law, run kinkseg with `restitution_model = \"constant\"` and \
             `restitution = {}`.",
            d.restitution, d.restitution_at_m_s, d.restitution
        ),
    };
    let minutes = (core_hours * 60.0).max(0.01);
    format!(
        "# LAMMPS deck of the kinkseg scene `{name}`\n\n\
         Written by `kinkseg export lammps` (kinkseg {kinkseg}); deck id `{id}`. {grains} grains, \
         {prepared}, then {cycles} T of production here: {steps} \
         steps of dt = {dt:.6e} τ ({nt} a period T = {period:.6e} s).\n\n\
         ## Run it\n\n\
         In this folder (LAMMPS with the GRANULAR package; Debian's `lammps` has it):\n\n\
         ```\n\
         lmp -in in.kinkseg                          # one core\n\
         mpirun -np {ranks} lmp -in in.kinkseg             # {ranks} MPI ranks (as root: add --allow-run-as-root)\n\
         sbatch run.sbatch                           # a Slurm job of {ranks} ranks (edit --ntasks, --time)\n\
         kinkseg import lammps . --out SIMDIR        # then analyze, render, track, compare as usual\n\
         ```\n\n\
         Estimated cost: {core_hours:.3} core-hours ({minutes:.1} min of one core's time{prep}) \
         on several ranks, from the exported `paper-fig2` deck measured on a 2-core AMD EPYC \
         machine: 8.0 × 10⁶ particle-steps/s on one rank, 1.62× that on two (an efficiency of \
         0.81, assumed for more ranks; docs/lammps.md). An estimate: a cluster's cores and \
         network differ. \
         The outputs take about {output_gb:.2} GB (text).\n\n\
         The run writes `log.lammps`, `series.txt` (t, plate z, centre-of-mass z, kinetic energy, \
         largest overlap; {spp} a period), `height.txt` (the mean height in {bx} × {by} columns of \
         the box, at the same instants: kinkseg's kink detector reads them) and `strobe.dump` \
         (every grain at the strobe phase {phase} rad, every {every} T). An import refuses outputs \
         whose title is not this deck's id.\n\n\
         ## Units\n\n\
         `units lj` with σ = {sigma:e} m (the small grain's diameter), the small grain's mass \
         and g = 1: τ = √(σ/g) = {tau:e} s, velocities in √(gσ) = {vel:e} m/s. Step 0 of the production run \
         is kinkseg's t = {t0:.9} τ (the plate's phase continues from the preparation).\n\n\
         ## Departures from kinkseg's model\n\n\
         {e_line}\n\
         - **Friction cap**: LAMMPS caps the tangential force at μ|F_n| (F_n with its damping, also \
         in tension); kinkseg at μ max(F_n, 0) (no friction while the contact pulls).\n\
         - **The plate's velocity**: LAMMPS moves the plate region by z(t) and takes its velocity \
         from the displacement over a step; kinkseg uses the exact dz/dt. The sidewalls are static \
         in both.\n\
         - **Contact history**: a data file carries no tangential springs, so every contact \
         present at step 0 starts with a relaxed spring (kinkseg's carry theirs on).\n\
         - **Time step**: dt = {dt:.6e} τ, kinkseg's {kdt:.6e} τ shortened to a whole number of \
         steps a period.\n\
         - **Largest overlap** in series.txt: grain pairs from the closest pair of centres as σ − d \
         (exact between small grains; a pair with a large grain counts as if both were small) and \
         the walls from each grain's distance to them.\n\
         - **Walls per species**: one `wall/gran` and one `wall/gran/region` fix per species, so \
         that each species meets the walls with its own k_n (m_eff = its mass), as in kinkseg.\n{lattice_part}",
        lattice_part = if d.start == "lattice" {
            "\n## Preparation by the deck\n\n\
             kinkseg's steps 2–4 (sim/src/scene/prepare.rs), run by LAMMPS: settling with kinkseg's \
             settling material (t_c = 0.02 τ, e = 0.3) until the kinetic energy is under 10⁻⁴ mgσ a \
             grain (`fix halt`, at most 100 τ); every grain given the plate's v(0); the f/2 periods to \
             kinkseg's composition instant t0; the state at t0 kept, one period T run, the grains that \
             were right of the kink's x at t0 put back into their t0 state (moved with the plate), and \
             those of them overlapping a grain of the other set deleted. Departures: the composition is \
             the plain one (kinkseg also paints over kinks that the f/2 state formed by itself, and \
             stops unless exactly one kink is seen: check `kinks.csv` after the import); a grain is in \
             its t0 or its t0 + T state, never both or neither; the number of grains after the seam is \
             the dump's.\n"
        } else {
            ""
        },
        prepared = if d.start == "lattice" {
            format!(
                "packed by kinkseg (its lattice at rest) and prepared by this deck: settling, {} T of \
                 driving into the f/2 state, the kink seeded (see \"Preparation by the deck\" below)",
                scene.file.kink.f2_cycles
            )
        } else {
            format!(
                "prepared by kinkseg (deposition, settling, {} T of driving into the f/2 state, kink \
                 seeded: the same preparation as `kinkseg simulate`)",
                scene.file.kink.f2_cycles
            )
        },
        prep = if d.start == "lattice" {
            ", with the deck's own preparation at its longest settling"
        } else {
            ""
        },
        name = scene.file.name,
        kinkseg = d.kinkseg,
        id = d.deck_id,
        grains = d.grains,
        cycles = scene.file.cycles,
        steps = d.run_steps,
        dt = d.dt_tau,
        nt = d.steps_per_period,
        period = 1.0 / scene.drive.frequency_hz,
        spp = scene.file.output.series_per_period,
        bx = d.bins_x,
        by = d.bins_y,
        phase = scene.file.output.strobe_phase_rad,
        every = scene.file.output.strobe_every_periods,
        sigma = sc.sigma_m,
        tau = sc.tau_s(),
        vel = sc.velocity_m_s(),
        t0 = d.t0_tau,
        kdt = scene.dt,
    )
}

/// The deck's `run.sbatch`: one job of `ntasks` MPI ranks started by `mpirun` (Open MPI takes
/// the ranks from the allocation; `srun` would need Slurm's PMI, which not every site has),
/// its time limit twice the estimate on that many ranks at perfect scaling (at least 10
/// minutes).
pub fn sbatch(scene: &Scene, core_hours: f64, ntasks: usize) -> String {
    let limit_min = ((core_hours * 60.0 / ntasks as f64) * 2.0).ceil().max(10.0) as u64;
    format!(
        "#!/bin/bash\n\
         # kinkseg deck of scene `{name}`: `sbatch run.sbatch` in this folder.\n\
         #SBATCH --job-name=kinkseg-{name}\n\
         #SBATCH --ntasks={ntasks}\n\
         #SBATCH --time={h:02}:{m:02}:00\n\
         #SBATCH --output=slurm-%j.out\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-.}}\"\n\
         mpirun -np \"${{SLURM_NTASKS:-{ntasks}}}\" lmp -in in.kinkseg -nocite\n",
        name = scene.file.name,
        h = limit_min / 60,
        m = limit_min % 60,
    )
}
