//! The preparation done by the deck itself, for scenes too large to prepare here
//! (`export lammps --start lattice`): data.lmp holds kinkseg's packed lattice at rest (its
//! step 1, the same grains as `simulate` packs), and LAMMPS runs the rest of kinkseg's
//! preparation (sim/src/scene/prepare.rs):
//!
//! 2. **settling** on the plate at rest at z(0) with kinkseg's settling material (t_c = 0.02 τ,
//!    e = 0.3, μ = 0.5), until the kinetic energy is below 10⁻⁴ mgσ a grain (`fix halt`) or
//!    100 τ have passed;
//! 3. **the f/2 state**: every grain given the plate's velocity v(0), then driven from t = 0
//!    with the scene's contact law to the composition instant t0 (kinkseg's
//!    `composition_instant`, on the deck's step);
//! 4. **the kink**: the state at t0 stored (`fix store/state`), one period T run, then the
//!    grains that were right of x_k at t0 put back into their t0 state, moved with the plate
//!    (height and vertical velocity relative to it kept), and those of them that overlap a
//!    grain of the t0 + T set deleted (`delete_atoms overlap`).
//!
//! Departures from kinkseg's preparation, stated in the deck's README: the composition is the
//! plain one (kinkseg also paints over kinks that the f/2 state formed by itself, and checks
//! that exactly one kink is seen); a grain is either in its t0 or its t0 + T state (kinkseg
//! composes two sets of grains, so that one near the seam can appear in both or neither);
//! LAMMPS's random numbers are not used anywhere, so the deck is deterministic for a given
//! rank count.

use std::fmt::Write as _;

use kinkseg_sim::dem::CoeffTable;
use kinkseg_sim::scene::Scene;
use kinkseg_sim::scene::prepare::{SETTLE, SETTLED_KE, composition_instant};

use super::coeffs::Granular;
use super::script::{DeckError, PLATE_REGION, pair_coeffs, physics, walls_text};

/// The longest settling (τ), as kinkseg's.
pub const SETTLE_MAX_TAU: f64 = 100.0;

/// The deck's preparation plan: its stages' steps and the instants in kinkseg's time (τ).
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice {
    /// The settling material's step (τ): t_c/20, as kinkseg's.
    pub settle_dt: f64,
    /// The plate's height and velocity at t = 0 (σ, √(gσ)).
    pub plate0: (f64, f64),
    /// Steps of the f/2 stage (at the production step): t = 0 to the composition instant.
    pub f2_steps: u64,
    /// Steps a period T.
    pub steps_per_period: u64,
    /// Where the kink is seeded (σ), if it is.
    pub kink_x: Option<f64>,
    /// The plate's height and velocity at t0 and at t0 + T (σ, √(gσ)).
    pub plate_at_compose: [(f64, f64); 2],
    /// kinkseg's time at the start of production (τ): t0 + T with a kink, else t0.
    pub t_production: f64,
}

impl Lattice {
    /// The plan for `scene` on a production step `dt` that divides T into `steps_per_period`.
    pub fn plan(scene: &Scene, dt: f64, steps_per_period: u64) -> Self {
        let period = scene.period();
        let two_t = 2.0 * period;
        let f2_end = (scene.file.kink.f2_cycles * period / two_t).ceil().max(1.0) * two_t;
        let t0 = if scene.kink_x.is_some() {
            composition_instant(scene, f2_end)
        } else {
            f2_end
        };
        let f2_steps = (t0 / dt).round() as u64;
        let t0 = f2_steps as f64 * dt;
        let plate = |t: f64| {
            let ts = scene.scales.time_to_si(t);
            (
                scene.scales.length_to_red(scene.drive.z(ts)),
                scene.scales.velocity_to_red(scene.drive.v(ts)),
            )
        };
        let t_production = if scene.kink_x.is_some() {
            t0 + steps_per_period as f64 * dt
        } else {
            t0
        };
        Self {
            settle_dt: SETTLE.t_c / 20.0,
            plate0: plate(0.0),
            f2_steps,
            steps_per_period,
            kink_x: scene.kink_x,
            plate_at_compose: [plate(t0), plate(t0 + period)],
            t_production,
        }
    }
}

/// The deck's preparation stages (after the integrator and gravity are defined); ends with
/// the production contact law, drive and walls in place.
pub fn stages(scene: &Scene, l: &Lattice, dt: f64) -> Result<String, DeckError> {
    let settle = CoeffTable::uniform(&scene.species, &SETTLE);
    let e = SETTLE.restitution.stiffness_e();
    let n = settle.n_species;
    let mut pairs = Vec::new();
    for a in 0..n {
        for b in a..n {
            pairs.push((a, b, Granular::from_coeffs(&settle.pair[a * n + b], e)));
        }
    }
    let walls: Vec<Granular> = settle
        .wall
        .iter()
        .map(|c| Granular::from_coeffs(c, e))
        .collect();
    let lx = scene.lx;
    let mut s = String::from(
        "# --- Preparation by the deck (README.md): settling, the f/2 state, the kink ---\n\
         # 2. Settling on the plate at rest at z(0), kinkseg's settling material.\n",
    );
    s.push_str(&pair_coeffs(&pairs));
    let _ = write!(
        s,
        "timestep        {sdt:e}\n\
         variable        zp equal {z0:e}\n",
        sdt = l.settle_dt,
        z0 = l.plate0.0
    );
    s.push_str(PLATE_REGION);
    s.push_str(&walls_text(&walls, lx, "settle_"));
    let _ = write!(
        s,
        "compute         settle_ke_t all ke\n\
         compute         settle_ke_r all erotate/sphere\n\
         variable        ke_per_grain equal (c_settle_ke_t+c_settle_ke_r)/atoms\n\
         fix             settled all halt 200 v_ke_per_grain < {ke:e} error continue\n\
         thermo          1000\n\
         thermo_style    custom step atoms v_ke_per_grain\n\
         run             {steps}\n\
         unfix           settled\n",
        ke = SETTLED_KE,
        steps = (SETTLE_MAX_TAU / l.settle_dt).round() as u64
    );
    for k in 1..=scene.species.len() {
        let _ = writeln!(
            s,
            "unfix           settle_sidewalls_{k}\nunfix           settle_plate_{k}"
        );
    }
    let _ = write!(
        s,
        "# 3. The f/2 state: every grain with the plate's velocity v(0), driven from t = 0 to t0.\n\
         velocity        all set 0.0 0.0 {v0:e} units box\n\
         reset_timestep  0\n",
        v0 = l.plate0.1
    );
    s.push_str(&physics(scene, dt, 0.0)?);
    s.push_str(&walls_text(&super::coeffs::table(scene).1, lx, ""));
    let _ = writeln!(s, "run             {}", l.f2_steps);
    if let Some(xk) = l.kink_x {
        let [(zr, vr), (zl, vl)] = l.plate_at_compose;
        let _ = write!(
            s,
            "# 4. The kink at x = {xk:e}: the state at t0 kept, T run, the grains right of x_k at t0\n\
             # put back into it (moved with the plate), those of them that overlap deleted.\n\
             fix             at_t0 all store/state 0 x y z vx vy vz omegax omegay omegaz xu yu zu\n\
             variable        t0_x atom f_at_t0[1]\n\
             run             {nt}\n\
             variable        right_of_kink atom v_t0_x>{xk:e}\n\
             group           right variable right_of_kink\n\
             group           left subtract all right\n\
             variable        t0_xu atom f_at_t0[10]\n\
             variable        t0_yu atom f_at_t0[11]\n\
             variable        t0_z atom f_at_t0[12]+{dz:e}\n\
             variable        t0_vx atom f_at_t0[4]\n\
             variable        t0_vy atom f_at_t0[5]\n\
             variable        t0_vz atom f_at_t0[6]+{dv:e}\n\
             variable        t0_wx atom f_at_t0[7]\n\
             variable        t0_wy atom f_at_t0[8]\n\
             variable        t0_wz atom f_at_t0[9]\n\
             set             group right image 0 0 0\n\
             set             group right x v_t0_xu y v_t0_yu z v_t0_z vx v_t0_vx vy v_t0_vy vz v_t0_vz\n\
             set             group right omega v_t0_wx v_t0_wy v_t0_wz\n\
             unfix           at_t0\n\
             delete_atoms    overlap 1.0 right left\n\
             reset_atom_ids\n",
            nt = l.steps_per_period,
            dz = zl - zr,
            dv = vl - vr
        );
    }
    Ok(s)
}
