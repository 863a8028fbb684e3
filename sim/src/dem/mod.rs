//! The soft-sphere DEM engine (docs/physics.md, issue 3), in reduced units (σ, m, τ = √(σ/g)).
//!
//! | module | stage of the physics |
//! |---|---|
//! | [`state`] | grains as a struct of Vecs; species (diameter, density) |
//! | [`contact`] | the contact laws as pure kernels; coefficients from (t_c, e) per pair |
//! | [`walls`] | plate and sidewalls as infinite-mass contacts |
//! | [`neighbor`] | cell list → Verlet list with skin, periodic y, histories carried |
//! | [`forces`] | coefficient table, pair kernel, the two deterministic parallel schemes |
//! | [`integrate`] | velocity Verlet (half kick, drift, half kick) |
//! | [`world`] | [`World`] and [`World::step`], the timed list of stages; guards; `World::run_steps`' parallel region (`world/team.rs`) |
//! | [`gather`] | the half-list scheme's closing stage: each grain's pair sums, partner shares, walls, gravity, half kick (and the next step's drift) |
//!
//! Determinism contract: for the same inputs, [`World::step`] and [`World::run_steps`] give
//! bit-identical results for any rayon thread count and from run to run (tested in `tests.rs`
//! and by `kinkseg validate`). No atomic read-modify-write, no HashMap, every sum in a fixed
//! order; the threads only decide who computes a grain, never how.

pub mod contact;
pub mod forces;
pub mod gather;
pub mod integrate;
pub mod neighbor;
pub mod state;
pub mod walls;
pub mod world;

#[cfg(test)]
mod tests;

pub use contact::{Material, PairCoeffs, Restitution};
pub use forces::{CoeffTable, ForceScheme};
pub use state::{Particles, Species};
pub use world::{Plate, StageTimes, Width, World, WorldConfig};

/// Errors of the engine; each carries the values that caused it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DemError {
    /// A position, velocity, force... became NaN or infinite.
    #[error("non-finite {field} ({value}) of grain {particle} at step {step}")]
    NonFinite {
        /// Step number (1-based).
        step: u64,
        /// Grain index.
        particle: usize,
        /// Which field.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// An overlap passed the limit.
    #[error(
        "overlap {overlap:.4} σ of grain {particle} with {} at step {step} exceeds the limit {limit} σ: lower dt or stiffen the contacts (shorter t_c)",
        match other { Some(j) => format!("grain {j}"), None => "a wall".to_string() }
    )]
    Overlap {
        /// Step number.
        step: u64,
        /// Grain index.
        particle: usize,
        /// The other grain, `None` for a wall or the plate.
        other: Option<usize>,
        /// The overlap (σ).
        overlap: f64,
        /// The limit (σ).
        limit: f64,
    },
    /// Grains (or a grain and a wall) overlap past the limit before the first step: the
    /// starting positions are wrong, not the time step.
    #[error(
        "at the start grain {particle} overlaps {} by {overlap:.4} σ, past the limit {limit} σ: the initial positions overlap; place the grains apart (or settle them with softer contacts first)",
        match other { Some(j) => format!("grain {j}"), None => "a wall or the plate".to_string() }
    )]
    InitialOverlap {
        /// Grain index.
        particle: usize,
        /// The other grain, `None` for a wall or the plate.
        other: Option<usize>,
        /// The overlap (σ).
        overlap: f64,
        /// The limit (σ).
        limit: f64,
    },
    /// dt is not a positive finite number.
    #[error("time step dt = {dt} τ: must be a finite number > 0")]
    BadTimeStep {
        /// dt (τ).
        dt: f64,
    },
    /// dt > t_c/10 without `force_dt`.
    #[error(
        "time step dt = {dt} τ exceeds t_c/10 = {} τ (t_c = {t_c} τ): contacts would be resolved in under 10 steps; lower dt (default t_c/50) or force it",
        t_c / 10.0
    )]
    TimeStepTooLarge {
        /// dt (τ).
        dt: f64,
        /// The smallest contact time (τ).
        t_c: f64,
    },
    /// The periodic width is too small for the cell list.
    #[error("periodic width Ly = {ly} σ is below 3 × (largest diameter + skin) = {needed} σ")]
    BoxTooNarrow {
        /// Ly (σ).
        ly: f64,
        /// The least allowed (σ).
        needed: f64,
    },
    /// A scene does not make sense.
    #[error("scene {name}: {reason}")]
    BadScene {
        /// The scene.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The drive refused its parameters.
    #[error(transparent)]
    Drive(#[from] crate::drive::DriveError),
}
