//! The world: grains, coefficients, container, neighbour list, clock, and [`World::step`], the
//! time step as a list of timed stages. Reduced units (σ, m, τ); the plate's SI drive is
//! converted here, once per step, with [`Scales`].

use std::time::Instant;

use nalgebra::Vector3;

use super::DemError;
use super::forces::{
    CoeffTable, ForceEnv, ForceScheme, GrainOut, MaxOverlap, PartnerSlots, gather_full,
    max_overlap, pair_pass_half,
};
use super::gather::{Closing, HalfOut, gather_half};
use super::integrate::{self, NonFiniteAt, kick_drift};
use super::neighbor::{ContactHistory, Moved, NeighborList, exceeds_skin, rebuild};
use super::state::{Body, Particles, Species, SpeciesTable};
use super::walls::WallsNow;
use crate::drive::PlateDrive;
use crate::units::Scales;

mod team;

pub use team::Width;

/// The bottom of the container.
#[derive(Debug, Clone, PartialEq)]
pub enum Plate {
    /// No plate (free collisions).
    None,
    /// A plate at rest at height z (σ).
    Static {
        /// Height (σ).
        z: f64,
    },
    /// A plate moving with a drive: z_p(t) = z(t τ)/σ, v_p(t) = v(t τ)/√(gσ), exact.
    Driven {
        /// The drive (SI).
        drive: PlateDrive,
        /// The unit conversion.
        scales: Scales,
    },
}

impl Plate {
    /// Height (σ) and velocity (√(gσ)) at reduced time `t`, or `None` without a plate.
    pub fn at(&self, t: f64) -> Option<(f64, f64)> {
        match self {
            Plate::None => None,
            Plate::Static { z } => Some((*z, 0.0)),
            Plate::Driven { drive, scales } => {
                let ts = scales.time_to_si(t);
                Some((
                    scales.length_to_red(drive.z(ts)),
                    scales.velocity_to_red(drive.v(ts)),
                ))
            }
        }
    }
}

/// Settings of a world (reduced units). [`WorldConfig::DEFAULT`] holds the defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldConfig {
    /// Time step (τ).
    pub dt: f64,
    /// Gravity along −z (g): 1, or 0 for free collisions.
    pub gravity: f64,
    /// Neighbour skin (σ).
    pub skin: f64,
    /// Largest overlap allowed (σ) before the run stops.
    pub overlap_limit: f64,
    /// Accept dt > t_c/10 (otherwise refused).
    pub force_dt: bool,
    /// Pair-force scheme.
    pub scheme: ForceScheme,
    /// Period in y (σ).
    pub ly: f64,
    /// Lx (σ) with sidewalls at x = 0 and Lx, or `None`.
    pub sidewalls: Option<f64>,
}

impl WorldConfig {
    /// Defaults: dt = t_c/50 for the design's t_c = 0.005 τ, g = 1, skin 0.1 σ, overlap limit
    /// 5 % σ, half-list scheme, Ly = 10 σ, no sidewalls.
    pub const DEFAULT: WorldConfig = WorldConfig {
        dt: 1e-4,
        gravity: 1.0,
        skin: 0.1,
        overlap_limit: 0.05,
        force_dt: false,
        scheme: ForceScheme::HalfList,
        ly: 10.0,
        sidewalls: None,
    };

    /// What the force stages read at an instant whose plate is at `plate_now`: the one place
    /// a [`ForceEnv`] is built (the serial step, the parallel region, the energy).
    pub(crate) fn env<'a>(
        &self,
        coeffs: &'a CoeffTable,
        table: &'a SpeciesTable,
        plate_now: Option<(f64, f64)>,
    ) -> ForceEnv<'a> {
        ForceEnv {
            coeffs,
            ly: self.ly,
            dt: self.dt,
            gravity: self.gravity,
            walls: WallsNow {
                plate: plate_now,
                sidewalls: self.sidewalls,
            },
            table,
        }
    }
}

/// Stage "plate": the clock one step on and the plate's height and exact velocity there. The
/// serial step and the parallel region both advance the clock through this.
#[inline]
pub(crate) fn plate_stage(plate: &Plate, time: f64, dt: f64) -> (f64, Option<(f64, f64)>) {
    let time = time + dt;
    (time, plate.at(time))
}

/// Stage "guards": the first non-finite value (naming step, grain, field) or an overlap past
/// the limit stops the run. The serial step and the parallel region both stop through this.
pub(crate) fn guards(
    step: u64,
    bad: Option<NonFiniteAt>,
    overlap: MaxOverlap,
    limit: f64,
) -> Result<(), DemError> {
    if let Some(b) = bad {
        return Err(DemError::NonFinite {
            step,
            particle: b.particle,
            field: b.field,
            value: b.value,
        });
    }
    if overlap.overlap > limit {
        return Err(DemError::Overlap {
            step,
            particle: overlap.i,
            other: overlap.j,
            overlap: overlap.overlap,
            limit,
        });
    }
    Ok(())
}

/// Wall-clock seconds spent in each stage of a step since the last reset, by name. The serial
/// step fills every stage, as an estimate: it times one step in `TIMED_EVERY` and scales it
/// (the rebuilds are timed in full), so a stretch of fewer than 16 steps is estimated from its
/// first. A parallel region fills `plate`, `pairs` and `gather_walls` from every step (its
/// kick, drift and guards run inside those phases).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// First half-kick and drift.
    pub kick_drift: f64,
    /// The plate's position and velocity at the new time.
    pub plate: f64,
    /// The skin test and, when it calls for one, the neighbour-list rebuild.
    pub neighbours: f64,
    /// Pair forces over the half list.
    pub pairs: f64,
    /// Gathering the pair forces, wall contacts, second half-kick and the next drift.
    pub gather_walls: f64,
    /// The non-finite and overlap guards.
    pub guards: f64,
    /// Steps timed.
    pub steps: u64,
}

impl StageTimes {
    /// Each stage's name (as the stage tables print it) and seconds, in step order.
    pub fn named(&self) -> [(&'static str, f64); 6] {
        [
            ("kick+drift", self.kick_drift),
            ("plate", self.plate),
            ("neighbours", self.neighbours),
            ("pair forces", self.pairs),
            ("gather+walls+kick+drift", self.gather_walls),
            ("guards", self.guards),
        ]
    }

    /// Total seconds.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|(_, s)| s).sum()
    }
}

/// The serial step reads the clock on one step in `TIMED_EVERY` (and around every rebuild,
/// which is rare and long), and scales the sampled stages by it: read at each of a step's nine
/// stage boundaries, the clock (the vDSO's, whose reads also drain the pipeline) held 2.7 % of
/// the samples of a `bench-layer` run on one thread (`perf record`, 2026-12-25, 2-core EPYC VM).
const TIMED_EVERY: u64 = 16;

/// Laps of one step's stages, read only when the step is `sampled` (otherwise every lap is 0).
struct StageClock {
    sampled: bool,
    last: Option<Instant>,
}

impl StageClock {
    fn new(sampled: bool) -> Self {
        StageClock {
            sampled,
            last: sampled.then(Instant::now),
        }
    }

    /// Seconds since the last lap (or the start), 0 on a step not sampled.
    fn lap(&mut self) -> f64 {
        let Some(t) = self.last else { return 0.0 };
        let now = Instant::now();
        self.last = Some(now);
        (now - t).as_secs_f64()
    }

    /// The factor that turns this step's laps into an estimate over the steps not sampled.
    fn scale(&self) -> f64 {
        if self.sampled {
            TIMED_EVERY as f64
        } else {
            0.0
        }
    }
}

impl std::ops::AddAssign for StageTimes {
    fn add_assign(&mut self, o: Self) {
        self.kick_drift += o.kick_drift;
        self.plate += o.plate;
        self.neighbours += o.neighbours;
        self.pairs += o.pairs;
        self.gather_walls += o.gather_walls;
        self.guards += o.guards;
        self.steps += o.steps;
    }
}

/// A DEM world.
#[derive(Debug, Clone)]
pub struct World {
    /// The grains at the current step (x_n, v_n, ω_n, F_n): read with [`World::particles`],
    /// changed with [`World::particles_mut`] (which drops the look-ahead).
    particles: Particles,
    /// The species, indexed by `particles.species`.
    pub species: Vec<Species>,
    /// Contact coefficients.
    pub coeffs: CoeffTable,
    /// Settings.
    pub config: WorldConfig,
    /// The plate.
    pub plate: Plate,
    /// Verlet list and pair histories.
    pub neighbors: NeighborList,
    /// Radius, mass and inverses per species, from the grains (the hot loops read these).
    pub table: SpeciesTable,
    /// Per-grain wall histories [plate, left, right].
    pub wall_hist: Vec<[ContactHistory; 3]>,
    /// Which of a grain's wall histories are live: bit w for wall w of `wall_hist`.
    pub wall_active: Vec<u8>,
    /// Every grain's packed kinematics for the force kernels (derived: rewritten each step;
    /// with a look-ahead, already kicked and drifted to the next step).
    pub(crate) bodies: Vec<Body>,
    /// Each half-list entry's share for its partner, in transposed order (half-list scheme;
    /// derived: zero at each rebuild and rewritten by the pair stage before it is read).
    pub(crate) partner: PartnerSlots,
    /// Set when the last step's gather already did the next step's kick and drift into
    /// `bodies` (half-list scheme): the time step it used and how far the grains moved since
    /// the last build ([`Moved`]). Cleared by any change to the grains.
    lookahead: Option<Lookahead>,
    /// The parallel region's work shares per thread, learned from its threads' busy times
    /// (any shares give the same bits; they only change who computes what).
    balance: team::Balance,
    /// The width of the next parallel region (one thread or the pool), measured.
    width: team::Width,
    /// A one-thread pool for the steps outside regions while one thread is the width in use.
    solo: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// Time (τ).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Plate height and velocity now (σ, √(gσ)), if any.
    pub plate_now: Option<(f64, f64)>,
    /// Largest overlap of the last evaluation.
    pub overlap_now: MaxOverlap,
    /// Largest overlap since the start (σ).
    pub overlap_max: f64,
    /// Stage timings.
    pub timings: StageTimes,
}

/// The next step's kick and drift, done by the last gather ([`World::step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Lookahead {
    /// The time step it used (τ).
    dt: f64,
    /// How far the drifted positions are from the last build's.
    disp: Moved,
}

fn species_table(p: &Particles) -> Result<SpeciesTable, DemError> {
    SpeciesTable::of(p).map_err(|i| DemError::BadScene {
        name: "grains".to_string(),
        reason: format!(
            "grain {i} has a radius, mass or inertia unlike the earlier grains of its species {}",
            p.species[i]
        ),
    })
}

impl World {
    /// A world at time `t0` (τ): checks dt against t_c/10 and Ly against the cells, builds the
    /// neighbour list and evaluates the forces once (velocity Verlet's first half kick); refuses
    /// a start whose largest overlap is already past the limit ([`DemError::InitialOverlap`]).
    /// A non-finite start shows at the first step ([`DemError::NonFinite`]).
    pub fn new(
        particles: Particles,
        species: Vec<Species>,
        coeffs: CoeffTable,
        config: WorldConfig,
        plate: Plate,
    ) -> Result<Self, DemError> {
        Self::new_at(particles, species, coeffs, config, plate, 0.0)
    }

    /// As [`World::new`], with the clock starting at `t0` (τ).
    pub fn new_at(
        particles: Particles,
        species: Vec<Species>,
        coeffs: CoeffTable,
        config: WorldConfig,
        plate: Plate,
        t0: f64,
    ) -> Result<Self, DemError> {
        let t_c = coeffs.min_t_c;
        if !(config.dt > 0.0 && config.dt.is_finite()) {
            return Err(DemError::BadTimeStep { dt: config.dt });
        }
        if config.dt > t_c / 10.0 && !config.force_dt {
            return Err(DemError::TimeStepTooLarge { dt: config.dt, t_c });
        }
        let max_d = particles.radius.iter().fold(0.0f64, |m, &r| m.max(2.0 * r));
        let needed = 3.0 * (max_d + config.skin);
        if config.ly < needed {
            return Err(DemError::BoxTooNarrow {
                ly: config.ly,
                needed,
            });
        }
        let n = particles.len();
        let table = species_table(&particles)?;
        let mut w = World {
            particles,
            species,
            coeffs,
            neighbors: NeighborList::new(config.scheme.list_kind(), config.skin),
            config,
            plate_now: plate.at(t0),
            plate,
            table,
            wall_hist: vec![[ContactHistory::default(); 3]; n],
            wall_active: vec![0; n],
            bodies: Vec::new(),
            partner: PartnerSlots::default(),
            lookahead: None,
            balance: team::Balance::default(),
            width: team::Width::default(),
            solo: None,
            time: t0,
            steps: 0,
            overlap_now: MaxOverlap::default(),
            overlap_max: 0.0,
            timings: StageTimes::default(),
        };
        rebuild(&mut w.neighbors, &mut w.particles, w.config.ly);
        w.partner.reset(w.neighbors.len(), w.particles.len());
        // At the start the velocities are exact: the dashpots' prediction is the velocity.
        integrate::bodies_at_rest(&w.particles, &w.table, &mut w.bodies);
        let _ = w.forces(false, false, true);
        w.lookahead = None;
        w.timings = StageTimes::default();
        // A start already past the overlap limit would stop at the first step with the advice
        // for a too-coarse dt; it is the positions that are wrong, so say that instead.
        let o = w.overlap_now;
        if o.overlap > w.config.overlap_limit {
            return Err(DemError::InitialOverlap {
                particle: o.i,
                other: o.j,
                overlap: o.overlap,
                limit: w.config.overlap_limit,
            });
        }
        Ok(w)
    }

    fn env(&self) -> ForceEnv<'_> {
        self.config.env(&self.coeffs, &self.table, self.plate_now)
    }

    /// Re-derives the species table from the grains (after they were replaced wholesale, as a
    /// checkpoint restore does); the error names the first grain that disagrees with its
    /// species.
    pub fn refresh_table(&mut self) -> Result<(), DemError> {
        self.table = species_table(&self.particles)?;
        self.lookahead = None;
        Ok(())
    }

    /// The grains at the current step: positions, velocities, angular velocities, the forces
    /// and torques of the last evaluation.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The grains, to change: the next step then starts from them (the look-ahead the last
    /// step prepared is dropped).
    pub fn particles_mut(&mut self) -> &mut Particles {
        self.lookahead = None;
        &mut self.particles
    }

    /// The grains, taking the world apart.
    pub fn into_particles(self) -> Particles {
        self.particles
    }

    /// Stages 4 and 5: pair forces, then gather + walls + gravity (+ the closing half kick
    /// when `kick`; the half-list scheme then also does the next step's kick and drift and
    /// sets the look-ahead); returns their durations and the first non-finite value.
    fn forces(&mut self, timed: bool, kick: bool, copies: bool) -> (f64, f64, Option<NonFiniteAt>) {
        let mut clock = StageClock::new(timed);
        let env = self.config.env(&self.coeffs, &self.table, self.plate_now);
        let p = &mut self.particles;
        let dt = self.config.dt;
        let (m1, t1, m2, bad) = match self.config.scheme {
            ForceScheme::HalfList => {
                let m1 = pair_pass_half(
                    (&self.bodies, &p.species),
                    &mut self.neighbors,
                    &env,
                    (&self.partner, (&mut p.force, &mut p.torque)),
                );
                let t1 = clock.lap();
                let closing = if kick {
                    Closing::KickDrift {
                        dt,
                        pos_at_build: &self.neighbors.pos_at_build,
                        copies,
                    }
                } else {
                    Closing::Forces
                };
                let (m2, bad, disp) = gather_half(
                    &p.species,
                    &self.neighbors,
                    &env,
                    &self.partner,
                    HalfOut {
                        force: &mut p.force,
                        torque: &mut p.torque,
                        walls: &mut self.wall_hist,
                        wall_active: &mut self.wall_active,
                        pos: &mut p.pos,
                        vel: &mut p.vel,
                        omega: &mut p.omega,
                        bodies: &mut self.bodies,
                        closing,
                    },
                );
                self.lookahead = kick.then_some(Lookahead { dt, disp });
                (m1, t1, m2, bad)
            }
            ForceScheme::Gather => {
                let t1 = clock.lap();
                let mut force = std::mem::take(&mut p.force);
                let mut torque = std::mem::take(&mut p.torque);
                let m2 = gather_full(
                    (p, &self.bodies),
                    &mut self.neighbors,
                    &env,
                    GrainOut {
                        force: &mut force,
                        torque: &mut torque,
                        walls: &mut self.wall_hist,
                        wall_active: &mut self.wall_active,
                    },
                );
                (p.force, p.torque) = (force, torque);
                let bad = if kick {
                    integrate::kick(p, &self.table, dt)
                } else {
                    None
                };
                (MaxOverlap::default(), t1, m2, bad)
            }
        };
        let m = max_overlap(m1, m2);
        self.overlap_now = m;
        self.overlap_max = self.overlap_max.max(m.overlap);
        (t1, clock.lap(), bad)
    }

    /// One time step of dt. The stages, in order (each timed into [`World::timings`]):
    ///
    /// 1. **kick+drift**: v += (dt/2) F/m, ω += (dt/2) T/I, x += dt v; the displacements
    ///    since the last neighbour build ([`Moved`]). Skipped when the last step's stage 5
    ///    did it already (the look-ahead: always, for the half-list scheme, unless the grains
    ///    were changed in between through [`World::particles_mut`]).
    /// 2. **plate**: t += dt; the plate's height and exact velocity at the new time.
    /// 3. **neighbours**: rebuild the Verlet list if the grains may have closed in by more
    ///    than the skin ([`Moved::pair_bound`]; histories carried over).
    /// 4. **pair forces**: the pair kernel on every listed pair (half-list scheme; the gather
    ///    scheme does this in stage 5).
    /// 5. **gather+walls+kick+drift**: each grain's force and torque from its pairs, its wall
    ///    and plate contacts and gravity; then v += (dt/2) F/m, ω += (dt/2) T/I, and a check
    ///    that every value is finite; the half-list scheme then does the next step's stage 1
    ///    for the grain (same expressions, same bits).
    /// 6. **guards**: stop on a non-finite value (naming step, grain, field) or on an overlap
    ///    past the limit.
    pub fn step(&mut self) -> Result<(), DemError> {
        self.step_inner(true)
    }

    /// [`World::step`]; with `copies` false the half-list scheme leaves the grains' arrays
    /// (x, v, ω, F, T) at an earlier step (see [`Closing::KickDrift`]), for steps inside a
    /// stretch of [`World::run_steps`].
    fn step_inner(&mut self, copies: bool) -> Result<(), DemError> {
        let dt = self.config.dt;
        let mut clock = StageClock::new(self.steps % TIMED_EVERY == 0);
        let ahead = self.usable_lookahead();
        self.lookahead = None;
        let disp = match ahead {
            Some(l) => l.disp,
            None => kick_drift(
                &mut self.particles,
                &self.table,
                dt,
                &self.neighbors.pos_at_build,
                &mut self.bodies,
            ),
        };
        let kick_drift = clock.lap();
        self.steps += 1;
        (self.time, self.plate_now) = plate_stage(&self.plate, self.time, dt);
        let plate = clock.lap();
        let mut rebuilt = 0.0;
        if exceeds_skin(&self.neighbors, &disp) {
            let t = Instant::now();
            if ahead.is_some() {
                // The drifted positions are in the bodies only: the list is built from them.
                for (x, b) in self.particles.pos.iter_mut().zip(&self.bodies) {
                    *x = b.pos;
                }
            }
            rebuild(&mut self.neighbors, &mut self.particles, self.config.ly);
            self.partner
                .reset(self.neighbors.len(), self.particles.len());
            // The rebuild wrapped y into [0, Ly): the packed copies follow.
            for (b, x) in self.bodies.iter_mut().zip(&self.particles.pos) {
                b.pos = *x;
            }
            rebuilt = t.elapsed().as_secs_f64();
        }
        let skin_test = (clock.lap() - rebuilt).max(0.0);
        let (pairs, gather_walls, bad) = self.forces(clock.sampled, true, copies);
        clock.lap();
        let result = self.guard(bad);
        if result.is_err() {
            self.lookahead = None;
        }
        let guards = clock.lap();
        let k = clock.scale();
        self.timings += StageTimes {
            kick_drift: k * kick_drift,
            plate: k * plate,
            neighbours: k * skin_test + rebuilt,
            pairs: k * pairs,
            gather_walls: k * gather_walls,
            guards: k * guards,
            steps: 1,
        };
        result
    }

    /// The look-ahead, if it was made with the current dt for the current grains.
    fn usable_lookahead(&self) -> Option<Lookahead> {
        self.lookahead
            .filter(|l| l.dt == self.config.dt && self.bodies.len() == self.particles.len())
    }

    fn guard(&self, bad: Option<NonFiniteAt>) -> Result<(), DemError> {
        guards(self.steps, bad, self.overlap_now, self.config.overlap_limit)
    }

    /// Runs `n` steps: the same bits as `n` calls of [`World::step`]. With more than one
    /// thread, the half-list scheme runs the steps between neighbour rebuilds as one parallel
    /// region ([`team`]). Only the last step writes the grains' state arrays (the ones
    /// [`World::particles`] shows): after an error they may hold an earlier step's state (the
    /// error names the step, grain, field and value).
    pub fn run_steps(&mut self, n: u64) -> Result<(), DemError> {
        let team = self.config.scheme == ForceScheme::HalfList
            && rayon::current_num_threads() > 1
            && self.particles.len() >= team::MIN_GRAINS;
        let mut done = 0;
        while done < n {
            let ready = self
                .usable_lookahead()
                .is_some_and(|l| !exceeds_skin(&self.neighbors, &l.disp));
            if team && ready && n - done > 1 {
                let (threads, most) = self.width.choose(rayon::current_num_threads(), n - done);
                let t0 = std::time::Instant::now();
                let steps = self.run_region(most, threads)?;
                let grains = self.particles.len();
                self.width.record(steps, grains, t0.elapsed().as_secs_f64());
                done += steps;
            } else if team && self.width.one_thread() {
                // A step outside a region (a rebuild) on one thread too, when one thread is what
                // the machine allows: a rayon stage across a descheduled worker stalls as a
                // barrier does. Same bits (the stages' results do not depend on the threads).
                // (If no thread can be started for it, the step runs on the pool as before.)
                if self.solo.is_none() {
                    self.solo = rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .build()
                        .ok()
                        .map(std::sync::Arc::new);
                }
                match self.solo.clone() {
                    Some(solo) => solo.install(|| self.step_inner(done + 1 == n))?,
                    None => self.step_inner(done + 1 == n)?,
                }
                done += 1;
            } else {
                self.step_inner(done + 1 == n)?;
                done += 1;
            }
        }
        Ok(())
    }

    /// How the parallel regions chose their width so far (see [`Width`]).
    pub fn width(&self) -> &Width {
        &self.width
    }

    /// Fixes the parallel regions' width (`Some(0)`: one thread, `Some(1)`: the whole pool) or
    /// lets it be measured (`None`, the default). Results do not depend on it; speed does.
    pub fn fix_width(&mut self, fixed: Option<usize>) {
        self.width.fixed = fixed.map(|w| w.min(1));
    }

    /// Total energy (mgσ): kinetic + gravitational (m g z) + elastic in contacts.
    pub fn total_energy(&self) -> f64 {
        let p = &self.particles;
        let mut pot = 0.0;
        for i in 0..p.len() {
            pot += self.config.gravity * p.mass[i] * p.pos[i].z;
        }
        p.kinetic_energy()
            + pot
            + super::forces::elastic_energy(
                p,
                &self.neighbors,
                (&self.wall_hist, &self.wall_active),
                &self.env(),
            )
    }

    /// Unwrapped y of grain `i` (σ).
    pub fn unwrapped_y(&self, i: usize) -> f64 {
        self.particles.pos[i].y + self.particles.image_y[i] as f64 * self.config.ly
    }

    /// Heap bytes held by the particles, the neighbour list, histories and slots.
    pub fn heap_bytes(&self) -> usize {
        self.particles.heap_bytes()
            + self.neighbors.heap_bytes()
            + self.wall_hist.capacity() * std::mem::size_of::<[ContactHistory; 3]>()
            + self.wall_active.capacity()
            + self.bodies.capacity() * std::mem::size_of::<Body>()
            + self.partner.heap_bytes()
    }

    /// A digest of positions, velocities and angular velocities (bitwise), for determinism
    /// checks: FNV-1a over the f64 bits in id order.
    pub fn digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let p = &self.particles;
        let mut eat = |v: &Vector3<f64>| {
            for c in v.iter() {
                for b in c.to_bits().to_le_bytes() {
                    h ^= b as u64;
                    h = h.wrapping_mul(0x0000_0100_0000_01b3);
                }
            }
        };
        for i in 0..p.len() {
            eat(&p.pos[i]);
            eat(&p.vel[i]);
            eat(&p.omega[i]);
        }
        h
    }
}
