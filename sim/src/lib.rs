//! kinkseg-sim: the plate drive, and (as it lands) the DEM engine, observables and renderer.
//!
//! Units: SI at every boundary of this crate (the drive works in SI because the lab's shaker
//! obeys it too); inside the DEM, reduced units (σ, m, τ = √(σ/g)) with one `Scales` type.

pub mod dem;
pub mod drive;
pub mod render;
pub mod units;
