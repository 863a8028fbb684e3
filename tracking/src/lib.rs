//! kinkseg-tracking: grains and kink lines from frames of a vibrated granular layer, in pixels
//! and frames only (calibration is applied in analysis, from `camera.toml`).
//!
//! Pixel convention (docs/physics.md, "Conventions"): x = column, y = row pointing down, origin at the centre of
//! pixel (0, 0). Frames are numbered 0, 1, … in input order.
//!
//! | module | stage |
//! |---|---|
//! | [`frame`], [`frame_input`], [`frame_cine`], [`frame_video`] | input: PNG/TIFF folders and globs, multi-page TIFF, Phantom `.cine`, video via `ffmpeg`, streamed |
//! | [`locate`] | preprocess → find → refine → characterize (trackpy's stages and column meanings) |
//! | [`link`] | trajectories: optimal assignment per subnetwork, memory, velocity predictor |
//! | [`kinks`] | kink polylines x(y) between the two f/2 domains, with persistent ids |
//! | [`pipeline`] | the whole run over a stream of frames, parallel over frames, deterministic |
//! | [`preview`] | locate on a few frames with the rejected candidates, no linking (`--preview`) |
//! | [`synth`] | synthetic frames with exact truth, for tests and benchmarks |
//!
//! The tracker never depends on the simulator; a root-crate test holds the two together.
//!
//! ## Choosing the default refinement (measured, `tracking/tests/locate_synth.rs`)
//!
//! Synthetic 360×232 frames, grains of diameter 14 px, truth exact to sub-pixel
//! (`cargo test -p kinkseg-tracking --test locate_synth -- --ignored --nocapture` prints it):
//!
//! | case | centroid | radial | fit |
//! |---|---|---|---|
//! | isolated, clean: RMS | 0.97 px (edge grains pull it) | 0.014 px | 0.0014 px |
//! | isolated, grainy + noisy + glass highlight: RMS | 1.31 px | 0.74 px | 0.072 px |
//! | rafts of touching grains, grainy + noisy: recall / RMS | 1.00 / 1.7 px | 1.00 / 1.3 px | 1.00 / 0.14 px |
//! | highlight's pull on the centre (mean shift) | 0.74 px | — | 0.015 px |
//!
//! so `fit` is the default; `centroid` exists for trackpy compatibility (with trackpy's own
//! parameters it reproduces trackpy 0.7's features to 3 × 10⁻⁴ px and its trajectories).
//!
//! Known limitation: inside a raft of glass grains whose highlights are brighter than the layer
//! the detection maxima are pushed off centre; the push is measured on the isolated grains of
//! the frame and removed from every start, but a few raft fits still fail (in the moving-kink
//! scene with highlights of 150 counts, 96 % of grain images are found within 2 px and some
//! raft grains change id; without highlights 100 % and no id switch).
//!
//! Speed (`kinkseg bench track`, 1024×1024, 300 grains of 16 px, 2 threads): detection runs on
//! 2 × 2 binned pixels for grains of 10 px and more, the robust fit in f32 over 8 lanes
//! ([`locate::disk_fit`]); the two are now about equal shares of locate. Measured against
//! trackpy 0.7 (numba) on the same frames, locate + link is about 6× faster, not the 10× the
//! issue targets (docs/benchmarks.md has the table and the command).

// Numerical kernels index several arrays in step; index loops read clearer there.
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod frame;
pub mod frame_cine;
pub mod frame_input;
pub mod frame_video;
pub mod kinks;
pub mod link;
pub mod locate;
pub mod pipeline;
pub mod preview;
pub mod synth;

pub use error::{Result, TrackError};
pub use frame::{Frame, FrameSelection};
pub use frame_input::{DEFAULT_MAX_PIXELS, FrameReader, InputOptions};
pub use pipeline::{Invert, LocateOptions, TrackConfig, TrackOutput, track};
