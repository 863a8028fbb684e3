//! kinkseg-analysis: the science of kinkseg as a library. Pure functions on plain SI structs
//! (metres, seconds, m/s), in the manner of trackpy's `msd(traj, mpp, fps)`: no command line,
//! no files, no dataframes, no plots. The root crate reads files into these structs
//! (`kinkseg::io`), calls these functions, and writes and plots what they return
//! (`kinkseg::report`). Its `Cargo.toml` lists only serde and thiserror, so the compiler keeps
//! clap, polars and plotters out; `tests/cli/architecture.rs` keeps the filesystem out.
//!
//! | module | job |
//! |---|---|
//! | [`stats`] | mean ± standard error, median, the straight-line fit (weighted or not), the sine law |
//! | [`calibration`] | a recording's calibration (SI) and the slope-window rule, written once |
//! | [`flow`] | a simulation's strobes → u-field on the (x, h) grid, \|u\|² profile, zone width, rolls |
//! | [`trapping`] | large grains against kink lines: distance, states, zone, MSD, leak-out; its summary |
//! | [`compare`] | measured against simulated quantities, one verdict rule |
//! | [`drive_check`] | a recording of the plate: delivered Γ, r, Δφ(t), distortion; the shaker's transfer and its correction |
//! | [`lab_calibration`] | a lab's frames calibrated: walls in a brightness profile, the frame interval from time stamps, the strobe's phase and parity from a sync recording |
//! | [`kink_speed`] | the seeded kink followed through a run, its speed, the steering law |
//! | [`scoring`] | the tracker's grains and kink lines held against the truth |
//! | [`nan`] | NaN ↔ JSON `null`, so a summary round-trips and a missing key is an error |

pub mod calibration;
pub mod compare;
pub mod drive_check;
pub mod flow;
pub mod kink_speed;
pub mod lab_calibration;
pub mod nan;
pub mod scoring;
pub mod stats;
pub mod trapping;

pub use stats::Estimate;
