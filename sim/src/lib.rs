//! kinkseg-sim: the plate drive, the DEM engine, and the renderer of synthetic camera frames
//! with the kinematic scenes that feed it without DEM.
//!
//! | module | job |
//! |---|---|
//! | [`drive`] | the plate waveform z(t), v(t), a(t) and its Δφ(t) programs (SI) |
//! | [`units`] | reduced units (σ, m, τ = √(σ/g)) and the one `Scales` type converting to SI |
//! | [`dem`] | the soft-sphere DEM engine (reduced units) |
//! | [`render`] | top-view frames with exact truth: camera, look, raster, sensor (m in, px out) |
//! | [`observe`] | observables from grain positions: the kink detector |
//! | [`scene`] | DEM scene files (SI TOML) resolved to the engine, the built-in scenes, the engine's layer scenes, and the kinked-layer preparation |
//! | [`validate`] | the engine's known-answer checks as table rows (`kinkseg validate`, `cargo test`) |
//! | [`run`] | the production run: samples, strobes, kinks, checkpoints, to an observer |
//! | [`kinematic`] | kinematic scenes: large grains, a kink program and a synthesised layer (SI) |
//!
//! Units: SI at every boundary of this crate (the drive works in SI because the lab's shaker
//! obeys it too); inside the DEM, reduced units with one `Scales` type.

pub mod dem;
pub mod drive;
pub mod kinematic;
pub mod observe;
pub mod render;
pub mod run;
pub mod scene;
pub mod units;
pub mod validate;
