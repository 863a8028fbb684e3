//! kinkseg-tracking: grains and kink lines from frames of a vibrated granular layer, in pixels
//! and frames only (calibration is applied in analysis, from `camera.toml`).
//!
//! Pixel convention (DESIGN §2): x = column, y = row pointing down, origin at the centre of
//! pixel (0, 0). Frames are numbered 0, 1, … in input order.
//!
//! | module | stage |
//! |---|---|
//! | [`frame`], [`frame_input`], [`frame_cine`], [`frame_video`] | input: PNG/TIFF folders and globs, multi-page TIFF, Phantom `.cine`, video via `ffmpeg`, streamed |
//! | [`locate`] | preprocess → find → refine → characterize (trackpy's stages and column meanings) |
//! | [`link`] | trajectories: optimal assignment per subnetwork, memory, velocity predictor |
//! | [`kinks`] | kink polylines x(y) between the two f/2 domains, with persistent ids |
//! | [`pipeline`] | the whole run over a stream of frames, parallel over frames, deterministic |
//! | [`synth`] | synthetic frames with exact truth, for tests and benchmarks |
//!
//! The tracker never depends on the simulator; a root-crate test holds the two together.

pub mod error;
pub mod frame;
pub mod frame_cine;
pub mod frame_input;
pub mod frame_video;
pub mod kinks;
pub mod link;
pub mod locate;
pub mod pipeline;
pub mod synth;

pub use error::{Result, TrackError};
pub use frame::{Frame, FrameSelection};
pub use frame_input::{FrameReader, InputOptions};
pub use pipeline::{Invert, LocateOptions, TrackConfig, TrackOutput, track};
